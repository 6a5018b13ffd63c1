// One test body for every branch kind of the registry (kinds/KindRegistry.hpp), so a new kind is
// tested by being registered: spec.json round trip and content address, [branches] keys round
// trip and validation, a short run that records what the descriptor says (and whose analysis from
// timeseries.csv equals the analysis of the record in memory), and determinism. Then the
// registry itself: unique names, one declaration per parameter, docs and figures that know
// every kind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include "BranchTestUtil.hpp"
#include "analysis/RunAnalysis.hpp"
#include "branches/BranchRunner.hpp"
#include "engine/Error.hpp"
#include "kinds/KindRegistry.hpp"
#include "snapshot/StateHash.hpp"

using namespace grainfork;
using namespace grainfork::test;
using ::testing::HasSubstr;

namespace {

/// A parent in mid-shear: the crystal sheared by 1e-4, grains moving a little.
State parent_state() {
    return sheared_crystal(1e-4, 1e-6);
}

/// Short-run values for the parameters that set a test's length (a new kind whose defaults
/// run long adds its own here).
const ParamValues& quick() {
    static const ParamValues q{
        {"cycles", std::uint64_t{4}}, {"fit_cycles", std::uint64_t{2}},
        {"relaxation_time", 0.05},    {"relaxation_samples", std::uint64_t{8}},
        {"creep_time", 0.05},         {"creep_samples", std::uint64_t{8}}};
    return q;
}

BranchSpec quick_spec(const BranchKind& k, const State& parent) {
    BranchSpec s =
        make_spec(k, RunConfig::from_string("", "defaults"), "parent.gfsnap", state_hash(parent));
    for (const auto& [key, v] : quick())
        if (s.params.count(key)) s.params[key] = v;
    return s;
}

/// Another allowed value of `p` (×1.5 or ×0.5 for a real, ±1 for a count), or nullopt for a
/// name (its alternatives are the kind's business).
std::optional<ParamValue> other_value(const KindParam& p, const ParamValues& all) {
    std::vector<ParamValue> candidates;
    if (const double* d = std::get_if<double>(&p.fallback)) candidates = {1.5 * *d, 0.5 * *d};
    if (const std::uint64_t* n = std::get_if<std::uint64_t>(&p.fallback))
        candidates = {*n + 1, *n - 1};
    for (const ParamValue& v : candidates) {
        ParamValues trial = all;
        trial[p.key] = v;
        if (param_problem({p}, trial, "").empty()) return v;
    }
    return std::nullopt;
}

bool same_cell(const Cell& a, const Cell& b) {
    if (a.index() != b.index()) return false;
    if (const double* x = std::get_if<double>(&a)) {
        const double y = std::get<double>(b);
        return (std::isnan(*x) && std::isnan(y)) || std::memcmp(x, &y, sizeof y) == 0;
    }
    return a == b;
}

class EveryKind : public ::testing::TestWithParam<const BranchKind*> {
  protected:
    const BranchKind& kind() const { return *GetParam(); }
};

TEST_P(EveryKind, SpecJsonRoundTripsAndAddressesContentOnly) {
    const RunConfig c = RunConfig::from_string("", "defaults");
    const BranchSpec s =
        make_spec(kind(), c, "snapshots/01_gamma_1.0000e-04.gfsnap", std::string(64, 'a'));
    const BranchSpec back = BranchSpec::from_json(s.to_json(), "spec.json");
    EXPECT_EQ(back, s);
    EXPECT_EQ(back.to_json(), s.to_json());
    // where the parent lies does not change what the job computes
    BranchSpec moved = s;
    moved.parent_snapshot = "/elsewhere/x.gfsnap";
    EXPECT_EQ(moved.spec_hash(), s.spec_hash());
    // every parameter is part of the content address, and survives the round trip
    for (const KindParam& p : kind().params) {
        SCOPED_TRACE(p.key);
        const auto v = other_value(p, s.params);
        if (!v) continue;
        BranchSpec t = s;
        t.params[p.key] = *v;
        EXPECT_NE(t.spec_hash(), s.spec_hash());
        EXPECT_EQ(BranchSpec::from_json(t.to_json(), "spec.json"), t);
    }
}

TEST_P(EveryKind, ConfigKeysRoundTripAndAreValidated) {
    const RunConfig defaults = RunConfig::from_string("", "defaults");
    std::string text = "[branches]\nkinds = [\"" + kind().name + "\"]\n";
    ParamValues expected = defaults.branches.params;
    for (const KindParam& p : kind().params)
        if (const auto v = other_value(p, defaults.branches.params)) {
            text += p.key + " = " + param_toml(*v) + "\n";
            expected[p.key] = *v;
        }
    const RunConfig c = RunConfig::from_string(text, "c.toml");
    EXPECT_EQ(c.branches.kinds, std::vector<std::string>{kind().name});
    EXPECT_EQ(c.branches.params, expected);
    const RunConfig d = RunConfig::from_string(c.to_toml(), "resolved.toml");
    EXPECT_EQ(d.to_toml(), c.to_toml());
    EXPECT_EQ(make_spec(kind(), d, "p", std::string(64, 'a')).params, params_of(kind(), expected));
    // a value out of range is rejected by key
    for (const KindParam& p : kind().params) {
        SCOPED_TRACE(p.key);
        const std::string bad = std::holds_alternative<double>(p.fallback)          ? "-1.0"
                                : std::holds_alternative<std::uint64_t>(p.fallback) ? "0"
                                                                                    : "\"nope\"";
        try {
            RunConfig::from_string("[branches]\n" + p.key + " = " + bad + "\n", "bad.toml");
            ADD_FAILURE() << p.key << " = " << bad << " accepted";
        } catch (const Error& e) {
            EXPECT_THAT(e.what(), HasSubstr("branches." + p.key + " = ")) << e.what();
        }
    }
}

TEST_P(EveryKind, RunRecordsWhatTheDescriptorSaysAndTheAnalysisReadsIt) {
    const State parent = parent_state();
    const BranchSpec spec = quick_spec(kind(), parent);
    const BranchOutput out = run_branch(parent, spec);
    ASSERT_TRUE(out.ok) << out.message;
    const Record& r = out.record;
    ASSERT_GT(r.rows(), 1u);
    EXPECT_EQ(r.step(0), 0u);  // the start state first
    std::string header = "step";
    for (const auto& c : r.columns()) header += "," + c;
    EXPECT_EQ(out.timeseries.substr(0, out.timeseries.find('\n')), header);
    // result.json holds the kind's summary, each field once
    std::set<std::string> names;
    for (const auto& [name, v] : out.summary) EXPECT_TRUE(names.insert(name).second) << name;
    EXPECT_FALSE(names.empty());
    const auto j = nlohmann::json::parse(out.result_json);
    EXPECT_EQ(j["kind"], kind().name);
    EXPECT_EQ(j["summary"].size(), names.size());

    // the analysis of the record: one cell per column, one value per ensemble quantity
    const RunContext run{parent.dynamics.deformation.y.target};
    const KindCells cells = kind().analyze(r, spec.params, run);
    ASSERT_EQ(cells.cells.size(), kind().columns().size());
    EXPECT_EQ(cells.stats.size(), kind().stats().size());
    for (const auto& row : cells.curve) EXPECT_EQ(row.size(), kind().table().curve_columns.size());
    const KindCells none = kind().no_result("branch missing");
    EXPECT_EQ(none.cells.size(), cells.cells.size());
    EXPECT_EQ(none.stats.size(), cells.stats.size());

    // ... and of the files a branch process writes: the same cells, bit for bit (timeseries.csv
    // holds 17 significant digits), so result.json and the tables agree by construction
    TempDir dir("kind-analysis");
    write_text_atomic(dir / "spec.json", spec.to_json());
    write_text_atomic(dir / "timeseries.csv", out.timeseries);
    write_text_atomic(dir / "result.json", out.result_json);
    const KindCells from_files = analysis::analyze_branch(dir.path(), kind(), run);
    ASSERT_EQ(from_files.cells.size(), cells.cells.size());
    for (std::size_t k = 0; k < cells.cells.size(); ++k)
        EXPECT_TRUE(same_cell(from_files.cells[k], cells.cells[k])) << kind().columns()[k].name;
    EXPECT_EQ(from_files.curve.size(), cells.curve.size());
}

TEST_P(EveryKind, SameBranchTwiceIsBitwiseIdentical) {
    const State parent = parent_state();
    const BranchSpec spec = quick_spec(kind(), parent);
    const BranchOutput a = run_branch(parent, spec), b = run_branch(parent, spec);
    ASSERT_TRUE(a.ok && b.ok);
    EXPECT_EQ(a.timeseries, b.timeseries);
    EXPECT_EQ(a.result_json, b.result_json);
    EXPECT_EQ(state_hash(a.final_state), state_hash(b.final_state));
}

INSTANTIATE_TEST_SUITE_P(Registry, EveryKind, ::testing::ValuesIn(branch_kinds()),
                         [](const ::testing::TestParamInfo<const BranchKind*>& i) {
                             std::string n = i.param->name;
                             for (char& c : n)
                                 if (c == '-') c = '_';
                             return n;
                         });

std::string source_file(const std::string& rel) {
    return slurp(fs::path(GRAINFORK_SOURCE_DIR) / rel);
}

TEST(KindRegistry, NamesParametersTablesDocsAndFiguresAgree) {
    std::set<std::string> names;
    for (const BranchKind* k : branch_kinds()) EXPECT_TRUE(names.insert(k->name).second);
    EXPECT_EQ(&find_kind("relaxation", "x"), branch_kinds()[3]);
    EXPECT_THROW(find_kind("relax", "x"), Error);
    EXPECT_NO_THROW(kind_params());  // every shared key declared alike
    std::set<std::string> keys{"kinds", "jobs", "retries", "timeout_seconds"};
    for (const KindParam& p : kind_params()) EXPECT_TRUE(keys.insert(p.key).second) << p.key;
    // the paper's four run by default
    EXPECT_EQ(default_kinds(),
              (std::vector<std::string>{"oscillatory-shear", "oscillatory-bulk",
                                        "oscillatory-simple-shear", "relaxation"}));
    // every table's columns are unique
    for (const AnalysisTable* t : analysis_tables()) {
        std::set<std::string> cols{"index", "target_strain", "strain"};
        for (const BranchKind* k : kinds_of(*t))
            for (const Column& c : k->columns())
                EXPECT_TRUE(cols.insert(c.name).second) << t->name << ": " << c.name;
    }
    // the docs name every kind, [branches] key and table; plot.py draws every renderer
    const std::string config = source_file("docs/config.md");
    const std::string branches = source_file("docs/branches.md");
    const std::string analysis = source_file("docs/analysis.md");
    const std::string plot = source_file("scripts/plot.py");
    for (const KindParam& p : kind_params())
        EXPECT_NE(config.find("| `" + p.key + "` |"), std::string::npos) << p.key;
    for (const BranchKind* k : branch_kinds()) {
        EXPECT_NE(branches.find("| `" + k->name + "` |"), std::string::npos) << k->name;
        for (const FigureRole& f : k->figures) {
            EXPECT_NE(plot.find("\"" + f.renderer + "\": "), std::string::npos) << f.renderer;
            EXPECT_NE(analysis.find("`" + f.figure + "`"), std::string::npos) << f.figure;
        }
    }
    for (const AnalysisTable* t : analysis_tables())
        EXPECT_NE(analysis.find("`" + t->name + ".csv`"), std::string::npos) << t->name;
}

}  // namespace
