// The oscillatory kinds (MODEL.md §7.6, docs/branches.md): pure shear, biaxial (bulk) and
// simple shear, and the moduli table they share.
#include "kinds/Oscillation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine/Error.hpp"
#include "kinds/KindRegistry.hpp"

namespace grainfork {

namespace {

const std::vector<KindParam>& oscillation_params() {
    using allowed::when;
    static const std::vector<KindParam> p{
        {"amplitude", "amplitude", 2e-7, "", "strain amplitude γ_A = ε_A of the oscillations",
         when([](double v) { return v > 0.0 && v <= 0.1; }, "in (0, 0.1]")},
        {"period", "period", 7.1e-4, "τ", "oscillation period T_p",
         when([](double v) { return v > 0.0; }, "> 0")},
        {"cycles", "cycles", std::uint64_t{40}, "", "periods per oscillatory test",
         when([](double v) { return v >= 1 && v <= 1e6; }, "in [1, 1e6]")},
        {"fit_cycles", "fit_cycles", std::uint64_t{10}, "",
         "the moduli are estimated on the last this many periods",
         [](const ParamValue& v, const ParamValues& all) -> std::string {
             const auto n = std::get<std::uint64_t>(v);
             return n >= 1 && n <= count_param(all, "cycles") ? "" : "in [1, branches.cycles]";
         }},
        {"dt_oscillation", "dt", 1.4e-5, "τ", "time step Δt_p of the oscillations",
         [](const ParamValue& v, const ParamValues& all) -> std::string {
             const double dt = std::get<double>(v);
             return std::isfinite(dt) && dt > 0.0 && dt <= real_param(all, "period") / 4
                        ? ""
                        : "> 0 and <= period/4 (at least 4 steps per cycle)";
         }},
    };
    return p;
}

/// Tilt difference reduced to the nearest image (a cell flip changes xy by ±L_x, no physics).
double tilt_change(double xy, double xy0, double lx) {
    const double d = xy - xy0;
    return d - std::round(d / lx) * lx;
}

/// Oscillation about the start box, s(t) = sin(2π t/T_p). Velocities and spins are zeroed at
/// the start; whole steps covering `cycles` periods at Δt_p.
class OscillationStage final : public FixedStepsStage {
  public:
    OscillationStage(const OscillationKind& k, const OscillationParams& p) : kind_(k), p_(p) {}
    std::string name() const override { return kind_.name; }
    void begin(Simulation& sim) const override {
        sim.zero_velocities();
        Dynamics dyn = sim.dynamics();
        dyn.dt = p_.dt;
        dyn.deformation = kind_.drive(sim.box(), p_.amplitude, p_.period, sim.time());
        sim.set_dynamics(dyn);
        sim.protocol().aux = static_cast<double>(p_.steps());
    }

  private:
    const OscillationKind& kind_;
    OscillationParams p_;
};

/// Every force evaluation: the start state when the stage starts, then one row per step, the
/// stress paired with the strain of the box it was computed on.
class OscillationRecorder final : public BranchRecorder {
  public:
    explicit OscillationRecorder(const OscillationKind& k)
        : BranchRecorder({"time", "strain", "stress", "sxx", "syy", "sxy", "P", "tau", "Z", "ke"}),
          kind_(k) {}
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind == Event::Kind::StageStarted) {
            // the run-start evaluation: the start box
            const Observables o = sim.observe_mechanics();
            b0_ = Box{o.lx, o.ly, o.xy};
            t0_ = sim.time();
            step0_ = sim.step_count();
            record_ = Record(record_.columns());
            record_.reserve(static_cast<std::size_t>(sim.protocol().aux) + 1);
            add(sim);
        } else if (e.kind == Event::Kind::Every) {
            add(sim);
        }
    }

  private:
    void add(const Simulation& sim) {
        const Observables o = sim.observe_mechanics();  // every step: no rattler analysis
        const auto [strain, stress] = kind_.measure(o, b0_);
        record_.add(o.step - step0_, {o.time - t0_, strain, stress, o.sxx, o.syy, o.sxy, o.pressure,
                                      o.tau, o.z, o.ke});
    }
    const OscillationKind& kind_;
    Box b0_;
    double t0_ = 0.0;
    std::uint64_t step0_ = 0;
};

/// moduli.csv: the kinds' blocks, then d_<q> of the kinds with damage (q at the snapshot whose
/// target strain is exactly 0 the reference) and the 2D Poisson ratio ν = (K − G)/(K + G).
class ModuliTable final : public AnalysisTable {
  public:
    ModuliTable() { name = "moduli"; }
    void finish(TableResult& t) const override {
        // the default window; a branch's spec.json fit_cycles is the one its fit used
        for (const KindParam& p : oscillation_params())
            if (p.key == "fit_cycles")
                t.summary.push_back(
                    {"cycles_analyzed", static_cast<double>(std::get<std::uint64_t>(p.fallback))});
        std::optional<std::size_t> zero;
        for (std::size_t r = 0; r < t.rows.size() && !zero; ++r)
            if (t.target_strain[r] == 0.0) zero = r;
        for (const BranchKind* k : kinds_of(*this)) {
            const auto* o = dynamic_cast<const OscillationKind*>(k);
            if (!o || !o->damage) continue;
            const std::string& q = o->symbol;
            double ref = kNotAvailable;
            std::string reason;
            if (!zero) {
                reason = "no snapshot at target strain 0";
            } else if (t.text(*zero, q + "_status") == "ok" && t.number(*zero, q) > 0.0) {
                ref = t.number(*zero, q);
            } else {
                reason = q + " at strain 0: " +
                         (t.text(*zero, q + "_status") == "ok" ? std::string("not positive")
                                                               : t.text(*zero, q + "_reason"));
            }
            t.summary.push_back({q + "_0", ref});
            t.summary.push_back({q + "_0_reason", reason});
            t.run_values.push_back({q + "_0", ref});
            std::vector<Cell> d;
            std::vector<double> dv;
            for (std::size_t r = 0; r < t.rows.size(); ++r) {
                dv.push_back(1.0 - t.number(r, q) / ref);  // NaN from a missing q or reference
                d.push_back(dv.back());
            }
            t.add_column("d_" + q, d);
            t.add_stat("d_" + q, dv);
        }
        if (t.column("G") && t.column("K")) {
            std::vector<Cell> nu;
            std::vector<double> nv;
            for (std::size_t r = 0; r < t.rows.size(); ++r) {
                const double g = t.number(r, "G"), k = t.number(r, "K");
                nv.push_back((k - g) / (k + g));  // 2D Poisson ratio
                nu.push_back(nv.back());
            }
            t.add_column("nu", nu);
            t.add_stat("nu", nv);
        }
    }
};

const ModuliTable& moduli_table() {
    static const ModuliTable t;
    return t;
}

constexpr const char* kStress = "E$\\,\\bar{d}$";

/// The three kinds' common part.
OscillationKind oscillation_kind(std::string name, std::string symbol, double sign, bool damage,
                                 std::string imposed) {
    OscillationKind k;
    k.name = std::move(name);
    k.symbol = std::move(symbol);
    k.sign = sign;
    k.damage = damage;
    k.imposed = std::move(imposed);
    k.params = oscillation_params();
    return k;
}

FigureRole moduli_role(const OscillationKind& k, int order, const std::string& label,
                       const std::string& color) {
    return {"moduli",
            "moduli",
            false,
            order,
            Texts{{"symbol", k.symbol},
                  {"label", label},
                  {"color", color},
                  {"damage", k.damage ? "1" : "0"}},
            {}};
}

FigureRole loops_role(const OscillationKind& k, int order, const std::string& strain,
                      const std::string& stress, const std::string& title) {
    return {"oscillation_loops",
            "loops",
            false,
            order,
            Texts{{"kind", k.name},
                  {"symbol", k.symbol},
                  {"sign", k.sign < 0 ? "-1" : "1"},
                  {"strain", strain},
                  {"stress", stress},
                  {"title", title}},
            {}};
}

/// (a)/(b): the modulus, (c)/(d): its damage, bulk first.
FigureRole ensemble_moduli_role(const OscillationKind& k, int order, const std::string& word) {
    const std::string& q = k.symbol;
    auto letter = [](int i) { return "(" + std::string(1, static_cast<char>('a' + i)) + ") "; };
    std::vector<Texts> panels{{{"order", std::to_string(order)},
                               {"columns", q},
                               {"label", word + " modulus $" + q + "$ [" + kStress + "]"},
                               {"title", letter(order) + word + " modulus"}}};
    if (k.damage)
        panels.push_back({{"order", std::to_string(order + 2)},
                          {"columns", "d_" + q},
                          {"label", word + " damage $d_" + q + " = 1 - " + q + "/" + q + "_0$"},
                          {"title", letter(order + 2) + word + " damage"}});
    return {"ensemble_moduli",
            "per_strain",
            true,
            order,
            Texts{{"table", "moduli_stats"},
                  {"title", "Elastic moduli and damage at the saved strains"}},
            panels};
}

}  // namespace

OscillationParams OscillationParams::from(const ParamValues& p) {
    return {real_param(p, "amplitude"), real_param(p, "period"), count_param(p, "cycles"),
            count_param(p, "fit_cycles"), real_param(p, "dt_oscillation")};
}

std::uint64_t OscillationParams::steps() const {
    return whole_steps(static_cast<double>(cycles) * period, dt);
}

analysis::OscillationFit OscillationKind::fit(const Columns& record,
                                              const OscillationParams& p) const {
    const std::vector<double> t = record.numbers("time"), strain = record.numbers("strain");
    std::vector<double> stress = record.numbers("stress");
    for (double& s : stress) s *= sign;
    return analysis::fit_last_cycles(t, strain, stress, p.period,
                                     static_cast<double>(p.fit_cycles));
}

void OscillationKind::start(State& s, const ParamValues&) const {
    // at rest: the parent's forces hold damping terms of the discarded velocities, so they are
    // recomputed (the spring history is not advanced)
    auto& p = s.particles;
    std::fill(p.vx.begin(), p.vx.end(), 0.0);
    std::fill(p.vy.begin(), p.vy.end(), 0.0);
    std::fill(p.omega.begin(), p.omega.end(), 0.0);
    s.forces_valid = false;
}

std::unique_ptr<Stage> OscillationKind::stage(const ParamValues& p) const {
    return std::make_unique<OscillationStage>(*this, OscillationParams::from(p));
}

std::unique_ptr<BranchRecorder> OscillationKind::recorder(const ParamValues&,
                                                          const Simulation&) const {
    return std::make_unique<OscillationRecorder>(*this);
}

Fields OscillationKind::summary(const Record& r, const ParamValues& p, double) const {
    const OscillationParams op = OscillationParams::from(p);
    const analysis::OscillationFit f = fit(r, op);
    auto v = [&](double x) { return f.ok() ? x : kNotAvailable; };
    // storage, loss and principal-axis slope as fitted to the recorded stress against the
    // recorded strain (so with that pairing's sign); `modulus` the positive one
    return {{"storage_modulus", v(sign * f.storage_modulus)},
            {"loss_modulus", v(sign * f.loss_modulus)},
            {"principal_axis_slope", v(sign * f.principal_axis_slope)},
            {"modulus", v(f.storage_modulus)},
            {"strain_amplitude", v(f.strain_amplitude)},
            {"stress_amplitude", v(f.stress_amplitude)},
            {"fit_status", analysis::to_string(f.status)},
            {"fit_reason", f.reason},
            {"fit_cycles", op.fit_cycles},
            {"fit_samples", std::uint64_t{f.samples}},
            {"steps", op.steps()}};
}

double OscillationKind::duration(const ParamValues& p) const {
    const OscillationParams op = OscillationParams::from(p);
    return static_cast<double>(op.cycles) * op.period;
}

const AnalysisTable& OscillationKind::table() const {
    return moduli_table();
}

std::vector<Column> OscillationKind::columns() const {
    const std::string& q = symbol;
    return {{q, "E·d̄", "storage modulus " + q + "' (" + name + ")"},
            {q + "_err", "E·d̄", "its 1-sigma standard error"},
            {q + "_loss", "E·d̄", "loss modulus " + q + "''"},
            {q + "_loss_err", "E·d̄", "its 1-sigma standard error"},
            {q + "_axis", "E·d̄", "slope of the loop's principal axis (scale-invariant)"},
            {q + "_phase", "rad", "phase lag δ of stress after strain, (−π, π]"},
            {q + "_strain_amp", "", "fitted strain amplitude"},
            {q + "_stress_amp", "E·d̄", "fitted stress amplitude"},
            {q + "_samples", "", "samples in the fit window (0 without a fit)"},
            {q + "_status", "", "ok / no_fit"},
            {q + "_reason", "", "why not, or a warning"}};
}

std::vector<std::string> OscillationKind::stats() const {
    return {symbol, symbol + "_loss", symbol + "_axis"};
}

KindCells OscillationKind::cells(const analysis::OscillationFit& f) const {
    const bool ok = f.ok();
    auto v = [&](double x) { return ok ? x : kNotAvailable; };
    KindCells c;
    c.cells = {v(f.storage_modulus),
               v(f.storage_modulus_stderr),
               v(f.loss_modulus),
               v(f.loss_modulus_stderr),
               v(f.principal_axis_slope),
               v(f.phase_lag),
               v(f.strain_amplitude),
               v(f.stress_amplitude),
               std::uint64_t{ok ? f.samples : 0},
               analysis::to_string(f.status),
               f.reason};
    c.stats = {v(f.storage_modulus), v(f.loss_modulus), v(f.principal_axis_slope)};
    return c;
}

KindCells OscillationKind::analyze(const Columns& record, const ParamValues& p,
                                   const RunContext&) const {
    return cells(fit(record, OscillationParams::from(p)));
}

KindCells OscillationKind::no_result(const std::string& reason) const {
    analysis::OscillationFit f;
    f.status = analysis::Status::no_fit;
    f.reason = reason;
    return cells(f);
}

const BranchKind& oscillatory_shear() {
    static const OscillationKind k = [] {
        OscillationKind k = oscillation_kind(
            "oscillatory-shear", "G", -1.0, true,
            "pure shear ε_xx = −ε_yy = γ(t)/2; records γ = L_x/L_x0 − L_y/L_y0 and "
            "(σ_xx − σ_yy)/2; G = −slope");
        // the tilt follows L_x (xy = xy0 (1 + A s/2) to O(A²)): the deformation gradient stays
        // diagonal in a tilted cell, where a change of L_x alone would add a simple shear of
        // −ε_xx·xy0/L_y0
        k.drive = [](const Box& b0, double a, double tp, double t0) {
            Deformation d;
            d.x = AxisDrive::oscillate(b0.lx, 0.5 * a, tp, t0);
            d.y = AxisDrive::oscillate(b0.ly, -0.5 * a, tp, t0);
            d.xy = AxisDrive::oscillate(b0.xy, 0.5 * a * b0.xy / b0.ly, tp, t0);
            return d;
        };
        k.measure = [](const Observables& o, const Box& b0) {
            return std::pair{o.lx / b0.lx - o.ly / b0.ly, o.pure_shear};
        };
        k.figures = {moduli_role(k, 1, "shear modulus", "tab:blue"),
                     loops_role(k, 1, "pure-shear strain $\\gamma$",
                                "$(\\sigma_{xx} - \\sigma_{yy})/2$", "(b) pure shear"),
                     ensemble_moduli_role(k, 1, "shear")};
        return k;
    }();
    return k;
}

const BranchKind& oscillatory_bulk() {
    static const OscillationKind k = [] {
        OscillationKind k =
            oscillation_kind("oscillatory-bulk", "K", -1.0, true,
                             "biaxial ε_xx = ε_yy = ε(t)/2; records ε = L_x/L_x0 + L_y/L_y0 − 2 "
                             "and P; K = −slope");
        k.drive = [](const Box& b0, double a, double tp, double t0) {
            Deformation d;
            d.x = AxisDrive::oscillate(b0.lx, 0.5 * a, tp, t0);
            d.y = AxisDrive::oscillate(b0.ly, 0.5 * a, tp, t0);
            d.xy = AxisDrive::oscillate(b0.xy, 0.5 * a * b0.xy / b0.ly, tp, t0);
            return d;
        };
        k.measure = [](const Observables& o, const Box& b0) {
            return std::pair{(o.lx / b0.lx - 1.0) + (o.ly / b0.ly - 1.0), o.pressure};
        };
        k.figures = {
            moduli_role(k, 0, "bulk modulus", "tab:red"),
            loops_role(k, 0, "volumetric strain $\\epsilon$", "$P$", "(a) biaxial compression"),
            ensemble_moduli_role(k, 0, "bulk")};
        return k;
    }();
    return k;
}

const BranchKind& oscillatory_simple_shear() {
    static const OscillationKind k = [] {
        OscillationKind k = oscillation_kind(
            "oscillatory-simple-shear", "G_s", 1.0, false,
            "tilt xy = xy0 + γ(t) L_y0; records γ = (xy − xy0)/L_y0 and τ = −σ_xy; G_s = +slope");
        k.drive = [](const Box& b0, double a, double tp, double t0) {
            Deformation d;
            d.xy = AxisDrive::oscillate(b0.xy, a, tp, t0);
            return d;
        };
        k.measure = [](const Observables& o, const Box& b0) {  // a cell flip is undone
            return std::pair{tilt_change(o.xy, b0.xy, o.lx) / b0.ly, o.tau};
        };
        return k;
    }();
    return k;
}

}  // namespace grainfork
