#pragma once
#include <toml++/toml.h>

#include <cstdint>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "engine/Error.hpp"

namespace grainfork {

/// Copies every key of `from` into `into`, merging tables and replacing everything else.
inline void merge_tables(toml::table& into, const toml::table& from) {
    for (const auto& [k, v] : from) {
        if (const toml::table* t = v.as_table())
            if (toml::table* dst = into[k].as_table()) {
                merge_tables(*dst, *t);
                continue;
            }
        into.insert_or_assign(k, v);
    }
}

/// Typed reads of TOML values with the project's error messages: every failure is a
/// grainfork::Error "<file>: <key> <problem>", unknown keys of a section are named with the
/// list of known ones. A missing key leaves the output (its default) untouched.
struct TomlReader {
    std::string file;  ///< named in every message

    /// Parses `text`; a syntax error names the file and line.
    toml::table parse(const std::string& text) const {
        try {
            return toml::parse(text, file);
        } catch (const toml::parse_error& e) {
            fail("line " + std::to_string(e.source().begin.line) +
                 ": TOML syntax error: " + std::string(e.description()));
        }
    }

    [[noreturn]] void fail(const std::string& msg) const { throw Error(file + ": " + msg); }

    /// Rejects keys of `t` not in `known`, naming them `<prefix><key>` ("shear.rat",
    /// "loading[2].rat").
    void only_known_keys(const toml::table& t, const std::string& prefix,
                         const std::set<std::string>& known) const {
        for (const auto& [k, v] : t)
            if (!known.count(std::string(k.str()))) {
                std::string list;
                for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
                fail("unknown key '" + prefix + std::string(k.str()) + "' (known keys: " + list +
                     ")");
            }
    }

    /// The table [name] of root (nullptr if absent), its keys checked against `known`.
    const toml::table* section(const toml::table& root, const std::string& name,
                               const std::set<std::string>& known) const {
        const toml::node* n = root.get(name);
        if (!n) return nullptr;
        const toml::table* t = n->as_table();
        if (!t) fail("[" + name + "] must be a table");
        only_known_keys(*t, name + ".", known);
        return t;
    }

    void get(const toml::table* t, const std::string& sec, const char* key, double& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        if (auto v = n->as_floating_point())
            out = v->get();
        else if (auto i = n->as_integer())
            out = static_cast<double>(i->get());
        else
            fail(sec + "." + key + " must be a number");
    }
    void get(const toml::table* t, const std::string& sec, const char* key,
             std::uint64_t& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        auto i = n->as_integer();
        if (!i) fail(sec + "." + key + " must be an integer");
        if (i->get() < 0)
            fail(sec + "." + key + " = " + std::to_string(i->get()) + ": must be >= 0");
        out = static_cast<std::uint64_t>(i->get());
    }
    void get(const toml::table* t, const std::string& sec, const char* key, bool& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        auto b = n->as_boolean();
        if (!b) fail(sec + "." + key + " must be true or false");
        out = b->get();
    }
    void get(const toml::table* t, const std::string& sec, const char* key,
             std::string& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        auto s = n->as_string();
        if (!s) fail(sec + "." + key + " must be a string");
        out = s->get();
    }
    void get(const toml::table* t, const std::string& sec, const char* key,
             std::vector<double>& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        auto a = n->as_array();
        if (!a) fail(sec + "." + key + " must be an array of numbers");
        out.clear();
        for (const auto& e : *a) {
            if (auto v = e.as_floating_point())
                out.push_back(v->get());
            else if (auto i = e.as_integer())
                out.push_back(static_cast<double>(i->get()));
            else
                fail(sec + "." + key + " must be an array of numbers");
        }
    }
    void get(const toml::table* t, const std::string& sec, const char* key,
             std::vector<std::string>& out) const {
        if (!t) return;
        const toml::node* n = t->get(key);
        if (!n) return;
        auto a = n->as_array();
        if (!a) fail(sec + "." + key + " must be an array of strings");
        out.clear();
        for (const auto& e : *a) {
            auto v = e.as_string();
            if (!v) fail(sec + "." + key + " must be an array of strings");
            out.push_back(v->get());
        }
    }
    void check(bool ok, const std::string& key, double v, const std::string& allowed) const {
        if (ok) return;
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.17g", v);
        fail(key + " = " + buf + ": must be " + allowed);
    }
};

}  // namespace grainfork
