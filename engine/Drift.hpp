#pragma once
// The per-grain phase (A) of a step (engine/Simulation.cpp): the previous step's affine remap,
// the first half kick, the drift, the wrap into the cell and the neighbor list's validity test.
// One scalar loop is the definition; the AVX2 loop does the same IEEE operations on four grains
// at a time and hands every grain that leaves its common path (non-finite, near or beyond a
// cell edge, far from its list position, a cell flip) to the scalar code, so both give the
// same bits and the same verdicts.
#include <cstddef>
#include <cstdint>

#include "engine/BoxControl.hpp"
#include "engine/NeighborList.hpp"
#include "engine/Particles.hpp"

namespace grainfork {

/// What phase (A) of one step needs besides the grains.
struct DriftStep {
    double dt = 0.0;
    const double* kick_v = nullptr;       ///< 0.5 dt / m per grain
    const double* kick_w = nullptr;       ///< 0.5 dt / J per grain
    const std::uint32_t* orig = nullptr;  ///< working index -> the index a blow-up reports
    bool moved = false;  ///< apply `remap` first (the previous step moved the cell)
    /// The velocities have this step's half kick already (the previous step's gather gave
    /// it, Simulation::Kick::SecondAndNextFirst): the drift reads them and leaves them.
    bool kicked = false;
    BoxControl::Step remap;  ///< that step's map
    Box box;                 ///< the cell the grains drift in
    Box::Wrap wrap;          ///< box.wrapper()
    const NeighborList* list = nullptr;
    NeighborList::Validity validity;  ///< list->validity(box)
};

/// What phase (A) found in a range of grains.
struct DriftResult {
    std::size_t bad = static_cast<std::size_t>(-1);  ///< lowest orig[] of a non-finite grain
    bool list_ok = true;                             ///< every grain passed the validity test
};

/// Phase (A) for the grains [begin, end), four at a time if `wide` (AVX2: the CPU must have it,
/// avx2_available()), else one at a time. The validity test is skipped for every grain once one
/// failed (as the scalar loop does: list_ok is all a caller reads).
DriftResult drift(Particles& p, const DriftStep& s, std::size_t begin, std::size_t end, bool wide);

}  // namespace grainfork
