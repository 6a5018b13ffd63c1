#pragma once
#include <string>
#include <vector>

#include "kinds/BranchKind.hpp"

namespace grainfork {

/// Every branch kind, in the order of their analysis columns and figures: the one list a new
/// kind is added to (kinds/KindRegistry.cpp, docs/architecture.md "Adding a branch kind").
const std::vector<const BranchKind*>& branch_kinds();

/// The kind named `name`; grainfork::Error "<field> = \"<name>\": must be one of ..." otherwise.
const BranchKind& find_kind(const std::string& name, const std::string& field);

/// "oscillatory-shear, oscillatory-bulk, ...": every kind's name, for help texts and messages.
std::string kind_names();

/// The kinds a run has when [branches] kinds is not given (those with by_default).
std::vector<std::string> default_kinds();

/// Every kind's parameters, each [branches] key once, in registry order; two kinds that list the
/// same key must declare it alike (checked when the list is first built).
const std::vector<KindParam>& kind_params();
/// Their defaults, by key.
ParamValues default_kind_params();
/// The values of `kind`'s parameters taken from `all` (a configuration's [branches]).
ParamValues params_of(const BranchKind& kind, const ParamValues& all);

/// The analysis tables of the kinds, in the order of their first kind.
std::vector<const AnalysisTable*> analysis_tables();
/// The kinds whose table() is `t`, in registry order.
std::vector<const BranchKind*> kinds_of(const AnalysisTable& t);

}  // namespace grainfork
