#pragma once
#include <cstdint>
#include <filesystem>
#include <string>

#include "engine/Constants.hpp"

namespace grainfork {

/// A state of a run at a strain where no snapshot was saved, made a branch parent.
struct AtStrainState {
    std::string stem;  ///< "at_gamma_<G>", G in shortest round-trip scientific notation
    /// "branches/<stem>/state.gfsnap", relative to the run directory, or with an output
    /// directory the absolute path OUT/<stem>.gfsnap
    std::string file;
    std::string state_hash;
    std::uint64_t step = 0;
    double strain = 0.0;
    std::string source;   ///< the snapshot replayed from (relative to the run directory)
    bool reused = false;  ///< the file was there already (made from the same source)
};

/// The state of the run in `run_dir` at the first shear step with accumulated strain >= `gamma`:
/// replayed (run/Replay.hpp, bitwise the state the original run had at that step) from the
/// latest snapshot of manifest.json whose strain is below `gamma` (prepared.gfsnap if there is
/// none), and saved as `file` unless an earlier call left it there: in the run directory, or,
/// with `out` (e.g. for a run that is not writable), in `out`, leaving the run untouched.
/// grainfork::Error if `gamma` is beyond the end of the shear or a start file does not match
/// the manifest.
AtStrainState state_at_strain(const std::filesystem::path& run_dir, double gamma,
                              double skin = kDefaultSkin, const std::filesystem::path& out = {});

}  // namespace grainfork
