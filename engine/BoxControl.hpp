#pragma once
#include "engine/Box.hpp"
#include "engine/Deformation.hpp"
#include "engine/State.hpp"

namespace grainfork {

/// The box phase of a step (MODEL.md §4–5), applied after the forces: the cell of the next step
/// from the deformation drives and the stress measured on the configuration just evaluated; the
/// accumulated strain γ += Δxy/L_y and the box rate Ḣ; and past |xy| > L_x/2 the flip to the
/// equivalent cell, which moves an oscillating tilt's reference by the same lattice vector (so
/// the imposed tilt continues where it was). The grains follow with remap().
struct BoxControl {
    /// What the grains must do after advance().
    struct Step {
        bool moved = false;  ///< the cell changed: remap from `from` to `to`
        Box from, to;
        bool flipped = false;  ///< then wrap into `flip_to`, the flipped `to`
        Box flip_to;
        Box::Remap map{};       ///< from.remap_to(to)
        Box::Wrap flip_wrap{};  ///< flip_to.wrapper()

        /// Moves one grain with the cell (and into the flipped cell).
        void remap(double& x, double& y) const {
            map(x, y);
            if (flipped) flip_wrap(x, y);
        }
    };

    /// Advances s.box, s.box_rate, s.strain and, at a flip, an oscillating tilt's reference by
    /// one step of s.dynamics.deformation ending at s.time + Δt, with `sigma` the stress of the
    /// configuration just evaluated (used by stress-controlled axes). A fixed deformation only
    /// zeroes the box rate. s.step and s.time are the caller's to advance.
    static Step advance(State& s, const StressSample& sigma);
};

}  // namespace grainfork
