#pragma once
#include <cstdint>
#include <string>

#include "engine/Deformation.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

/// "fixed", "rate", "stress", "oscillate".
const char* drive_mode_name(AxisDrive::Mode m);
/// "xx", "yy", "pressure", "shear".
const char* stress_component_name(StressComponent c);
/// Packing fraction Σ π r² / A of a snapshot's state (0 for an empty box).
double snapshot_packing_fraction(const State& s);

/// `grainfork info --json`: one JSON object (2-space indent) describing the snapshot `snap`
/// read from `file` (`bytes` long) with state hash `hash`: step, time, strain, N, contacts,
/// box, stage, dynamics, provenance (docs/snapshot-format.md). Also the Python module's
/// Snapshot.info().
std::string snapshot_info_json(const std::string& file, std::uintmax_t bytes, const Snapshot& snap,
                               const std::string& hash);

}  // namespace grainfork
