#pragma once
#include <cstdint>
#include <utility>

#include "analysis/Oscillation.hpp"
#include "kinds/BranchKind.hpp"

namespace grainfork {

/// The parameters of every oscillatory kind ([branches] amplitude, period, cycles, fit_cycles,
/// dt_oscillation): γ(t) = amplitude·sin(2π t/period), t from the branch start, for `cycles`
/// periods at time step `dt` (whole steps: ceil(cycles·period/dt)); the moduli are estimated on
/// the last `fit_cycles` periods. Times in τ, strain dimensionless.
struct OscillationParams {
    double amplitude = 0.0, period = 0.0;
    std::uint64_t cycles = 0, fit_cycles = 0;
    double dt = 0.0;
    static OscillationParams from(const ParamValues& p);
    std::uint64_t steps() const;
};

/// A small-amplitude oscillatory test (MODEL.md §7.6): velocities and spins zeroed, the box
/// driven about its start B0 = (L_x0, L_y0, xy0) by `drive`, and every force evaluation recorded
/// with the strain `measure` computes from its box and the stress it pairs with. The modulus
/// is `sign` × the slope of that stress against that strain (reported positive).
class OscillationKind final : public BranchKind {
  public:
    std::string symbol;  ///< the modulus' name in the tables: "G", "K", "G_s"
    double sign = -1.0;
    bool damage = false;  ///< the moduli table reports d_<symbol> = 1 − symbol/symbol_0
    /// The imposed deformation for amplitude a, period tp, phase start t0.
    Deformation (*drive)(const Box& b0, double a, double tp, double t0) = nullptr;
    /// (strain, stress) of an evaluation whose box is that of `o`.
    std::pair<double, double> (*measure)(const Observables& o, const Box& b0) = nullptr;

    /// The one oscillation fit (analysis::fit_last_cycles on the last fit_cycles periods, the
    /// stress times `sign`, so the moduli are positive): result.json and the analysis tables
    /// both come from it.
    analysis::OscillationFit fit(const Columns& record, const OscillationParams& p) const;

    void start(State& s, const ParamValues& p) const override;
    std::unique_ptr<Stage> stage(const ParamValues& p) const override;
    std::unique_ptr<BranchRecorder> recorder(const ParamValues& p,
                                             const Simulation& sim) const override;
    Fields summary(const Record& r, const ParamValues& p, double dt) const override;
    /// cycles · period
    double duration(const ParamValues& p) const override;
    const AnalysisTable& table() const override;
    std::vector<Column> columns() const override;
    std::vector<std::string> stats() const override;
    KindCells analyze(const Columns& record, const ParamValues& p,
                      const RunContext& run) const override;
    KindCells no_result(const std::string& reason) const override;

  private:
    KindCells cells(const analysis::OscillationFit& f) const;
};

}  // namespace grainfork
