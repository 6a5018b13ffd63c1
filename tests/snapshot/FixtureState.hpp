#pragma once
// The state stored in tests/data/snapshot-v1.gfsnap, the schema-v1 compatibility fixture.
// Built from plain arithmetic only (no engine physics, no engine RNG), so regenerating it with
// `grainfork_make_fixture tests/data/snapshot-v1.gfsnap` reproduces the same state whatever
// the engine does. The fixture file itself must never be regenerated once released: it is
// what "snapshots written by 0.1 load in later versions" is tested against.
#include "engine/State.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork::test {

/// 20 bidisperse grains (ids 1..20, stored out of id order) on a perturbed 5x4 lattice in a
/// tilted cell, 14 contacts with springs (one -0.0 component), stress-controlled L_x and L_y,
/// an xy shear rate, valid forces and a protocol mid-stage.
State fixture_state();
Provenance fixture_provenance();
/// tests/data/snapshot-v2.gfsnap: fixture_state() with rotation angles (particles.theta).
State fixture_state_v2();
Provenance fixture_provenance_v2();

}  // namespace grainfork::test
