#include "run/EventDetectors.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/Error.hpp"

namespace grainfork {

namespace {

constexpr const char* kColumns =
    "id,kind,onset_step,end_step,onset_strain,end_strain,onset_time,end_time,duration,tau_onset,"
    "tau_end,size,energy_released,contacts_lost,value,onset_ke,end_ke,onset_z,end_z,"
    "onset_energy,end_energy,onset_contacts,end_contacts";
constexpr std::size_t kFields = 23;

std::string g17(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

nlohmann::json sample_json(const EventSample& s) {
    return {s.step, s.time, s.strain, s.tau, s.ke, s.z, s.energy, s.contacts};
}
EventSample sample_from(const nlohmann::json& j) {
    EventSample s;
    s.step = j.at(0).get<std::uint64_t>();
    s.time = j.at(1).get<double>();
    s.strain = j.at(2).get<double>();
    s.tau = j.at(3).get<double>();
    s.ke = j.at(4).get<double>();
    s.z = j.at(5).get<double>();
    s.energy = j.at(6).get<double>();
    s.contacts = j.at(7).get<std::uint64_t>();
    return s;
}

}  // namespace

std::string events_csv_header() {
    return std::string(kColumns) + "\n";
}

std::string event_row(const CatalogEvent& e) {
    std::string r = std::to_string(e.id) + "," + e.kind + "," + std::to_string(e.onset.step) + "," +
                    std::to_string(e.end.step);
    for (double v : {e.onset.strain, e.end.strain, e.onset.time, e.end.time, e.duration(),
                     e.onset.tau, e.end.tau, e.size, e.energy_released()})
        r += "," + g17(v);
    r += "," + std::to_string(e.contacts_lost());
    for (double v :
         {e.value, e.onset.ke, e.end.ke, e.onset.z, e.end.z, e.onset.energy, e.end.energy})
        r += "," + g17(v);
    r += "," + std::to_string(e.onset.contacts) + "," + std::to_string(e.end.contacts) + "\n";
    return r;
}

CatalogEvent parse_event_row(const std::string& line, const std::string& where) {
    std::vector<std::string> f;
    std::stringstream in(line);
    std::string cell;
    while (std::getline(in, cell, ',')) f.push_back(cell);
    if (f.size() != kFields)
        throw Error(where + ": an events.csv row has " + std::to_string(f.size()) +
                    " fields, expected " + std::to_string(kFields));
    try {
        const auto u = [&](int k) { return static_cast<std::uint64_t>(std::stoull(f[k])); };
        const auto d = [&](int k) { return std::stod(f[k]); };
        CatalogEvent e;
        e.id = u(0);
        e.kind = f[1];
        e.onset.step = u(2);
        e.end.step = u(3);
        e.onset.strain = d(4);
        e.end.strain = d(5);
        e.onset.time = d(6);
        e.end.time = d(7);
        e.onset.tau = d(9);
        e.end.tau = d(10);
        e.size = d(11);
        e.value = d(14);
        e.onset.ke = d(15);
        e.end.ke = d(16);
        e.onset.z = d(17);
        e.end.z = d(18);
        e.onset.energy = d(19);
        e.end.energy = d(20);
        e.onset.contacts = u(21);
        e.end.contacts = u(22);
        return e;
    } catch (const std::exception&) {
        throw Error(where + ": malformed events.csv row: " + line);
    }
}

std::vector<CatalogEvent> parse_events_csv(const std::string& text, const std::string& where) {
    std::vector<CatalogEvent> out;
    std::stringstream in(text);
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
        if (header) {
            if (line != kColumns) throw Error(where + ": not an events.csv (unexpected header)");
            header = false;
            continue;
        }
        if (!line.empty()) out.push_back(parse_event_row(line, where));
    }
    return out;
}

EventDetectors::EventDetectors(EventParams params) : params_(std::move(params)) {}

CatalogEvent EventDetectors::make(const char* kind, const EventSample& onset,
                                  const EventSample& end, double size, double value) {
    CatalogEvent e;
    e.id = next_id_++;
    e.kind = kind;
    e.onset = onset;
    e.end = end;
    e.size = size;
    e.value = value;
    return e;
}

bool EventDetectors::drop_counts(double tau_onset, double size) const {
    if (params_.drop_absolute > 0.0 && !(size > params_.drop_absolute)) return false;
    if (params_.drop_relative > 0.0 && !(size > params_.drop_relative * tau_onset)) return false;
    return params_.drop_absolute > 0.0 || params_.drop_relative > 0.0;
}

std::vector<CatalogEvent> EventDetectors::feed(const EventSample& s) {
    std::vector<CatalogEvent> out;
    // stress drop: a maximal run of falling samples, from the one before the first fall to
    // the last fallen one
    if (have_prev_) {
        if (s.tau < prev_.tau) {
            if (!in_drop_) drop_onset_ = prev_;
            in_drop_ = true;
        } else if (in_drop_) {
            in_drop_ = false;
            const double size = drop_onset_.tau - prev_.tau;
            if (drop_counts(drop_onset_.tau, size))
                out.push_back(make("drop", drop_onset_, prev_, size, 0.0));
        }
    }
    // the transient's peak: the running maximum, confirmed once τ has fallen a fraction below
    if (!peak_done_) {
        if (!have_peak_ || s.tau > peak_.tau) {
            peak_ = s;
            have_peak_ = true;
        } else if (peak_.tau > 0.0 && s.tau <= (1.0 - params_.peak_fraction) * peak_.tau) {
            peak_done_ = true;
            out.push_back(make("peak", peak_, s, peak_.tau - s.tau, peak_.tau));
        }
    }
    // kinetic-energy bursts against the running median of the previous ke_window samples
    if (params_.ke_factor > 0.0) {
        if (in_burst_) {
            burst_max_ = std::max(burst_max_, s.ke);
            if (!(s.ke > params_.ke_factor * burst_median_)) {
                in_burst_ = false;
                out.push_back(
                    make("ke_burst", burst_onset_, s, burst_max_ / burst_median_, burst_max_));
            }
        } else if (ke_window_.size() == params_.ke_window) {
            std::vector<double> w(ke_window_.begin(), ke_window_.end());
            std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
            const double median = w[w.size() / 2];
            if (median > 0.0 && s.ke > params_.ke_factor * median) {
                in_burst_ = true;
                burst_onset_ = s;
                burst_median_ = median;
                burst_max_ = s.ke;
            }
        }
        ke_window_.push_back(s.ke);
        if (ke_window_.size() > params_.ke_window) ke_window_.pop_front();
    }
    // Z crossings between the previous sample and this one
    if (have_prev_)
        for (double level : params_.z_levels)
            if ((prev_.z < level && s.z >= level) || (prev_.z >= level && s.z < level))
                out.push_back(make("z_crossing", prev_, s, s.z - prev_.z, level));
    prev_ = s;
    have_prev_ = true;
    return out;
}

std::string EventDetectors::state_json() const {
    nlohmann::ordered_json j;
    j["next_id"] = next_id_;
    if (have_prev_) j["prev"] = sample_json(prev_);
    if (in_drop_) j["drop_onset"] = sample_json(drop_onset_);
    j["peak_done"] = peak_done_;
    if (have_peak_) j["peak"] = sample_json(peak_);
    j["ke_window"] = std::vector<double>(ke_window_.begin(), ke_window_.end());
    if (in_burst_)
        j["burst"] = {
            {"onset", sample_json(burst_onset_)}, {"median", burst_median_}, {"max", burst_max_}};
    return j.dump();
}

EventDetectors EventDetectors::from_state_json(EventParams params, const std::string& json,
                                               const std::string& where) {
    EventDetectors d(std::move(params));
    try {
        const auto j = nlohmann::json::parse(json);
        d.next_id_ = j.at("next_id").get<std::uint64_t>();
        if ((d.have_prev_ = j.contains("prev"))) d.prev_ = sample_from(j.at("prev"));
        if ((d.in_drop_ = j.contains("drop_onset"))) d.drop_onset_ = sample_from(j["drop_onset"]);
        d.peak_done_ = j.at("peak_done").get<bool>();
        if ((d.have_peak_ = j.contains("peak"))) d.peak_ = sample_from(j.at("peak"));
        for (double v : j.at("ke_window")) d.ke_window_.push_back(v);
        if ((d.in_burst_ = j.contains("burst"))) {
            d.burst_onset_ = sample_from(j["burst"].at("onset"));
            d.burst_median_ = j["burst"].at("median").get<double>();
            d.burst_max_ = j["burst"].at("max").get<double>();
        }
    } catch (const nlohmann::json::exception& e) {
        throw Error(where + ": malformed event detector state: " + e.what());
    }
    return d;
}

}  // namespace grainfork
