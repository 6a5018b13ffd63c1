#include "kinds/BranchKind.hpp"

#include <algorithm>
#include <cmath>

namespace grainfork {

std::optional<std::size_t> TableResult::column(std::string_view name) const {
    for (std::size_t c = 0; c < header.size(); ++c)
        if (header[c] == name) return c;
    return std::nullopt;
}

double TableResult::number(std::size_t row, std::string_view name) const {
    const auto c = column(name);
    if (!c) return kNotAvailable;
    const Cell& v = rows[row][*c];
    if (const double* d = std::get_if<double>(&v)) return *d;
    if (const std::uint64_t* n = std::get_if<std::uint64_t>(&v)) return static_cast<double>(*n);
    return kNotAvailable;
}

std::string TableResult::text(std::size_t row, std::string_view name) const {
    const auto c = column(name);
    if (!c) return "";
    const std::string* s = std::get_if<std::string>(&rows[row][*c]);
    return s ? *s : "";
}

void TableResult::add_column(std::string name, const std::vector<Cell>& per_row) {
    header.push_back(std::move(name));
    for (std::size_t r = 0; r < rows.size(); ++r) rows[r].push_back(per_row.at(r));
}

void TableResult::add_stat(std::string name, const std::vector<double>& per_row) {
    stat_names.push_back(std::move(name));
    for (std::size_t r = 0; r < stats.size(); ++r) stats[r].push_back(per_row.at(r));
}

State BranchKind::start_state(State parent, const ParamValues& p) const {
    parent.protocol = ProtocolState{};
    start(parent, p);
    parent.box_rate = Box{0.0, 0.0, 0.0};
    return parent;
}

LogSpacedRecorder::LogSpacedRecorder(std::vector<std::string> columns, std::uint64_t n,
                                     std::uint64_t samples)
    : BranchRecorder(std::move(columns)), steps_(log_spaced_steps(n, samples)) {}

std::uint64_t LogSpacedRecorder::steps_to_next(const Simulation& sim) const {
    if (next_ >= steps_.size()) return 0;
    const std::uint64_t k = sim.step_count() - step0_;
    return steps_[next_] > k ? steps_[next_] - k : 1;
}

void LogSpacedRecorder::on_event(const Event& e, Simulation& sim) {
    if (e.kind == Event::Kind::StageStarted) {
        t0_ = sim.time();
        step0_ = sim.step_count();
        next_ = 0;
        record_ = Record(record_.columns());
        record_.reserve(steps_.size());
        begin(sim);
    } else if (e.kind != Event::Kind::Every) {
        return;
    }
    const std::uint64_t k = sim.step_count() - step0_;
    if (next_ >= steps_.size() || k != steps_[next_]) return;
    ++next_;
    sample(sim, k, sim.time() - t0_);
}

std::uint64_t whole_steps(double duration, double dt) {
    const double x = duration / dt;
    const double r = std::round(x);
    // a duration that is a whole number of steps up to rounding is not extended by one
    if (std::abs(x - r) <= 1e-9 * std::max(1.0, x)) return static_cast<std::uint64_t>(r);
    return static_cast<std::uint64_t>(std::ceil(x));
}

std::vector<std::uint64_t> log_spaced_steps(std::uint64_t n, std::uint64_t samples) {
    std::vector<std::uint64_t> out{0};
    const double ln = std::log(static_cast<double>(std::max<std::uint64_t>(n, 1)));
    for (std::uint64_t k = 0; k < samples; ++k) {
        const double f = static_cast<double>(k) / static_cast<double>(samples - 1);
        auto s = static_cast<std::uint64_t>(std::llround(std::exp(f * ln)));
        s = std::clamp<std::uint64_t>(s, 1, std::max<std::uint64_t>(n, 1));
        if (k + 1 == samples) s = n;
        if (s > out.back()) out.push_back(s);
    }
    return out;
}

}  // namespace grainfork
