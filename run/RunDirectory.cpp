#include "run/RunDirectory.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "engine/Error.hpp"
#include "io/FileLock.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

std::string layout::snapshot_file(std::size_t index, double target) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s/%02zu_gamma_%.4e.gfsnap", kSnapshots, index, target);
    return buf;
}

std::string layout::event_snapshot_file(std::uint64_t id, const std::string& when) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s/event_%04llu_%s.gfsnap", kEvents,
                  static_cast<unsigned long long>(id), when.c_str());
    return buf;
}

std::string layout::rewind_job_dir(std::uint64_t id) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s/rewind_%04llu", kEvents,
                  static_cast<unsigned long long>(id));
    return buf;
}

std::string layout::keyframe_file(std::uint64_t step) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s/keyframes/step_%012llu.gfsnap", kEvents,
                  static_cast<unsigned long long>(step));
    return buf;
}

std::optional<std::filesystem::path> run_dir_of(const std::filesystem::path& snapshot_file) {
    namespace fs = std::filesystem;
    const fs::path a = fs::absolute(snapshot_file).lexically_normal();
    for (const fs::path& d : {a.parent_path(), a.parent_path().parent_path()})
        if (!d.empty() && fs::exists(d / layout::kConfig) && fs::exists(d / layout::kManifest))
            return d;
    return std::nullopt;
}

namespace {
std::optional<std::uint64_t> optional_count(const nlohmann::json& j, const char* key) {
    if (!j.contains(key)) return std::nullopt;
    return j.at(key).get<std::uint64_t>();
}
}  // namespace

RunLock::RunLock(const std::filesystem::path& dir)
    : fd_(try_lock_file(dir / layout::kLock, std::chrono::seconds(5))) {
    if (fd_ < 0)
        throw Error(dir.string() + ": another grainfork process is working on this run (it holds " +
                    (dir / layout::kLock).string() + "); wait for it to end or stop it");
}

RunLock::~RunLock() {
    if (fd_ >= 0) ::close(fd_);
}

Manifest Manifest::read(const std::filesystem::path& dir) {
    const auto file = dir / layout::kManifest;
    if (!std::filesystem::exists(file))
        throw Error(dir.string() + ": not a grainfork run directory (no manifest.json)");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(read_text(file));
        Manifest m;
        m.format_version = j.at("format_version").get<int>();
        if (m.format_version > 1)
            throw Error(file.string() + ": format_version " + std::to_string(m.format_version) +
                        " is newer than this grainfork understands (1)");
        m.config_hash = j.value("config_hash", "");
        m.prepared_hash = j.value("prepared_hash", "");
        m.prepared_step = j.value("prepared_step", std::uint64_t{0});
        m.prepared_thermo_rows = optional_count(j, "prepared_thermo_rows");
        m.shear_status = j.value("shear_status", "not started");
        m.checkpoint_hash = j.value("checkpoint_hash", "");
        m.checkpoint_step = j.value("checkpoint_step", std::uint64_t{0});
        m.checkpoint_thermo_rows = optional_count(j, "checkpoint_thermo_rows");
        m.final_hash = j.value("final_hash", "");
        m.message = j.value("message", "");
        for (const auto& s : j.value("snapshots", nlohmann::json::array())) {
            SnapshotEntry e;
            e.index = s.at("index").get<std::size_t>();
            e.target_strain = s.at("target_strain").get<double>();
            e.strain = s.at("strain").get<double>();
            e.step = s.at("step").get<std::uint64_t>();
            e.time = s.at("time").get<double>();
            e.file = s.at("file").get<std::string>();
            e.state_hash = s.at("state_hash").get<std::string>();
            e.bytes = s.at("bytes").get<std::uint64_t>();
            e.thermo_rows = optional_count(s, "thermo_rows");
            if (s.contains("events_state")) e.events_state = s.at("events_state").dump();
            m.snapshots.push_back(e);
        }
        if (j.contains("checkpoint_events_state"))
            m.checkpoint_events_state = j.at("checkpoint_events_state").dump();
        for (const auto& k : j.value("keyframes", nlohmann::json::array()))
            m.keyframes.push_back({k.at("step").get<std::uint64_t>(), k.at("strain").get<double>(),
                                   k.at("file").get<std::string>(),
                                   k.at("state_hash").get<std::string>()});
        for (const auto& s : j.value("event_snapshots", nlohmann::json::array())) {
            EventSnapshotEntry e;
            e.event = s.at("event").get<std::uint64_t>();
            e.when = s.at("when").get<std::string>();
            e.rule = s.at("rule").get<std::string>();
            e.step = s.at("step").get<std::uint64_t>();
            e.strain = s.at("strain").get<double>();
            e.time = s.at("time").get<double>();
            e.file = s.at("file").get<std::string>();
            e.state_hash = s.at("state_hash").get<std::string>();
            e.bytes = s.at("bytes").get<std::uint64_t>();
            e.base = s.at("base").get<std::string>();
            m.event_snapshots.push_back(e);
        }
        for (const auto& w : j.value("event_warnings", nlohmann::json::array()))
            m.event_warnings.push_back(w.get<std::string>());
        return m;
    } catch (const nlohmann::json::exception& e) {
        throw Error(file.string() + ": malformed manifest: " + e.what());
    }
}

void Manifest::write(const std::filesystem::path& dir) const {
    nlohmann::ordered_json j;
    j["format"] = "grainfork-run";
    j["format_version"] = format_version;
    j["config_hash"] = config_hash;
    j["prepared_file"] = layout::kPrepared;
    j["prepared_hash"] = prepared_hash;
    j["prepared_step"] = prepared_step;
    if (prepared_thermo_rows) j["prepared_thermo_rows"] = *prepared_thermo_rows;
    j["shear_status"] = shear_status;
    j["checkpoint_hash"] = checkpoint_hash;
    j["checkpoint_step"] = checkpoint_step;
    if (checkpoint_thermo_rows) j["checkpoint_thermo_rows"] = *checkpoint_thermo_rows;
    j["final_hash"] = final_hash;
    if (!message.empty()) j["message"] = message;
    j["snapshots"] = nlohmann::ordered_json::array();
    for (const auto& e : snapshots) {
        nlohmann::ordered_json s{{"index", e.index},
                                 {"target_strain", e.target_strain},
                                 {"strain", e.strain},
                                 {"step", e.step},
                                 {"time", e.time},
                                 {"file", e.file},
                                 {"state_hash", e.state_hash},
                                 {"bytes", e.bytes}};
        if (e.thermo_rows) s["thermo_rows"] = *e.thermo_rows;
        if (!e.events_state.empty())
            s["events_state"] = nlohmann::ordered_json::parse(e.events_state);
        j["snapshots"].push_back(std::move(s));
    }
    // the event fields only where the run has events (older manifests stay byte for byte)
    if (!checkpoint_events_state.empty())
        j["checkpoint_events_state"] = nlohmann::ordered_json::parse(checkpoint_events_state);
    if (!keyframes.empty()) {
        j["keyframes"] = nlohmann::ordered_json::array();
        for (const auto& k : keyframes)
            j["keyframes"].push_back({{"step", k.step},
                                      {"strain", k.strain},
                                      {"file", k.file},
                                      {"state_hash", k.state_hash}});
    }
    if (!event_snapshots.empty()) {
        j["event_snapshots"] = nlohmann::ordered_json::array();
        for (const auto& e : event_snapshots)
            j["event_snapshots"].push_back({{"event", e.event},
                                            {"when", e.when},
                                            {"rule", e.rule},
                                            {"step", e.step},
                                            {"strain", e.strain},
                                            {"time", e.time},
                                            {"file", e.file},
                                            {"state_hash", e.state_hash},
                                            {"bytes", e.bytes},
                                            {"base", e.base}});
    }
    if (!event_warnings.empty()) j["event_warnings"] = event_warnings;
    write_text_atomic(dir / layout::kManifest, j.dump(2) + "\n");
}

void Manifest::put(const SnapshotEntry& e) {
    auto it = std::find_if(snapshots.begin(), snapshots.end(),
                           [&](const SnapshotEntry& s) { return s.index == e.index; });
    if (it != snapshots.end())
        *it = e;
    else
        snapshots.push_back(e);
    std::sort(snapshots.begin(), snapshots.end(),
              [](const SnapshotEntry& a, const SnapshotEntry& b) { return a.index < b.index; });
}

}  // namespace grainfork
