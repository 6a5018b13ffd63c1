#include "kinds/KindParam.hpp"

#include <cmath>
#include <cstdio>

#include "engine/Error.hpp"

namespace grainfork {

namespace {

std::string g17(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

template <class T>
const T& typed(const ParamValues& v, const std::string& key, const char* type) {
    const auto it = v.find(key);
    if (it == v.end()) throw Error("branch parameter " + key + ": missing");
    if (const T* x = std::get_if<T>(&it->second)) return *x;
    throw Error("branch parameter " + key + ": must be " + type);
}

}  // namespace

std::string param_text(const ParamValue& v) {
    if (const double* d = std::get_if<double>(&v)) return g17(*d);
    if (const std::uint64_t* n = std::get_if<std::uint64_t>(&v)) return std::to_string(*n);
    return "\"" + std::get<std::string>(v) + "\"";
}

std::string param_toml(const ParamValue& v) {
    if (const double* d = std::get_if<double>(&v)) {
        std::string s = g17(*d);
        if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep TOML floats floats
        return s;
    }
    return param_text(v);
}

std::string param_problem(const std::vector<KindParam>& params, const ParamValues& values,
                          const std::string& prefix) {
    for (const KindParam& p : params) {
        const auto it = values.find(p.key);
        if (it == values.end()) return prefix + p.key + ": missing";
        const std::string allowed = p.check ? p.check(it->second, values) : "";
        if (!allowed.empty())
            return prefix + p.key + " = " + param_text(it->second) + ": must be " + allowed;
    }
    return "";
}

double real_param(const ParamValues& v, const std::string& key) {
    return typed<double>(v, key, "a number");
}

std::uint64_t count_param(const ParamValues& v, const std::string& key) {
    return typed<std::uint64_t>(v, key, "an integer >= 0");
}

const std::string& name_param(const ParamValues& v, const std::string& key) {
    return typed<std::string>(v, key, "a string");
}

namespace allowed {

Check when(std::function<bool(double)> ok, std::string text) {
    return [ok = std::move(ok), text = std::move(text)](const ParamValue& v,
                                                        const ParamValues&) -> std::string {
        double x = NAN;
        if (const double* d = std::get_if<double>(&v)) x = *d;
        if (const std::uint64_t* n = std::get_if<std::uint64_t>(&v)) x = static_cast<double>(*n);
        return std::isfinite(x) && ok(x) ? "" : text;
    };
}

Check one_of(std::vector<std::string> names) {
    std::string text;
    for (std::size_t k = 0; k < names.size(); ++k)
        text += std::string(k == 0 ? "" : names.size() == 2 ? " or " : ", ") + '"' + names[k] + '"';
    if (names.size() > 2) text = "one of " + text;
    return
        [names = std::move(names), text](const ParamValue& v, const ParamValues&) -> std::string {
            const std::string* s = std::get_if<std::string>(&v);
            for (const std::string& n : names)
                if (s && *s == n) return "";
            return text;
        };
}

}  // namespace allowed

}  // namespace grainfork
