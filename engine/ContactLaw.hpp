#pragma once
// The registry of contact laws: one explicit list (`Laws` below) from which everything that names
// a law is derived — the parameter-set type stored in State (ContactLawSpec), the evaluator
// variant the pair loop visits (ContactLaw), names and schema ids for the snapshot codec and the
// state hash, the [material] keys of the run config, the md/import flags, the docs table and the
// typed tests. Adding a law: docs/architecture.md, "Adding a contact law".
#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "engine/laws/HertzHistory.hpp"
#include "engine/laws/HertzTsuji.hpp"
#include "engine/laws/HookeHistory.hpp"

namespace grainfork {

/// What the registry asks of a law (engine/laws/*.hpp).
template <class L>
concept ContactLawType = requires(const L& law, const typename L::Params& p,
                                  const ContactGeometry& g, const ContactGeometryT<lanes::D2>& g2,
                                  lanes::D2 s2) {
    { L::name } -> std::convertible_to<const char*>;
    { L::schema_id } -> std::convertible_to<unsigned>;
    { L::summary } -> std::convertible_to<const char*>;
    { L::params[0] } -> std::convertible_to<LawParam<typename L::Params>>;
    {L(p)};
    { law.force(g, 0.0, 0.0, true, 0.0) } -> std::same_as<ContactForce>;
    { law.force(g2, s2, s2, true, 0.0) } -> std::same_as<ContactForceT<lanes::D2>>;
    {
        law.template force<Coulomb::Deferred>(g2, s2, s2, true, 0.0)
        } -> std::same_as<ContactForceT<lanes::D2>>;
    { law.normal_energy(0.0, 0.0, 0.0) } -> std::same_as<double>;
    // a normal stiffness: the paper's time unit t_N is defined with it (engine/Units.hpp)
    { p.kn } -> std::convertible_to<double>;
    // every built-in law has the shared tangential part: the preparation switches it off
    { p.kt } -> std::convertible_to<double>;
    { p.mu } -> std::convertible_to<double>;
    requires std::equality_comparable<typename L::Params>;
};

/// A list of laws: the variants and the compile-time checks of the whole table.
template <ContactLawType... L>
struct LawList {
    static constexpr std::size_t size = sizeof...(L);
    /// The evaluators, with their derived constants (what the pair loop visits).
    using Law = std::variant<L...>;
    /// The parameter sets (what State stores); alternative k belongs to law k.
    using Spec = std::variant<typename L::Params...>;
    /// `T<L...>`, e.g. ::testing::Types for the typed tests.
    template <template <class...> class T>
    using Apply = T<L...>;

    /// f(std::type_identity<L>{}) for every law, in list order.
    template <class F>
    static void for_each(F&& f) {
        (f(std::type_identity<L>{}), ...);
    }

    // Every double of a law's Params is in its table (so the codec, hash and config miss none);
    // the only per-contact history State stores is the tangential spring.
    static_assert(((sizeof(typename L::Params) == L::params.size() * sizeof(double)) && ...),
                  "a law's Params must hold exactly the doubles listed in its params table");
    static_assert((std::is_same_v<typename L::History, TangentialSpring> && ...),
                  "State, snapshots and the pair arrays store only a TangentialSpring per "
                  "contact: extend ContactRecord and the codec before registering this law");
    static constexpr bool unique() {
        const unsigned ids[] = {L::schema_id...};
        const std::string_view names[] = {L::name...};
        for (std::size_t a = 0; a < size; ++a)
            for (std::size_t b = a + 1; b < size; ++b)
                if (ids[a] == ids[b] || names[a] == names[b]) return false;
        return true;
    }
    static_assert(unique(), "two laws share a name or a schema id");

    /// The position of the law whose Params is P.
    template <class P>
    static constexpr std::size_t index_of() {
        constexpr bool match[] = {std::is_same_v<P, typename L::Params>...};
        std::size_t found = size;
        for (std::size_t k = 0; k < size; ++k)
            if (match[k]) found = found == size ? k : size + 1;
        return found;
    }
    static_assert(((index_of<typename L::Params>() < size) && ...),
                  "every law needs a Params type of its own");

    /// f(std::type_identity<L>{}, params) with the law L the spec's parameters belong to (params
    /// const or not, as the spec).
    template <class S, class F>
    static decltype(auto) visit(S&& spec, F&& f) {
        return std::visit(
            [&](auto&& p) -> decltype(auto) {
                using P = std::remove_cvref_t<decltype(p)>;
                using Law = std::variant_alternative_t<index_of<P>(), std::variant<L...>>;
                return f(std::type_identity<Law>{}, p);
            },
            std::forward<S>(spec));
    }
};

/// THE registry: one line per law. A schema id, once released, is never reused.
using Laws = LawList<HertzHistory, HookeHistory, HertzTsuji>;

/// Which law with which parameters: the serializable description of the contact model. The
/// default is the paper's (Hertz/history with the paper's table).
using ContactLawSpec = Laws::Spec;
/// The evaluator of a ContactLawSpec (make_law), with its derived constants.
using ContactLaw = Laws::Law;

/// The name of the law `spec` belongs to ("hertz").
const char* law_name(const ContactLawSpec& spec);
/// Its stable schema id (snapshots, state hash).
unsigned law_schema_id(const ContactLawSpec& spec);
/// The names of all laws, in registry order.
std::vector<std::string> law_names();
/// The law called `name` with its default parameters; grainfork::Error naming `field` and the
/// known names otherwise.
ContactLawSpec law_spec(std::string_view name, const std::string& field);
/// The law with schema id `id` with its default parameters, or false if there is none.
bool law_spec_for_schema_id(unsigned id, ContactLawSpec& out);

/// f(const ParamInfo&, double value) for every parameter of the spec's law, in table order.
template <class F>
void for_each_param(const ContactLawSpec& spec, F&& f) {
    Laws::visit(spec, [&](auto law, const auto& p) {
        for (const auto& e : decltype(law)::type::params) f(e.info, p.*e.field);
    });
}
/// The same with the values writable.
template <class F>
void for_each_param(ContactLawSpec& spec, F&& f) {
    Laws::visit(spec, [&](auto law, auto& p) {
        for (const auto& e : decltype(law)::type::params) f(e.info, p.*e.field);
    });
}

/// True if `v` is an allowed value of `param` (finite and within its range).
bool in_range(const ParamInfo& param, double v);
/// The allowed range in words (finiteness implied): "> 0", ">= 0", "in [0, 1]".
std::string range_text(const ParamInfo& param);
/// Throws grainfork::Error "<prefix><key> = <value>: must be <range>" for the first parameter out
/// of range.
void validate(const ContactLawSpec& spec, const std::string& prefix = "");
/// The same law with the tangential force off (K_T = 0, μ_g = 0): the preparation's law
/// (MODEL.md §3, §7.2).
ContactLawSpec without_friction(ContactLawSpec spec);
/// The evaluator of a validated spec.
ContactLaw make_law(const ContactLawSpec& spec);

}  // namespace grainfork
