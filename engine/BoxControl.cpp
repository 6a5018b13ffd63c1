#include "engine/BoxControl.hpp"

namespace grainfork {

BoxControl::Step BoxControl::advance(State& s, const StressSample& sigma) {
    Step st;
    const Deformation& def = s.dynamics.deformation;
    if (def.is_fixed()) {
        s.box_rate = Box{0.0, 0.0, 0.0};
        return st;
    }
    const double dt = s.dynamics.dt;
    const Box old = s.box;
    const Box nb = deform(old, def, sigma, dt, s.time + dt);
    s.strain += (nb.xy - old.xy) / old.ly;
    s.box_rate = Box{(nb.lx - old.lx) / dt, (nb.ly - old.ly) / dt, (nb.xy - old.xy) / dt};
    s.box = nb;
    st.moved = true;
    st.from = old;
    st.to = nb;
    st.map = old.remap_to(nb);
    if (nb.needs_flip()) {
        st.flip_to = nb.flipped();
        st.flip_wrap = st.flip_to.wrapper();
        AxisDrive& xy = s.dynamics.deformation.xy;
        if (xy.mode == AxisDrive::Mode::Oscillate) xy.ref += st.flip_to.xy - nb.xy;
        s.box = st.flip_to;
        st.flipped = true;
    }
    return st;
}

}  // namespace grainfork
