// `relaxation` (MODEL.md §7.7, docs/branches.md): the box frozen, the parent's dynamics
// continued; the analysis fits P(t) and τ(t) with stretched exponentials.
#include "kinds/Relaxation.hpp"

#include <algorithm>
#include <cmath>

#include "analysis/RelaxationFit.hpp"
#include "engine/Error.hpp"

namespace grainfork {

namespace {

using analysis::RelaxationAnalysis;
using analysis::RelaxationFit;

const std::vector<KindParam>& relaxation_params() {
    using allowed::when;
    static const std::vector<KindParam> p{
        {"relaxation_time", "duration", 5.7e3, "τ",
         "duration T_r; the relaxation keeps the shear's Δt",
         when([](double v) { return v > 0.0; }, "> 0")},
        {"relaxation_samples", "samples", std::uint64_t{200}, "",
         "log-spaced record times in (0, T_r], plus t = 0",
         when([](double v) { return v >= 2 && v <= 1e6; }, "in [2, 1e6]")},
        {"relaxation_start_velocity", "start_velocity", std::string("non-affine"), "",
         "velocities it starts from: \"non-affine\" (as stored, LAMMPS `remap x`) or "
         "\"streaming\" (plus the affine flow of the stopped shear)",
         allowed::one_of({"non-affine", "streaming"}), /*omit_default=*/true},
    };
    return p;
}

/// Every box degree of freedom fixed, velocities kept, the parent's Δt, whole steps covering
/// the duration.
class RelaxationTestStage final : public FixedStepsStage {
  public:
    explicit RelaxationTestStage(const RelaxationParams& p) : p_(p) {}
    std::string name() const override { return "relaxation"; }
    void begin(Simulation& sim) const override {
        Dynamics dyn = sim.dynamics();
        dyn.deformation = Deformation{};
        sim.set_dynamics(dyn);
        sim.protocol().aux = static_cast<double>(whole_steps(p_.duration, dyn.dt));
    }

  private:
    RelaxationParams p_;
};

class RelaxationRecorder final : public LogSpacedRecorder {
  public:
    RelaxationRecorder(const RelaxationParams& p, double dt)
        : LogSpacedRecorder({"time", "P", "tau", "sxx", "syy", "sxy", "Z", "Z_nr", "ke"},
                            whole_steps(p.duration, dt), p.samples) {}

  private:
    void sample(const Simulation& sim, std::uint64_t k, double t) override {
        const Observables o = sim.observe();
        record_.add(k, {t, o.pressure, o.tau, o.sxx, o.syy, o.sxy, o.z, o.z_nonrattler, o.ke});
    }
};

/// The analysis of a record that cannot be used (missing, failed, unreadable): every number NaN,
/// the paper's analysis and the free fit both no_fit with `reason`.
RelaxationAnalysis no_result_for(const std::string& reason) {
    RelaxationAnalysis r;
    r.status = analysis::RelaxationStatus::no_fit;
    r.reason = reason;
    for (double* v : {&r.sigma_0, &r.residual.value, &r.residual.err, &r.residual.scatter,
                      &r.residual.window_begin, &r.beta, &r.beta_err, &r.iota, &r.iota_err,
                      &r.t_star, &r.t_star_err, &r.r_squared, &r.rms, &r.duration})
        *v = kNotAvailable;
    r.covariance.setConstant(kNotAvailable);
    RelaxationFit& f = r.free;
    f.status = analysis::Status::no_fit;
    f.reason = reason;
    for (double* v : {&f.sigma_0, &f.sigma_c, &f.beta, &f.iota, &f.t_star, &f.sigma_c_err,
                      &f.beta_err, &f.iota_err, &f.t_star_err, &f.r_squared, &f.rms})
        *v = kNotAvailable;
    f.covariance.setConstant(kNotAvailable);
    return r;
}

/// The columns of each of P and τ (prefixed "P_", "tau_"): name, unit, meaning. The first 14
/// are those of the tables written before the paper's definition (same names, σ_c now the
/// final-window mean and β, ι*, t* fitted with it fixed).
struct FitColumn {
    const char* name;
    const char* unit;
    const char* meaning;
};
const FitColumn kFitColumns[] = {
    {"sigma_0", "E·d̄", "σ₀, the first sample (the state at the snapshot)"},
    {"sigma_c", "E·d̄", "residual stress σ_c: mean over the final window t ≥ T_r/2 (always finite)"},
    {"sigma_c_err", "E·d̄", "its standard error s/sqrt(m)"},
    {"beta", "", "exponent β (> 1 compressed, < 1 stretched), σ_c fixed"},
    {"beta_err", "", "its 1-sigma error"},
    {"iota", "t₀", "time scale ι*, σ_c fixed"},
    {"iota_err", "t₀", "its 1-sigma error"},
    {"t_star", "t₀", "t* = (ι*/β)Γ(1/β)"},
    {"t_star_err", "t₀", "its 1-sigma error"},
    {"r2", "", "1 − Σr²/Σ(σ − mean σ)²"},
    {"rms", "E·d̄", "RMS residual (samples after the first)"},
    {"samples", "", "samples in the record"},
    {"status", "", "ok / no_decay / no_fit"},
    {"reason", "", "why not"},
    {"sigma_c_samples", "", "m, the samples σ_c averages"},
    {"sigma_c_t_begin", "t₀", "time of the first of them"},
    {"finished", "", "1: ok and t* ≤ T_r/10 (the decay finished within the record), else 0"},
    {"t_star_over_tN", "t_N", "t* over t_N = 2π sqrt(m̄/(d̄ K_N))"},
    {"t_star_over_tN_err", "t_N", "its 1-sigma error"},
    {"iota_over_tN", "t_N", "ι* over t_N"},
    {"iota_over_tN_err", "t_N", "its 1-sigma error"},
    {"free_sigma_c", "E·d̄", "free fit (σ_c a third parameter): σ_c"},
    {"free_sigma_c_err", "E·d̄", "free fit: its 1-sigma error"},
    {"free_beta", "", "free fit: β"},
    {"free_beta_err", "", "free fit: its 1-sigma error"},
    {"free_iota", "t₀", "free fit: ι*"},
    {"free_iota_err", "t₀", "free fit: its 1-sigma error"},
    {"free_t_star", "t₀", "free fit: t*"},
    {"free_t_star_err", "t₀", "free fit: its 1-sigma error"},
    {"free_status", "", "free fit: ok / no_fit"},
    {"free_reason", "", "free fit: why not"},
};

void add_cells(std::vector<Cell>& c, const RelaxationAnalysis& r, double t_n) {
    const RelaxationFit& f = r.free;
    for (double v : {r.sigma_0, r.sigma_c(), r.residual.err, r.beta, r.beta_err, r.iota, r.iota_err,
                     r.t_star, r.t_star_err, r.r_squared, r.rms})
        c.emplace_back(v);
    c.emplace_back(std::uint64_t{r.samples});
    c.emplace_back(std::string(analysis::to_string(r.status)));
    c.emplace_back(r.reason);
    c.emplace_back(std::uint64_t{r.residual.samples});
    c.emplace_back(r.residual.window_begin);
    c.emplace_back(std::uint64_t{r.ok() && r.finished});
    for (double v : {r.t_star / t_n, r.t_star_err / t_n, r.iota / t_n, r.iota_err / t_n, f.sigma_c,
                     f.sigma_c_err, f.beta, f.beta_err, f.iota, f.iota_err, f.t_star, f.t_star_err})
        c.emplace_back(v);
    c.emplace_back(std::string(analysis::to_string(f.status)));
    c.emplace_back(f.reason);
}

/// The per-strain ensemble quantities of each of P and τ (relaxation_stats.csv).
const char* const kStats[] = {"sigma_0",    "sigma_c",  "c_over_syy",     "beta",
                              "iota",       "t_star",   "t_star_over_tN", "iota_over_tN",
                              "finished",   "no_decay", "free_sigma_c",   "free_beta",
                              "free_t_star"};

void add_stats(std::vector<double>& s, const RelaxationAnalysis& r, double sigma_yy, double t_n) {
    const bool read = r.samples > 0 && std::isfinite(r.sigma_0);
    // finished: the fraction of the fits that finished; no_decay: of the readable records
    const double finished = r.ok() ? (r.finished ? 1.0 : 0.0) : kNotAvailable;
    const double no_decay =
        read ? (r.status == analysis::RelaxationStatus::no_decay ? 1.0 : 0.0) : kNotAvailable;
    for (double v :
         {r.sigma_0, r.sigma_c(), r.sigma_c() / sigma_yy, r.beta, r.iota, r.t_star, r.t_star / t_n,
          r.iota / t_n, finished, no_decay, r.free.sigma_c, r.free.beta, r.free.t_star})
        s.push_back(v);
}

double model(const RelaxationAnalysis& r, double t) {
    return r.ok() ? analysis::relaxation_model(t, r.sigma_0, r.sigma_c(), r.beta, r.iota)
                  : kNotAvailable;
}

class RelaxationTable final : public AnalysisTable {
  public:
    RelaxationTable() {
        name = "relaxation";
        curves = "relaxation_curves";
        curve_columns = {
            {"t", "t₀", "time since the first sample"},
            {"P", "E·d̄", "pressure"},
            {"tau", "E·d̄", "shear stress τ = −σ_xy"},
            {"Z", "", "coordination number"},
            {"P_fit", "E·d̄", "the fitted model at t (σ_c fixed; nan without a fit)"},
            {"tau_fit", "E·d̄", "the fitted model at t (σ_c fixed; nan without a fit)"}};
    }
    /// Counts for summary.json besides the caller's "<q>_ok": "<q>_no_decay", "<q>_no_fit",
    /// "<q>_finished" and "<q>_sigma_c" (snapshots with a finite σ_c).
    void finish(TableResult& t) const override {
        for (const std::string q : {"P", "tau"}) {
            std::uint64_t no_decay = 0, no_fit = 0, finished = 0, sigma_c = 0;
            for (std::size_t r = 0; r < t.rows.size(); ++r) {
                const std::string status = t.text(r, q + "_status");
                no_decay += status == "no_decay";
                no_fit += status == "no_fit";
                finished += t.number(r, q + "_finished") == 1.0;
                sigma_c += std::isfinite(t.number(r, q + "_sigma_c"));
            }
            t.summary.push_back({q + "_no_decay", no_decay});
            t.summary.push_back({q + "_no_fit", no_fit});
            t.summary.push_back({q + "_finished", finished});
            t.summary.push_back({q + "_sigma_c", sigma_c});
        }
    }
};

class RelaxationKind final : public BranchKind {
  public:
    void start(State& s, const ParamValues& p) const override {
        if (RelaxationParams::from(p).start == "streaming") {
            add_streaming_velocity(s);
            s.forces_valid = false;  // their damping terms saw the old velocities
        }
    }
    std::unique_ptr<Stage> stage(const ParamValues& p) const override {
        return std::make_unique<RelaxationTestStage>(RelaxationParams::from(p));
    }
    std::unique_ptr<BranchRecorder> recorder(const ParamValues& p,
                                             const Simulation& sim) const override {
        return std::make_unique<RelaxationRecorder>(RelaxationParams::from(p), sim.dynamics().dt);
    }
    /// σ_0 at t = 0, σ_c the residual stress as the analysis defines it
    /// (analysis::residual_stress: the mean over the second half of the record, t ≥ T_r/2, with
    /// its standard error), for P and τ.
    Fields summary(const Record& r, const ParamValues&, double dt) const override {
        const std::vector<double> t = r.numbers("time"), P = r.numbers("P"), tau = r.numbers("tau");
        const std::size_t n = r.rows();
        double p0 = 0.0, tau0 = 0.0, tail_start = 0.0;
        analysis::ResidualStress pc, tc;
        if (n > 0) {
            p0 = P.front();
            tau0 = tau.front();
            pc = analysis::residual_stress(t, P);
            tc = analysis::residual_stress(t, tau);
            tail_start = t.front() + pc.window_begin;
        }
        return {{"P_0", p0},
                {"P_c", pc.value},
                {"tau_0", tau0},
                {"tau_c", tc.value},
                {"P_c_err", pc.err},
                {"tau_c_err", tc.err},
                {"tail_rows", std::uint64_t{pc.samples}},
                {"tail_start_time", tail_start},
                {"samples", std::uint64_t{n}},
                {"steps", n == 0 ? std::uint64_t{0} : r.step(n - 1)},
                {"dt", dt}};
    }
    double duration(const ParamValues& p) const override {
        return RelaxationParams::from(p).duration;
    }
    const AnalysisTable& table() const override {
        static const RelaxationTable t;
        return t;
    }
    std::vector<Column> columns() const override {
        std::vector<Column> c;
        for (const char* q : {"P", "tau"})
            for (const FitColumn& f : kFitColumns)
                c.push_back({std::string(q) + "_" + f.name, f.unit,
                             std::string(q == std::string("P") ? "P: " : "τ: ") + f.meaning});
        c.push_back({"Z_0", "", "coordination number at t = 0"});
        c.push_back({"Z_end", "", "coordination number at the end of the record"});
        c.push_back({"T_r", "t₀", "duration of the record (last sample time − first)"});
        return c;
    }
    std::vector<std::string> stats() const override {
        std::vector<std::string> s;
        for (const std::string q : {"P", "tau"})
            for (const char* c : kStats) s.push_back(q + "_" + c);
        s.push_back("Z_0");
        s.push_back("Z_end");
        return s;
    }
    KindCells analyze(const Columns& rec, const ParamValues&,
                      const RunContext& run) const override {
        std::vector<double> t = rec.numbers("time");
        const std::vector<double> P = rec.numbers("P"), tau = rec.numbers("tau");
        const std::vector<double> Z = rec.has("Z") ? rec.numbers("Z") : std::vector<double>{};
        // t from the first sample (the record starts at the snapshot state, docs/branches.md)
        if (!t.empty()) {
            const double t0 = t.front();
            for (double& x : t) x -= t0;
        }
        const RelaxationAnalysis fp = analysis::analyze_relaxation(t, P);
        const RelaxationAnalysis ft = analysis::analyze_relaxation(t, tau);
        KindCells c = cells(fp, ft, Z.empty() ? kNotAvailable : Z.front(),
                            Z.empty() ? kNotAvailable : Z.back(), run);
        for (std::size_t k = 0; k < t.size(); ++k)
            c.curve.push_back({t[k], P[k], tau[k], k < Z.size() ? Z[k] : kNotAvailable,
                               model(fp, t[k]), model(ft, t[k])});
        return c;
    }
    KindCells no_result(const std::string& reason) const override {
        return cells(no_result_for(reason), no_result_for(reason), kNotAvailable, kNotAvailable,
                     RunContext{});
    }

  private:
    static KindCells cells(const RelaxationAnalysis& p, const RelaxationAnalysis& tau, double z0,
                           double z_end, const RunContext& run) {
        KindCells c;
        add_cells(c.cells, p, run.t_N);
        add_cells(c.cells, tau, run.t_N);
        c.cells.emplace_back(z0);
        c.cells.emplace_back(z_end);
        c.cells.emplace_back(p.duration);
        add_stats(c.stats, p, run.sigma_yy, run.t_N);
        add_stats(c.stats, tau, run.sigma_yy, run.t_N);
        c.stats.push_back(z0);
        c.stats.push_back(z_end);
        return c;
    }
};

}  // namespace

RelaxationParams RelaxationParams::from(const ParamValues& p) {
    return {real_param(p, "relaxation_time"), count_param(p, "relaxation_samples"),
            name_param(p, "relaxation_start_velocity")};
}

std::vector<std::uint64_t> relaxation_sample_steps(const RelaxationParams& p, double dt) {
    return log_spaced_steps(whole_steps(p.duration, dt), p.samples);
}

void add_streaming_velocity(State& s) {
    const Box& b = s.box;
    const Box& r = s.box_rate;
    // L = Ḣ H⁻¹ for H = [[lx, xy], [0, ly]] (the gradient "consistent" kinematics uses)
    const double g00 = r.lx / b.lx;
    const double g01 = (r.xy - g00 * b.xy) / b.ly;
    const double g11 = r.ly / b.ly;
    Particles& p = s.particles;
    const std::size_t n = p.size();
    std::vector<std::size_t> by_id(n);
    for (std::size_t i = 0; i < n; ++i) by_id[i] = i;
    std::sort(by_id.begin(), by_id.end(),
              [&](std::size_t a, std::size_t c) { return p.id[a] < p.id[c]; });
    double mass = 0.0, px = 0.0, py = 0.0;  // id order: the same sums for any storage order
    for (std::size_t i : by_id) {
        mass += p.mass[i];
        px += p.mass[i] * (g00 * p.x[i] + g01 * p.y[i]);
        py += p.mass[i] * (g11 * p.y[i]);
    }
    const double ux = px / mass, uy = py / mass;
    for (std::size_t i = 0; i < n; ++i) {
        p.vx[i] += (g00 * p.x[i] + g01 * p.y[i]) - ux;
        p.vy[i] += g11 * p.y[i] - uy;
    }
}

const BranchKind& relaxation() {
    static const RelaxationKind k = [] {
        RelaxationKind k;
        k.name = "relaxation";
        k.imposed =
            "box frozen, velocities kept (or streaming), the parent's Δt; records P, τ, "
            "Z at log-spaced times";
        k.params = relaxation_params();
        k.figures = {
            {"relaxation_curves",
             "curves",
             false,
             0,
             {{"title", "Relaxation at fixed box, started from each snapshot"},
              {"x", "t"},
              {"xlabel", "time $t$ since the start of the test [$t_0$]"},
              {"fit_label", "fit $\\sigma_c + (\\sigma_0-\\sigma_c)\\,e^{-(t/\\iota^*)^\\beta}$"}},
             {{{"y", "P"},
               {"label", "pressure $P$"},
               {"stress", "1"},
               {"fit", "P_fit"},
               {"title", "(a) pressure"}},
              {{"y", "tau"},
               {"label", "shear stress $\\tau$"},
               {"stress", "1"},
               {"fit", "tau_fit"},
               {"title", "(b) shear stress"}},
              {{"y", "Z"},
               {"label", "coordination number $Z$"},
               {"title", "(c) coordination number"}}}},
            {"relaxation_parameters", "relaxation_parameters", false, 0, {}, {}},
            {"residual_vs_damage", "residual_vs_damage", false, 0, {}, {}},
            {"ensemble_relaxation",
             "per_strain",
             true,
             0,
             {{"table", "relaxation_stats"},
              {"title",
               "Relaxation at the saved strains (β, t*: σ_c fixed; σ_c: final-window mean)"},
              {"series", "shear stress $\\tau$|pressure $P$"}},
             {{{"order", "0"},
               {"columns", "tau_beta,P_beta"},
               {"label", "exponent $\\beta$"},
               {"title", "(a) relaxation exponent"}},
              {{"order", "1"},
               {"columns", "tau_t_star,P_t_star"},
               {"label", "$t^* = (\\iota^*/\\beta)\\,\\Gamma(1/\\beta)$ [$t_0$]"},
               {"title", "(b) characteristic relaxation time"},
               {"logy", "1"},
               {"t_N_axis", "1"}},
              {{"order", "2"},
               {"columns", "P_c_over_syy"},
               {"label", "residual pressure $P_c/\\sigma_{yy}$"},
               {"title", "(c) residual pressure"}},
              {{"order", "3"},
               {"columns", "tau_c_over_syy"},
               {"label", "residual shear stress $\\tau_c/\\sigma_{yy}$"},
               {"title", "(d) residual shear stress"},
               {"reference", "mu_1"}}}},
            {"ensemble_residual_vs_damage", "ensemble_residual_vs_damage", true, 0, {}, {}},
        };
        return k;
    }();
    return k;
}

}  // namespace grainfork
