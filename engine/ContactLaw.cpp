#include "engine/ContactLaw.hpp"

#include "engine/Error.hpp"

namespace grainfork {

void ContactParams::validate() const {
    auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
    require(std::isfinite(kn) && kn > 0.0, "kn", kn, "a finite number > 0");
    require(finite_nonneg(kt), "kt", kt, "a finite number >= 0");
    require(finite_nonneg(gamma_n), "gamma_n", gamma_n, "a finite number >= 0");
    require(finite_nonneg(gamma_t), "gamma_t", gamma_t, "a finite number >= 0");
    require(finite_nonneg(mu), "mu", mu, "a finite number >= 0");
}

std::string to_string(LawKind kind) {
    return kind == LawKind::Hooke ? "hooke" : "hertz";
}

LawKind law_kind_from_string(const std::string& name, const std::string& field) {
    if (name == "hertz") return LawKind::Hertz;
    if (name == "hooke") return LawKind::Hooke;
    throw Error(field + " = \"" + name + "\": must be \"hertz\" or \"hooke\"");
}

}  // namespace grainfork
