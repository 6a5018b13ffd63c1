#include "engine/ContactLaw.hpp"

#include <cmath>
#include <cstdio>

#include "engine/Error.hpp"

namespace grainfork {

const char* law_name(const ContactLawSpec& spec) {
    return Laws::visit(spec, [](auto law, const auto&) { return decltype(law)::type::name; });
}

unsigned law_schema_id(const ContactLawSpec& spec) {
    return Laws::visit(spec, [](auto law, const auto&) { return decltype(law)::type::schema_id; });
}

std::vector<std::string> law_names() {
    std::vector<std::string> out;
    Laws::for_each([&](auto law) { out.emplace_back(decltype(law)::type::name); });
    return out;
}

ContactLawSpec law_spec(std::string_view name, const std::string& field) {
    ContactLawSpec out;
    bool found = false;
    std::string known;
    Laws::for_each([&](auto law) {
        using L = typename decltype(law)::type;
        known += std::string(known.empty() ? "" : ", ") + "\"" + L::name + "\"";
        if (name == L::name) {
            out = typename L::Params{};
            found = true;
        }
    });
    if (!found) throw Error(field + " = \"" + std::string(name) + "\": must be one of " + known);
    return out;
}

bool law_spec_for_schema_id(unsigned id, ContactLawSpec& out) {
    bool found = false;
    Laws::for_each([&](auto law) {
        using L = typename decltype(law)::type;
        if (id == L::schema_id) {
            out = typename L::Params{};
            found = true;
        }
    });
    return found;
}

bool in_range(const ParamInfo& q, double v) {
    return std::isfinite(v) && (q.min_open ? v > q.min : v >= q.min) && v <= q.max;
}

std::string range_text(const ParamInfo& q) {
    char buf[96];
    if (std::isinf(q.max))
        std::snprintf(buf, sizeof buf, "%s %.17g", q.min_open ? ">" : ">=", q.min);
    else
        std::snprintf(buf, sizeof buf, "in %c%.17g, %.17g]", q.min_open ? '(' : '[', q.min, q.max);
    return buf;
}

void validate(const ContactLawSpec& spec, const std::string& prefix) {
    for_each_param(spec, [&](const ParamInfo& q, double v) {
        require(in_range(q, v), prefix + q.key, v, range_text(q));
    });
}

ContactLawSpec without_friction(ContactLawSpec spec) {
    std::visit(
        [](auto& p) {
            p.kt = 0.0;
            p.mu = 0.0;
        },
        spec);
    return spec;
}

ContactLaw make_law(const ContactLawSpec& spec) {
    validate(spec);
    return Laws::visit(spec, [](auto law, const auto& p) -> ContactLaw {
        return typename decltype(law)::type(p);
    });
}

}  // namespace grainfork
