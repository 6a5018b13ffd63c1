#include "engine/State.hpp"

#include <cmath>

#include "engine/Error.hpp"

namespace grainfork {

std::string to_string(Kinematics k) {
    return k == Kinematics::Consistent ? "consistent" : "lammps";
}

Kinematics kinematics_from_string(const std::string& name, const std::string& field) {
    if (name == "lammps") return Kinematics::Lammps;
    if (name == "consistent") return Kinematics::Consistent;
    throw Error(field + " = \"" + name + "\": must be \"lammps\" or \"consistent\"");
}

void Dynamics::validate() const {
    grainfork::validate(law);
    require(std::isfinite(dt) && dt > 0.0, "dt", dt, "a finite number > 0");
    require(max_overlap_fraction > 0.0 && max_overlap_fraction <= 1.0, "max_overlap_fraction",
            max_overlap_fraction, "in (0, 1]");
    grainfork::validate(deformation);
}

}  // namespace grainfork
