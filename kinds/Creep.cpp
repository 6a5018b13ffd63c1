// `creep` (docs/branches.md): the shear stress held at a fraction of the snapshot's by the
// stress-controlled tilt, σ_yy held as in the shear, the strain recorded against time; the
// analysis gives the creep compliance J(t) = γ(t)/τ_hold.
#include <cmath>

#include "kinds/BranchKind.hpp"

namespace grainfork {

namespace {

const std::vector<KindParam>& creep_params() {
    using allowed::when;
    static const std::vector<KindParam> p{
        {"creep_fraction", "fraction", 1.0, "",
         "the shear stress held, as a fraction of the snapshot's τ (1: its value)",
         when([](double v) { return v >= 0.0 && v <= 10.0; }, "in [0, 10]")},
        {"creep_time", "duration", 5.7e3, "τ", "duration; the creep test keeps the shear's Δt",
         when([](double v) { return v > 0.0; }, "> 0")},
        {"creep_samples", "samples", std::uint64_t{200}, "",
         "log-spaced record times in (0, duration], plus t = 0",
         when([](double v) { return v >= 2 && v <= 1e6; }, "in [2, 1e6]")},
        {"creep_t_p", "t_p", 1.0, "τ", "time constant t_p of the tilt's stress control",
         when([](double v) { return v > 0.0; }, "> 0")},
        {"creep_b_ref", "b_ref", 1e-2, "E·d̄",
         "reference modulus B_ref of the tilt's stress control",
         when([](double v) { return v > 0.0; }, "> 0")},
    };
    return p;
}

/// No compliance below this |τ_hold|/P: a held stress indistinguishable from zero (e.g. the
/// unsheared snapshot) would give J = γ/τ of noise.
constexpr double kMinHeld = 1e-3;

/// L_x fixed; σ_yy held as the parent held it (its stress drive on σ_yy: target, t_p, B_ref),
/// L_y fixed if it had none; the tilt holding τ at fraction × τ_0, τ_0 of the start state's
/// evaluation (the snapshot's forces); the parent's Δt; whole steps covering the duration.
class CreepStage final : public FixedStepsStage {
  public:
    explicit CreepStage(const ParamValues& p) : p_(p) {}
    std::string name() const override { return "creep"; }
    void begin(Simulation& sim) const override {
        Dynamics dyn = sim.dynamics();
        Deformation d;
        if (dyn.deformation.y.mode == AxisDrive::Mode::Stress &&
            dyn.deformation.y.component == StressComponent::YY)
            d.y = dyn.deformation.y;
        d.xy = AxisDrive::stress(real_param(p_, "creep_fraction") * sim.observe().tau,
                                 StressComponent::Shear, real_param(p_, "creep_t_p"),
                                 real_param(p_, "creep_b_ref"));
        dyn.deformation = d;
        sim.set_dynamics(dyn);
        sim.protocol().aux = static_cast<double>(whole_steps(real_param(p_, "creep_time"), dyn.dt));
    }

  private:
    ParamValues p_;
};

/// strain = γ − γ_0, the shear strain accumulated since the start (Σ Δxy/L_y, flips undone),
/// paired with stress = τ = −σ_xy of the same configuration.
class CreepRecorder final : public LogSpacedRecorder {
  public:
    CreepRecorder(const ParamValues& p, double dt)
        : LogSpacedRecorder({"time", "strain", "stress", "P", "sxx", "syy", "sxy", "Z", "ke"},
                            whole_steps(real_param(p, "creep_time"), dt),
                            count_param(p, "creep_samples")) {}

  private:
    void begin(const Simulation& sim) override { strain0_ = sim.observe().strain; }
    void sample(const Simulation& sim, std::uint64_t k, double t) override {
        const Observables o = sim.observe();
        record_.add(k, {t, o.strain - strain0_, o.tau, o.pressure, o.sxx, o.syy, o.sxy, o.z, o.ke});
    }
    double strain0_ = 0.0;
};

class CreepTable final : public AnalysisTable {
  public:
    CreepTable() {
        name = "creep";
        curves = "creep_curves";
        curve_columns = {{"t", "t₀", "time since the start of the test"},
                         {"strain", "", "γ − γ_0, the shear strain since the start"},
                         {"tau", "E·d̄", "shear stress τ = −σ_xy"},
                         {"J", "1/(E·d̄)", "creep compliance J = (γ − γ_0)/τ_hold"}};
    }
};

/// What the record says: the held stress, the end of the record and its creep rate.
struct CreepResult {
    double tau_0 = kNotAvailable, tau_hold = kNotAvailable, tau_mean = kNotAvailable;
    double gamma_end = kNotAvailable, J_end = kNotAvailable, rate = kNotAvailable;
    std::uint64_t samples = 0;
    std::string status = "no_fit", reason;
};

/// Least-squares slope of y against t over the rows of the last decade of t (t ≥ t_end/10),
/// at least the last two.
double end_rate(const std::vector<double>& t, const std::vector<double>& y) {
    const std::size_t n = t.size();
    std::size_t first = n - 2;
    while (first > 0 && t[first - 1] >= 0.1 * t.back()) --first;
    double mt = 0.0, my = 0.0;
    for (std::size_t k = first; k < n; ++k) mt += t[k], my += y[k];
    mt /= static_cast<double>(n - first);
    my /= static_cast<double>(n - first);
    double stt = 0.0, sty = 0.0;
    for (std::size_t k = first; k < n; ++k) {
        stt += (t[k] - mt) * (t[k] - mt);
        sty += (t[k] - mt) * (y[k] - my);
    }
    return sty / stt;
}

CreepResult creep_result(const Columns& rec, const ParamValues& p) {
    CreepResult r;
    const std::vector<double> t = rec.numbers("time"), g = rec.numbers("strain"),
                              tau = rec.numbers("stress"), P = rec.numbers("P");
    r.samples = t.size();
    if (t.size() < 3) {
        r.reason = "too few samples: " + std::to_string(t.size()) + " < 3";
        return r;
    }
    for (std::size_t k = 0; k < t.size(); ++k)
        if (!std::isfinite(t[k]) || !std::isfinite(g[k]) || !std::isfinite(tau[k])) {
            r.reason = "non-finite value in the record at sample " + std::to_string(k);
            return r;
        }
    // the held stress is the stage's target: fraction × τ of the start state (row 0)
    r.tau_0 = tau.front();
    r.tau_hold = real_param(p, "creep_fraction") * r.tau_0;
    const std::size_t half = t.size() / 2;
    double sum = 0.0;
    for (std::size_t k = half; k < t.size(); ++k) sum += tau[k];
    r.tau_mean = sum / static_cast<double>(t.size() - half);
    r.gamma_end = g.back();
    r.rate = end_rate(t, g);
    if (!(std::abs(r.tau_hold) >= kMinHeld * std::abs(P.front()))) {
        r.reason = "held shear stress " + std::to_string(r.tau_hold) +
                   " below 1e-3 of the pressure: no compliance";
        return r;
    }
    r.J_end = r.gamma_end / r.tau_hold;
    r.status = "ok";
    return r;
}

class CreepKind final : public BranchKind {
  public:
    void start(State&, const ParamValues&) const override {}  // the parent's motion goes on
    std::unique_ptr<Stage> stage(const ParamValues& p) const override {
        return std::make_unique<CreepStage>(p);
    }
    std::unique_ptr<BranchRecorder> recorder(const ParamValues& p,
                                             const Simulation& sim) const override {
        return std::make_unique<CreepRecorder>(p, sim.dynamics().dt);
    }
    Fields summary(const Record& rec, const ParamValues& p, double dt) const override {
        const CreepResult r = creep_result(rec, p);
        return {{"tau_0", r.tau_0},
                {"tau_hold", r.tau_hold},
                {"tau_mean", r.tau_mean},
                {"strain_end", r.gamma_end},
                {"compliance_end", r.J_end},
                {"strain_rate_end", r.rate},
                {"J_status", r.status},
                {"J_reason", r.reason},
                {"samples", r.samples},
                {"steps", rec.rows() == 0 ? std::uint64_t{0} : rec.step(rec.rows() - 1)},
                {"dt", dt}};
    }
    double duration(const ParamValues& p) const override { return real_param(p, "creep_time"); }
    const AnalysisTable& table() const override {
        static const CreepTable t;
        return t;
    }
    std::vector<Column> columns() const override {
        return {{"tau_0", "E·d̄", "τ at the snapshot (the start state)"},
                {"tau_hold", "E·d̄", "the held τ: creep_fraction × tau_0"},
                {"tau_mean", "E·d̄", "mean measured τ over the second half of the record"},
                {"gamma_end", "", "γ − γ_0 at the end of the record"},
                {"J_end", "1/(E·d̄)", "creep compliance gamma_end/tau_hold"},
                {"gamma_rate", "1/t₀", "dγ/dt over the last decade of the record"},
                {"samples", "", "samples in the record"},
                {"J_status", "", "ok / no_fit"},
                {"J_reason", "", "why not"}};
    }
    std::vector<std::string> stats() const override {
        return {"tau_hold", "gamma_end", "J_end", "gamma_rate"};
    }
    KindCells analyze(const Columns& rec, const ParamValues& p, const RunContext&) const override {
        const CreepResult r = creep_result(rec, p);
        KindCells c = cells(r);
        if (r.status != "ok") return c;
        const std::vector<double> t = rec.numbers("time"), g = rec.numbers("strain"),
                                  tau = rec.numbers("stress");
        for (std::size_t k = 0; k < t.size(); ++k)
            c.curve.push_back({t[k], g[k], tau[k], g[k] / r.tau_hold});
        return c;
    }
    KindCells no_result(const std::string& reason) const override {
        CreepResult r;
        r.reason = reason;
        return cells(r);
    }

  private:
    static KindCells cells(const CreepResult& r) {
        return {{r.tau_0, r.tau_hold, r.tau_mean, r.gamma_end, r.J_end, r.rate, r.samples, r.status,
                 r.reason},
                {r.tau_hold, r.gamma_end, r.J_end, r.rate},
                {}};
    }
};

}  // namespace

const BranchKind& creep() {
    static const CreepKind k = [] {
        CreepKind k;
        k.name = "creep";
        k.imposed =
            "τ held at creep_fraction × the snapshot's by the tilt, σ_yy held as in the "
            "shear; records γ − γ_0 and τ at log-spaced times";
        k.params = creep_params();
        k.by_default = false;
        const std::string compliance = "1/(E$\\,\\bar{d}$)";
        // the panels of the run's and the ensemble's per-strain figures: J and dγ/dt at the end
        const std::vector<Texts> end_panels{{{"order", "0"},
                                             {"columns", "J_end"},
                                             {"label", "$J$ at the end [" + compliance + "]"},
                                             {"title", "(a) creep compliance"}},
                                            {{"order", "1"},
                                             {"columns", "gamma_rate"},
                                             {"label", "$d\\gamma/dt$ at the end [$t_0^{-1}$]"},
                                             {"title", "(b) strain rate"}}};
        k.figures = {
            {"creep_curves",
             "curves",
             false,
             0,
             {{"title", "Creep at constant shear stress, started from each snapshot"},
              {"x", "t"},
              {"xlabel", "time $t$ since the start of the test [$t_0$]"}},
             {{{"y", "strain"},
               {"label", "shear strain $\\gamma - \\gamma_0$"},
               {"title", "(a) strain"}},
              {{"y", "J"},
               {"label",
                "creep compliance $J = (\\gamma - \\gamma_0)/\\tau_{hold}$ [" + compliance + "]"},
               {"title", "(b) creep compliance"}},
              {{"y", "tau"},
               {"label", "shear stress $\\tau$"},
               {"stress", "1"},
               {"title", "(c) shear stress"}}}},
            {"creep_parameters",
             "per_strain",
             false,
             0,
             {{"table", "creep"},
              {"title", "Creep at each snapshot: compliance and strain rate at the end"},
              {"series", "held $\\tau_{hold}$|measured mean"}},
             {end_panels[0],
              end_panels[1],
              {{"order", "2"},
               {"columns", "tau_hold,tau_mean"},
               {"label", "shear stress $\\tau$ [E$\\,\\bar{d}$]"},
               {"title", "(c) held stress"}}}},
            {"ensemble_creep",
             "per_strain",
             true,
             0,
             {{"table", "creep_stats"}, {"title", "Creep at the saved strains"}},
             {end_panels[0], end_panels[1]}},
        };
        return k;
    }();
    return k;
}

}  // namespace grainfork
