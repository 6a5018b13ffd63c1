#include "engine/Deformation.hpp"

#include <cmath>
#include <numbers>

#include "engine/Error.hpp"

namespace grainfork {

namespace {

double measured(const StressSample& s, StressComponent c) {
    switch (c) {
        case StressComponent::XX:
            return s.xx;
        case StressComponent::YY:
            return s.yy;
        case StressComponent::Shear:
            return s.tau();
        case StressComponent::Pressure:
            break;
    }
    return s.pressure();
}

double phase(const AxisDrive& d, double t_end) {
    return std::sin(2.0 * std::numbers::pi * (t_end - d.t0) / d.period);
}

double new_length(double L, const AxisDrive& d, const StressSample& s, double dt, double t_end) {
    switch (d.mode) {
        case AxisDrive::Mode::Fixed:
            return L;
        case AxisDrive::Mode::Rate:
            return L * (1.0 + d.rate * dt);
        case AxisDrive::Mode::Stress:
            return L * (1.0 - (dt / d.t_p) * (d.target - measured(s, d.component)) / d.b_ref);
        case AxisDrive::Mode::Oscillate:
            return d.ref * (1.0 + d.amplitude * phase(d, t_end));
    }
    return L;
}

void check_axis(const AxisDrive& d, const std::string& name, bool tilt) {
    require(std::isfinite(d.rate), name + ".rate", d.rate, "finite");
    if (d.mode == AxisDrive::Mode::Stress) {
        if (tilt != (d.component == StressComponent::Shear))
            throw Error(name + ".component: " +
                        (tilt ? "the tilt follows the shear stress only"
                              : "a length follows xx, yy or the pressure, not the shear stress"));
        // a shear stress has either sign; a normal stress held by a length is compressive
        if (tilt)
            require(std::isfinite(d.target), name + ".target", d.target, "finite");
        else
            require(std::isfinite(d.target) && d.target > 0.0, name + ".target", d.target, "> 0");
        require(std::isfinite(d.t_p) && d.t_p > 0.0, name + ".t_p", d.t_p, "> 0");
        require(std::isfinite(d.b_ref) && d.b_ref > 0.0, name + ".b_ref", d.b_ref, "> 0");
    }
    if (d.mode == AxisDrive::Mode::Oscillate) {
        require(std::isfinite(d.period) && d.period > 0.0, name + ".period", d.period, "> 0");
        require(std::isfinite(d.amplitude) && std::abs(d.amplitude) < 0.5, name + ".amplitude",
                d.amplitude, "|amplitude| < 0.5");
    }
}

}  // namespace

Box deform(const Box& box, const Deformation& d, const StressSample& s, double dt, double t_end) {
    Box out = box;
    out.lx = new_length(box.lx, d.x, s, dt, t_end);
    out.ly = new_length(box.ly, d.y, s, dt, t_end);
    switch (d.xy.mode) {
        case AxisDrive::Mode::Fixed:
            break;
        case AxisDrive::Mode::Rate:
            out.xy = box.xy + d.xy.rate * box.ly * dt;
            break;
        case AxisDrive::Mode::Oscillate:
            out.xy = d.xy.ref + d.xy.amplitude * box.ly * phase(d.xy, t_end);
            break;
        case AxisDrive::Mode::Stress:
            out.xy = box.xy + box.ly * (dt / d.xy.t_p) *
                                  (d.xy.target - measured(s, d.xy.component)) / d.xy.b_ref;
            break;
    }
    return out;
}

void validate(const Deformation& d) {
    check_axis(d.x, "deformation.x", false);
    check_axis(d.y, "deformation.y", false);
    check_axis(d.xy, "deformation.xy", true);
}

}  // namespace grainfork
