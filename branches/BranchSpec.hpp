#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace grainfork {

struct RunConfig;

/// The tests forked from a saved state (MODEL.md §7.6–7.7, docs/branches.md).
enum class BranchKind { OscillatoryShear, OscillatoryBulk, OscillatorySimpleShear, Relaxation };

/// "oscillatory-shear", "oscillatory-bulk", "oscillatory-simple-shear", "relaxation".
std::string to_string(BranchKind k);
/// Inverse of to_string; grainfork::Error naming `field` and the allowed names otherwise.
BranchKind branch_kind_from_string(const std::string& name, const std::string& field);
/// All kinds, in the order above (the default of `[branches] kinds`).
const std::vector<BranchKind>& all_branch_kinds();
bool is_oscillatory(BranchKind k);

/// Steps covering `duration` at step `dt`: ceil(duration/dt), except that a ratio within 1e-9
/// of an integer counts as that integer (so 40·7.1e-4/1.4e-5-like products are not extended
/// by one step through rounding).
std::uint64_t whole_steps(double duration, double dt);

/// An oscillatory test: γ(t) = amplitude·sin(2π t/period), t from the branch start, for
/// `cycles` periods at time step `dt` (whole steps: ceil(cycles·period/dt)); the moduli are
/// estimated on the last `fit_cycles` periods. Times in τ, strain dimensionless.
struct OscillationParams {
    double amplitude = 2e-7;
    double period = 7.1e-4;
    std::uint64_t cycles = 40;
    std::uint64_t fit_cycles = 10;
    double dt = 1.4e-5;
    bool operator==(const OscillationParams&) const = default;
    std::uint64_t steps() const;
};

/// The velocities a relaxation test starts from (docs/branches.md, "Relaxation").
///   NonAffine: the stored velocities, i.e. relative to the affine flow of the stopped shear.
///     This is what LAMMPS does when `fix deform ... remap x` is unfixed, the setup MODEL.md §5
///     attributes to the paper (the default).
///   Streaming: the stored velocities plus the affine flow of the last box step,
///     u(x) = L·x with L = Ḣ H⁻¹ and x the wrapped position (minus its mass-weighted mean, so the
///     total momentum is unchanged): the grains keep the lab-frame motion they had when the
///     shear stopped. In the frozen periodic cell this profile slips by γ̇·L_y across the y
///     boundary.
enum class RelaxationStart { NonAffine, Streaming };
/// "non-affine", "streaming".
std::string to_string(RelaxationStart s);
RelaxationStart relaxation_start_from_string(const std::string& name, const std::string& field);

/// A relaxation test: box frozen, the state's own Δt, for `duration` (whole steps:
/// ceil(duration/Δt)); recorded at t = 0 and at `samples` log-spaced times in [Δt, duration]
/// rounded to whole steps (duplicates dropped, the last one exactly the end); velocities as
/// `start` says.
struct RelaxationParams {
    double duration = 5.7e3;
    std::uint64_t samples = 200;
    RelaxationStart start = RelaxationStart::NonAffine;
    bool operator==(const RelaxationParams&) const = default;
};

/// One job: which test, from which parent state. Content-addressed by (parent_hash, spec_hash):
/// spec_hash() digests the kind and the parameters only, never paths or times.
struct BranchSpec {
    BranchKind kind = BranchKind::Relaxation;
    /// Parent snapshot: relative to the run directory, or absolute for a snapshot outside one.
    std::string parent_snapshot;
    std::string parent_hash;        ///< state hash of the parent
    OscillationParams oscillation;  ///< used by the oscillatory kinds
    RelaxationParams relaxation;    ///< used by `relaxation`

    /// Lowercase hex SHA-256 of "grainfork.branch.v1\n" + the canonical JSON (sorted keys,
    /// shortest round-trip numbers) of {"kind", "params"}.
    std::string spec_hash() const;
    /// spec.json: {"kind", "parent_snapshot", "parent_hash", "params", "spec_hash"}.
    std::string to_json() const;
    /// Parses spec.json; grainfork::Error names `name` and the problem (a spec_hash that does
    /// not match the content counts as damage).
    static BranchSpec from_json(const std::string& text, const std::string& name);
    /// Validates the parameters (the message names the field, value and range).
    void validate() const;
    bool operator==(const BranchSpec&) const = default;
};

/// The parameters of `[branches]` in a run configuration.
OscillationParams oscillation_params(const RunConfig& c);
RelaxationParams relaxation_params(const RunConfig& c);
/// The spec of `kind` from `c` for the given parent.
BranchSpec make_spec(BranchKind kind, const RunConfig& c, const std::string& parent_snapshot,
                     const std::string& parent_hash);

/// Parses a comma-separated or repeated list of kind names (for --kinds).
std::vector<BranchKind> parse_kinds(const std::vector<std::string>& names,
                                    const std::string& field);

}  // namespace grainfork
