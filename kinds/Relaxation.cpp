// `relaxation` (MODEL.md §7.7, docs/branches.md): the box frozen, the parent's dynamics
// continued; the analysis fits P(t) and τ(t) with stretched exponentials.
#include "kinds/Relaxation.hpp"

#include <algorithm>
#include <cstdio>

#include "analysis/RelaxationFit.hpp"
#include "engine/Error.hpp"

namespace grainfork {

namespace {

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

RelaxationFit no_fit(const std::string& reason) {
    RelaxationFit f;
    f.status = analysis::Status::no_fit;
    f.reason = reason;
    for (double* v : {&f.sigma_0, &f.sigma_c, &f.beta, &f.iota, &f.t_star, &f.sigma_c_err,
                      &f.beta_err, &f.iota_err, &f.t_star_err, &f.r_squared, &f.rms})
        *v = kNotAvailable;
    f.covariance.setConstant(kNotAvailable);
    return f;
}

/// fit_relaxation, reported as no_fit when t* lies beyond the record.
RelaxationFit fit(const std::vector<double>& t, const std::vector<double>& s) {
    const double record = t.empty() ? kNotAvailable : t.back();
    RelaxationFit f = analysis::fit_relaxation(t, s);
    // σ_0 is the first sample whatever the fit's outcome (the library leaves it unset when it
    // rejects the data before reading it).
    const double sigma_0 = s.empty() ? kNotAvailable : s.front();
    // ι* inside the record is not enough for a very stretched fit (β ≪ 1): t*, the mean
    // relaxation time, can still lie far beyond the record, and σ_c is then an extrapolation
    // (the paper requires t* ≪ T_r).
    if (f.ok() && !(f.t_star <= record)) {
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "t* = %.4g beyond the record duration %.4g (beta = %.3g, iota* = %.4g): "
                      "the relaxation is not resolved",
                      f.t_star, record, f.beta, f.iota);
        f = no_fit(buf);
        f.samples = s.size();
    }
    f.sigma_0 = sigma_0;
    return f;
}

const char* const kFitColumns[] = {"sigma_0", "sigma_c",  "sigma_c_err", "beta",       "beta_err",
                                   "iota",    "iota_err", "t_star",      "t_star_err", "r2",
                                   "rms",     "samples",  "status",      "reason"};

void add_cells(std::vector<Cell>& c, const RelaxationFit& f) {
    for (double v : {f.sigma_0, f.sigma_c, f.sigma_c_err, f.beta, f.beta_err, f.iota, f.iota_err,
                     f.t_star, f.t_star_err, f.r_squared, f.rms})
        c.emplace_back(v);
    c.emplace_back(std::uint64_t{f.samples});
    c.emplace_back(std::string(analysis::to_string(f.status)));
    c.emplace_back(f.reason);
}

void add_stats(std::vector<double>& s, const RelaxationFit& f, double sigma_yy) {
    for (double v : {f.sigma_0, f.sigma_c, f.sigma_c / sigma_yy, f.beta, f.iota, f.t_star})
        s.push_back(v);
}

double model(const RelaxationFit& f, double t) {
    return f.ok() ? analysis::relaxation_model(t, f.sigma_0, f.sigma_c, f.beta, f.iota)
                  : kNotAvailable;
}

class RelaxationTable final : public AnalysisTable {
  public:
    RelaxationTable() {
        name = "relaxation";
        curves = "relaxation_curves";
        curve_columns = {{"t", "t₀", "time since the first sample"},
                         {"P", "E·d̄", "pressure"},
                         {"tau", "E·d̄", "shear stress τ = −σ_xy"},
                         {"Z", "", "coordination number"},
                         {"P_fit", "E·d̄", "the fitted model at t (nan without a fit)"},
                         {"tau_fit", "E·d̄", "the fitted model at t (nan without a fit)"}};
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
    const AnalysisTable& table() const override {
        static const RelaxationTable t;
        return t;
    }
    std::vector<Column> columns() const override {
        static const char* const meaning[] = {"σ₀, the first sample (the state at the snapshot)",
                                              "residual stress σ_c",
                                              "its 1-sigma error",
                                              "exponent β (> 1 compressed, < 1 stretched)",
                                              "its 1-sigma error",
                                              "time scale ι*",
                                              "its 1-sigma error",
                                              "t* = (ι*/β)Γ(1/β)",
                                              "its 1-sigma error",
                                              "1 − Σr²/Σ(σ − mean σ)²",
                                              "RMS residual (samples after the first)",
                                              "samples in the record",
                                              "ok / no_fit",
                                              "why not"};
        static const char* const unit[] = {"E·d̄", "E·d̄", "E·d̄", "", "", "t₀", "t₀",
                                           "t₀",  "t₀",  "",    "", "", "",   ""};
        std::vector<Column> c;
        for (const char* q : {"P", "tau"})
            for (std::size_t k = 0; k < std::size(kFitColumns); ++k)
                c.push_back({std::string(q) + "_" + kFitColumns[k], unit[k],
                             std::string(q == std::string("P") ? "P: " : "τ: ") + meaning[k]});
        c.push_back({"Z_0", "", "coordination number at t = 0"});
        c.push_back({"Z_end", "", "coordination number at the end of the record"});
        return c;
    }
    std::vector<std::string> stats() const override {
        std::vector<std::string> s;
        for (const std::string q : {"P", "tau"})
            for (const char* c : {"sigma_0", "sigma_c", "c_over_syy", "beta", "iota", "t_star"})
                s.push_back(q + "_" + c);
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
        const RelaxationFit fp = fit(t, P), ft = fit(t, tau);
        KindCells c = cells(fp, ft, Z.empty() ? kNotAvailable : Z.front(),
                            Z.empty() ? kNotAvailable : Z.back(), run.sigma_yy);
        for (std::size_t k = 0; k < t.size(); ++k)
            c.curve.push_back({t[k], P[k], tau[k], k < Z.size() ? Z[k] : kNotAvailable,
                               model(fp, t[k]), model(ft, t[k])});
        return c;
    }
    KindCells no_result(const std::string& reason) const override {
        return cells(no_fit(reason), no_fit(reason), kNotAvailable, kNotAvailable, kNotAvailable);
    }

  private:
    static KindCells cells(const RelaxationFit& p, const RelaxationFit& tau, double z0,
                           double z_end, double sigma_yy) {
        KindCells c;
        add_cells(c.cells, p);
        add_cells(c.cells, tau);
        c.cells.emplace_back(z0);
        c.cells.emplace_back(z_end);
        add_stats(c.stats, p, sigma_yy);
        add_stats(c.stats, tau, sigma_yy);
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
              {"title", "Relaxation fits at the saved strains"},
              {"series", "shear stress $\\tau$|pressure $P$"}},
             {{{"order", "0"},
               {"columns", "tau_beta,P_beta"},
               {"label", "exponent $\\beta$"},
               {"title", "(a) relaxation exponent"}},
              {{"order", "1"},
               {"columns", "tau_t_star,P_t_star"},
               {"label", "$t^* = (\\iota^*/\\beta)\\,\\Gamma(1/\\beta)$ [$t_0$]"},
               {"title", "(b) characteristic relaxation time"},
               {"logy", "1"}},
              {{"order", "2"},
               {"columns", "P_c_over_syy"},
               {"label", "residual pressure $P_c/\\sigma_{yy}$"},
               {"title", "(c) residual pressure"}},
              {{"order", "3"},
               {"columns", "tau_c_over_syy"},
               {"label", "residual shear stress $\\tau_c/\\sigma_{yy}$"},
               {"title", "(d) residual shear stress"}}}},
            {"ensemble_residual_vs_damage", "ensemble_residual_vs_damage", true, 0, {}, {}},
        };
        return k;
    }();
    return k;
}

}  // namespace grainfork
