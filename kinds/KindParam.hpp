#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace grainfork {

/// The value of a branch-kind parameter: a real number, a count or a name.
using ParamValue = std::variant<double, std::uint64_t, std::string>;
/// Parameter values by their [branches] key.
using ParamValues = std::map<std::string, ParamValue>;

/// One parameter of a branch kind. The [branches] key of a run configuration (docs/config.md)
/// and the spec.json params field (docs/branches.md) are both derived from it. Kinds that share
/// a parameter (the three oscillatory kinds share amplitude, period, ...) list the same one.
struct KindParam {
    std::string key;      ///< [branches] key, e.g. "dt_oscillation"
    std::string field;    ///< spec.json params field, e.g. "dt"
    ParamValue fallback;  ///< the default; which alternative it holds is the parameter's type
    std::string unit;     ///< "τ", "E·d̄", or "" (dimensionless, or a count or name)
    std::string help;     ///< one line: what it is (docs/config.md, grainfork branch --help)
    /// What is allowed, as a message tail ("in (0, 0.1]"), or "" if `value` is allowed given the
    /// other values of the same configuration or spec, `all` (e.g. fit_cycles <= cycles).
    std::function<std::string(const ParamValue& value, const ParamValues& all)> check;
    /// Left out of spec.json, and so of the spec hash, while it has its default: a parameter
    /// added after results existed keeps the content address of every default job.
    bool omit_default = false;
};

/// The value as a message or TOML shows it: %.17g, an integer, or the name in double quotes.
std::string param_text(const ParamValue& v);
/// The value in TOML syntax for a resolved config.toml (a real always with a '.' or exponent).
std::string param_toml(const ParamValue& v);

/// "<prefix><key> = <value>: must be <allowed>" for the first parameter of `params` whose value
/// in `values` is not allowed (a missing one: "<prefix><key>: missing"), else "".
std::string param_problem(const std::vector<KindParam>& params, const ParamValues& values,
                          const std::string& prefix);

/// Typed reads; grainfork::Error naming the key if it is missing or of another type.
double real_param(const ParamValues& v, const std::string& key);
std::uint64_t count_param(const ParamValues& v, const std::string& key);
const std::string& name_param(const ParamValues& v, const std::string& key);

/// Checks for KindParam::check.
namespace allowed {
using Check = std::function<std::string(const ParamValue&, const ParamValues&)>;
/// A number (real or count) for which `ok(v)` holds (a non-finite real never does); `text`
/// says what is allowed ("in (0, 0.1]").
Check when(std::function<bool(double)> ok, std::string text);
/// One of `names`: "\"a\" or \"b\"", "one of \"a\", \"b\", \"c\"".
Check one_of(std::vector<std::string> names);
}  // namespace allowed

}  // namespace grainfork
