#pragma once
#include <string>
#include <vector>

#include "kinds/BranchKind.hpp"

namespace grainfork {

struct RunConfig;

/// One job: which test, with which parameters, from which parent state. Content-addressed by
/// (parent_hash, spec_hash): spec_hash() digests the kind and the parameters only, never paths
/// or times.
struct BranchSpec {
    const BranchKind* kind = nullptr;
    /// Parent snapshot: relative to the run directory, or absolute for a snapshot outside one.
    std::string parent_snapshot;
    std::string parent_hash;  ///< state hash of the parent
    ParamValues params;       ///< the kind's parameters, by [branches] key
    /// Times from the branch start, in τ, at which the branch saves its whole state ([branches]
    /// frames × t_N for the kinds of frame_kinds, converted where the spec is made); increasing,
    /// > 0; empty: none (docs/branches.md "Frames").
    std::vector<double> frames;

    /// Lowercase hex SHA-256 of "grainfork.branch.v1\n" + the canonical JSON (sorted keys,
    /// shortest round-trip numbers) of {"kind", "params"}, params by their spec.json fields
    /// (a parameter with omit_default left out while it has its default), plus "frames" when
    /// there are any (so a spec without frames keeps the address it had before frames existed).
    std::string spec_hash() const;
    /// spec.json: {"kind", "parent_snapshot", "parent_hash", "params", "frames" (only when there
    /// are any), "spec_hash"}.
    std::string to_json() const;
    /// Parses spec.json; grainfork::Error names `name` and the problem (a spec_hash that does
    /// not match the content counts as damage).
    static BranchSpec from_json(const std::string& text, const std::string& name);
    /// Validates the parameters (the message names the field, value and range).
    void validate() const;
    bool operator==(const BranchSpec&) const = default;
};

/// The spec of `kind` from the [branches] parameters of `c` for the given parent.
BranchSpec make_spec(const BranchKind& kind, const RunConfig& c, const std::string& parent_snapshot,
                     const std::string& parent_hash);

/// Parses a comma-separated or repeated list of kind names (for --kinds), duplicates dropped.
std::vector<const BranchKind*> parse_kinds(const std::vector<std::string>& names,
                                           const std::string& field);

}  // namespace grainfork
