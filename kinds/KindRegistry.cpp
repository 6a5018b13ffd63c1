#include "kinds/KindRegistry.hpp"

#include <stdexcept>

#include "engine/Error.hpp"

namespace grainfork {

// Each defined in its kind's file (kinds/Oscillation.cpp, kinds/Relaxation.cpp, ...).
const BranchKind& oscillatory_shear();
const BranchKind& oscillatory_bulk();
const BranchKind& oscillatory_simple_shear();
const BranchKind& relaxation();
const BranchKind& creep();

const std::vector<const BranchKind*>& branch_kinds() {
    static const std::vector<const BranchKind*> all{
        &oscillatory_shear(),
        &oscillatory_bulk(),
        &oscillatory_simple_shear(),
        &relaxation(),
        &creep(),
    };
    return all;
}

const BranchKind& find_kind(const std::string& name, const std::string& field) {
    for (const BranchKind* k : branch_kinds())
        if (k->name == name) return *k;
    throw Error(field + " = \"" + name + "\": must be one of " + kind_names());
}

std::string kind_names() {
    std::string s;
    for (const BranchKind* k : branch_kinds()) s += (s.empty() ? "" : ", ") + k->name;
    return s;
}

std::vector<std::string> default_kinds() {
    std::vector<std::string> out;
    for (const BranchKind* k : branch_kinds())
        if (k->by_default) out.push_back(k->name);
    return out;
}

const std::vector<KindParam>& kind_params() {
    static const std::vector<KindParam> all = [] {
        std::vector<KindParam> out;
        for (const BranchKind* k : branch_kinds())
            for (const KindParam& p : k->params) {
                bool seen = false;
                for (const KindParam& q : out)
                    if (q.key == p.key) {
                        if (q.field != p.field || q.fallback != p.fallback)
                            throw std::logic_error("branch parameter " + p.key +
                                                   " declared differently by two kinds");
                        seen = true;
                    }
                if (!seen) out.push_back(p);
            }
        return out;
    }();
    return all;
}

ParamValues default_kind_params() {
    ParamValues v;
    for (const KindParam& p : kind_params()) v[p.key] = p.fallback;
    return v;
}

ParamValues params_of(const BranchKind& kind, const ParamValues& all) {
    ParamValues v;
    for (const KindParam& p : kind.params) {
        const auto it = all.find(p.key);
        v[p.key] = it != all.end() ? it->second : p.fallback;
    }
    return v;
}

std::vector<const AnalysisTable*> analysis_tables() {
    std::vector<const AnalysisTable*> out;
    for (const BranchKind* k : branch_kinds()) {
        bool seen = false;
        for (const AnalysisTable* t : out) seen = seen || t == &k->table();
        if (!seen) out.push_back(&k->table());
    }
    return out;
}

std::vector<const BranchKind*> kinds_of(const AnalysisTable& t) {
    std::vector<const BranchKind*> out;
    for (const BranchKind* k : branch_kinds())
        if (&k->table() == &t) out.push_back(k);
    return out;
}

}  // namespace grainfork
