#pragma once
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "engine/protocol/Protocol.hpp"
#include "engine/protocol/Stages.hpp"
#include "kinds/KindParam.hpp"
#include "kinds/Record.hpp"

namespace grainfork {

/// A table cell or a summary field: a number (NaN: not available), a count or a text.
using Cell = std::variant<double, std::uint64_t, std::string>;
/// Named cells in order: result.json "summary", a summary.json section.
using Fields = std::vector<std::pair<std::string, Cell>>;
/// Named texts in order (figure descriptions).
using Texts = std::vector<std::pair<std::string, std::string>>;

inline constexpr double kNotAvailable = std::numeric_limits<double>::quiet_NaN();

/// A column of an analysis table (docs/analysis.md).
struct Column {
    std::string name;
    std::string unit;  ///< "E·d̄", "t₀", "rad", "1/(E·d̄)", or "" (dimensionless, count, text)
    std::string meaning;
};

/// How a kind appears in a figure of scripts/plot.py, which reads it from summary.json (runs) or
/// ensemble.json (ensembles) "kinds": the figure's file name, the plot.py function that draws
/// it, the kind's place among the kinds drawn there, and the texts and panels it needs
/// (matplotlib mathtext; the keys are those the renderer reads, docs/analysis.md "Figures").
struct FigureRole {
    std::string figure;     ///< file name without extension: "moduli", "creep_curves", ...
    std::string renderer;   ///< "moduli", "loops", "curves", "per_strain", ...
    bool ensemble = false;  ///< an ensemble figure (ADIR/figures), else a run figure
    int order = 0;          ///< among the kinds of the same figure
    Texts text;             ///< e.g. {"label", "bulk modulus"}, {"color", "tab:red"}
    std::vector<Texts> panels;
};

/// What a kind's analysis gives for one snapshot's branch.
struct KindCells {
    std::vector<Cell> cells;    ///< one per BranchKind::columns()
    std::vector<double> stats;  ///< one per BranchKind::stats(): per-strain ensemble quantities
    /// Rows of its table's curve file (AnalysisTable::curve_columns each), possibly none.
    std::vector<std::vector<double>> curve;
};

/// What the analysis of a branch may need to know about its run.
struct RunContext {
    double sigma_yy = kNotAvailable;  ///< [shear] sigma_yy of the run's config.toml
    /// The paper's time unit t_N of the run, in τ (engine/Units.hpp; docs/analysis.md "Units and
    /// conventions"): [units] t_N of config.toml, else from its [material] kn.
    double t_N = kNotAvailable;
};

/// Records a branch test while it runs: an Observer (every step, unless it asks for fewer)
/// that fills a Record.
class BranchRecorder : public Observer {
  public:
    std::uint64_t every() const override { return 1; }
    Record& record() { return record_; }

  protected:
    explicit BranchRecorder(std::vector<std::string> columns) : record_(std::move(columns)) {}
    Record record_;
};

/// One table of a run's analysis, computed: index,target_strain,strain (per snapshot, kept by
/// the caller), the cells of its kinds' columns and of its own.
struct TableResult {
    std::vector<std::string> header;         ///< after index,target_strain,strain
    std::vector<double> target_strain;       ///< per row (snapshot)
    std::vector<std::vector<Cell>> rows;     ///< per row, one per header column
    std::vector<std::string> stat_names;     ///< ensemble quantities, after "strain"
    std::vector<std::vector<double>> stats;  ///< per row, one per stat_names
    /// Rows of the curve file: index, target_strain, then the table's curve_columns.
    std::vector<std::vector<double>> curves;
    Fields summary;  ///< summary.json section of the table
    /// Run-level numbers of runs.csv and conditions.csv (G_0, K_0).
    std::vector<std::pair<std::string, double>> run_values;

    std::optional<std::size_t> column(std::string_view name) const;
    /// The cell as a number (NaN if the column is missing or not a number).
    double number(std::size_t row, std::string_view name) const;
    /// The cell as a text ("" if the column is missing or not a text).
    std::string text(std::size_t row, std::string_view name) const;
    void add_column(std::string name, const std::vector<Cell>& per_row);
    void add_stat(std::string name, const std::vector<double>& per_row);
};

/// A table of the per-run analysis (docs/analysis.md): DIR/analysis/<name>.csv, one row per
/// snapshot, holding the columns of every kind whose table() it is (in registry order) and
/// then its own; the ensemble's <name>_stats.csv; optionally the curve file <curves>.csv; the
/// summary.json section <name>.
class AnalysisTable {
  public:
    virtual ~AnalysisTable() = default;
    std::string name;
    std::string curves;                 ///< curve file name without .csv, or ""
    std::vector<Column> curve_columns;  ///< after index,target_strain
    /// Adds what the table computes from all its rows once the kinds' cells are in (columns,
    /// ensemble quantities, summary fields, run values). The caller then adds "<q>_ok" summary
    /// counts for every "<q>_status" column.
    virtual void finish(TableResult&) const {}
};

/// A branch test kind: everything about it in one place (STYLE.md "A test kind is a
/// descriptor"; docs/architecture.md "Adding a branch kind"). The registry
/// (kinds/KindRegistry.hpp) lists every kind; config keys, spec.json, the CLI, the scheduler,
/// the analysis tables and the figures are derived from it.
class BranchKind {
  public:
    virtual ~BranchKind() = default;

    std::string name;     ///< "oscillatory-shear": spec.json kind, job directory, --kinds
    std::string imposed;  ///< one line: what the test imposes and records
    std::vector<KindParam> params;
    bool by_default = true;  ///< in the default [branches] kinds
    std::vector<FigureRole> figures;

    // --- running (in the branch process)
    /// Adjusts the start state made from the parent (the protocol record is already cleared;
    /// the box rate, still the parent's, is zeroed right after this).
    virtual void start(State& s, const ParamValues& p) const = 0;
    /// The state a test of this kind starts from, made from its parent: the protocol record
    /// cleared (the branch is a one-stage protocol of its own), start() applied and the affine
    /// box rate zeroed (the box stops moving with the parent's shear).
    State start_state(State parent, const ParamValues& p) const;
    /// The branch's one stage (it names itself after the kind).
    virtual std::unique_ptr<Stage> stage(const ParamValues& p) const = 0;
    /// What it records, for a simulation at its start state.
    virtual std::unique_ptr<BranchRecorder> recorder(const ParamValues& p,
                                                     const Simulation& sim) const = 0;
    /// result.json "summary" from the finished record; `dt` is the branch's time step.
    virtual Fields summary(const Record& r, const ParamValues& p, double dt) const = 0;
    /// The test's length in τ as its parameters set it (its whole steps cover it, at most one
    /// step more): the frames a configuration asks for beyond it are never reached (docs/
    /// branches.md "Frames").
    virtual double duration(const ParamValues& p) const = 0;

    // --- analysis (of its timeseries.csv, in grainfork analyze)
    virtual const AnalysisTable& table() const = 0;
    virtual std::vector<Column> columns() const = 0;
    virtual std::vector<std::string> stats() const = 0;
    /// The cells of one branch from its record; may throw (a missing column: grainfork::Error),
    /// the caller reports that as the record being unreadable.
    virtual KindCells analyze(const Columns& record, const ParamValues& p,
                              const RunContext& run) const = 0;
    /// The cells of a branch that cannot be used: numbers NaN, statuses no_fit with `reason`.
    virtual KindCells no_result(const std::string& reason) const = 0;
};

/// A BranchRecorder of log-spaced states: the stage start (step 0) and the log_spaced_steps(n,
/// samples) after it; sample() adds one row.
class LogSpacedRecorder : public BranchRecorder {
  public:
    /// To its next sample (the steps in between run as one).
    std::uint64_t steps_to_next(const Simulation& sim) const override;
    void on_event(const Event& e, Simulation& sim) override;

  protected:
    LogSpacedRecorder(std::vector<std::string> columns, std::uint64_t n, std::uint64_t samples);
    /// Called at the stage start, before the first sample.
    virtual void begin(const Simulation&) {}
    /// Adds the row of `sim` at step `k` and time `t`, both counted from the stage start.
    virtual void sample(const Simulation& sim, std::uint64_t k, double t) = 0;

  private:
    std::vector<std::uint64_t> steps_;
    std::size_t next_ = 0;
    double t0_ = 0.0;
    std::uint64_t step0_ = 0;
};

/// Steps covering `duration` at step `dt`: ceil(duration/dt), except that a ratio within 1e-9
/// of an integer counts as that integer (so 40·7.1e-4/1.4e-5-like products are not extended
/// by one step through rounding).
std::uint64_t whole_steps(double duration, double dt);

/// Steps (from the branch start) recorded by log-spaced records: 0, then `samples` values
/// round(n^(k/(samples−1))) for k = 0 … samples−1 (1 … n), duplicates dropped; n is always the
/// last one.
std::vector<std::uint64_t> log_spaced_steps(std::uint64_t n, std::uint64_t samples);

}  // namespace grainfork
