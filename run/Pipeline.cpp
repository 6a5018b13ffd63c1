#include "run/Pipeline.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "engine/Error.hpp"
#include "engine/Packing.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "run/EventRewind.hpp"
#include "run/Observers.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

Provenance run_provenance(const fs::path& dir, const std::string& parent_hash) {
    Provenance p = current_provenance();
    p.parent_hash = parent_hash;
    p.config_hash = sha256_hex(read_text(dir / layout::kConfig));
    return p;
}

namespace {

/// thermo.csv and the resume points of one stage of the pipeline (preparation or shear): the
/// rows go on from `rows_before` (the rows the file kept at the start), every resume point
/// records how many rows precede it, checkpoints are written every `checkpoint_every` steps
/// and every `checkpoint_minutes` of wall time.
class Recorder {
  public:
    /// `stage_ends`: rows of stages that ended at the resume point's step, kept in the file
    /// (truncate_thermo): the resumed run does not write them again.
    Recorder(const fs::path& dir, const RunConfig& config, Manifest& m, bool append,
             std::uint64_t rows_before, std::string parent, std::uint64_t stage_ends = 0)
        : dir_(dir),
          m_(m),
          csv_(dir / layout::kThermo, true, append),
          rows_before_(rows_before),
          parent_(std::move(parent)),
          thermo_(csv_, config.output.thermo_every, stage_ends),
          every_(
              Event::Kind::Every, [this](const Event&, Simulation& s) { periodic_checkpoint(s); },
              config.output.checkpoint_every),
          clock_(config.output.checkpoint_minutes * 60.0,
                 [this](const Event&, Simulation& s) { return periodic_checkpoint(s); }) {}

    /// The observers: thermo, checkpoints, then `more` (snapshots, progress).
    std::vector<Observer*> observers(const Protocol& protocol, bool quiet,
                                     std::vector<Observer*> more = {}) {
        protocol_ = &protocol;
        std::vector<Observer*> obs{&thermo_};
        obs.insert(obs.end(), more.begin(), more.end());
        if (every_.every() > 0) obs.push_back(&every_);
        if (clock_.enabled()) obs.push_back(&clock_);
        progress_ = std::make_unique<ProgressObserver>(protocol);
        if (!quiet) obs.push_back(progress_.get());
        return obs;
    }
    /// Rows in thermo.csv so far (flushed before any resume point is recorded).
    std::uint64_t rows() {
        csv_.flush();
        return rows_before_ + csv_.rows();
    }
    /// checkpoint.gfsnap, listed in the manifest. Written as checkpoint.next.gfsnap first and
    /// renamed once the manifest lists it, so that a kill at any instant leaves a checkpoint
    /// that the manifest describes (settle_checkpoint).
    void checkpoint(Simulation& s) {
        save_snapshot(dir_ / layout::kCheckpointNext, s.state(), run_provenance(dir_, parent_));
        m_.checkpoint_hash = state_hash(s.state());
        m_.checkpoint_step = s.step_count();
        m_.checkpoint_thermo_rows = rows();
        m_.checkpoint_events_state = events_ ? events_->state() : "";
        m_.write(dir_);
        fs::rename(dir_ / layout::kCheckpointNext, dir_ / layout::kCheckpoint);
        sync_directory(dir_);
        clock_.restart();
    }
    /// A checkpoint at the step interval or wall-clock interval, unless the stage has just
    /// ended: its last thermo row is measured at the force evaluation of the step, which a
    /// resumed run cannot measure again, so the checkpoint waits for the next step. Returns
    /// whether it was written.
    bool periodic_checkpoint(Simulation& s) {
        if ((*protocol_)[s.protocol().stage_index]->done(s)) return false;
        checkpoint(s);
        return true;
    }
    /// A snapshot was written: it is the parent of what follows (and a resume point itself).
    void set_parent(std::string hash) {
        parent_ = std::move(hash);
        clock_.restart();
    }
    const std::string& parent() const { return parent_; }
    /// The event detectors, whose state every checkpoint records.
    void set_events(const EventObserver* events) { events_ = events; }

  private:
    fs::path dir_;
    Manifest& m_;
    ThermoCsv csv_;
    std::uint64_t rows_before_;
    std::string parent_;
    ThermoObserver thermo_;
    CallbackObserver every_;
    WallClockObserver clock_;
    std::unique_ptr<ProgressObserver> progress_;
    const Protocol* protocol_ = nullptr;
    const EventObserver* events_ = nullptr;
};

/// The event snapshots of a complete shear: the configured rewinds (made where missing), each
/// handed to on_event_snapshot. Interrupted if the stop flag ended a rewind in the pool.
RunStatus finish_events(const fs::path& dir, Manifest& m, const RunConfig& config,
                        const RunOptions& options) {
    std::vector<EventSnapshotEntry> made;
    try {
        made = rewind_configured(dir, m, config, options.skin, options.quiet, options.rewinder);
    } catch (const Error&) {
        if (options.stop && options.stop->load()) return RunStatus::Interrupted;
        throw;
    }
    for (const EventSnapshotEntry& e : made)
        if (options.on_event_snapshot) options.on_event_snapshot(e);
    return RunStatus::Ok;
}

/// Hands the rewinder the rewinds that the rules select as soon as `e` is confirmed.
void queue_early_rewind(const Manifest& m, const RunConfig& config, const RunOptions& options,
                        const CatalogEvent& e) {
    if (!options.rewinder) return;
    const std::string rule = early_rule(e, config.events);
    if (!rule.empty())
        options.rewinder->queue(plan_rewind(m, config.events, e, rule, config.events.rewind_after));
}

/// An interrupted or blown-up preparation (`shear` false) or shear: a checkpoint to resume
/// from, or the failure in the manifest.
RunStatus stop(const RunOutcome& out, bool shear, Manifest& m, const fs::path& dir, Recorder& rec,
               Simulation& sim, bool quiet) {
    if (out.kind == RunOutcome::Kind::BlowUp) {
        if (shear) m.shear_status = "failed";
        m.message = (shear ? "" : "preparation blew up: ") + out.message;
        m.write(dir);
        std::fprintf(stderr, "grainfork: %s\n", m.message.c_str());
        return RunStatus::BlowUp;
    }
    if (shear) m.shear_status = "interrupted";
    rec.checkpoint(sim);
    if (!quiet)
        std::fprintf(
            stderr,
            "grainfork: %s interrupted at step %llu; checkpoint written, continue with "
            "the same command%s\n",
            shear ? "shear" : "preparation", static_cast<unsigned long long>(sim.step_count()),
            shear ? (" (or `grainfork shear " + dir.string() + " --resume`)").c_str() : "");
    return RunStatus::Interrupted;
}

/// Finishes or undoes the checkpoint a killed process was writing (Recorder::checkpoint): a
/// checkpoint.next.gfsnap the manifest lists becomes checkpoint.gfsnap, one it does not list
/// (the manifest was not written yet) is removed.
void settle_checkpoint(const fs::path& dir, const Manifest& m) {
    const fs::path next = dir / layout::kCheckpointNext;
    if (!fs::exists(next)) return;
    if (!m.checkpoint_hash.empty() && state_hash(load_snapshot(next).state) == m.checkpoint_hash)
        fs::rename(next, dir / layout::kCheckpoint);
    else
        fs::remove(next);
    sync_directory(dir);
}

/// Refuses a checkpoint.gfsnap (state hash `hash`) that is not the one the manifest lists.
void check_checkpoint(const fs::path& dir, const Manifest& m, const std::string& hash) {
    if (hash != m.checkpoint_hash)
        throw Error((dir / layout::kCheckpoint).string() +
                    ": state hash does not match manifest.json checkpoint_hash");
}

}  // namespace

std::uint64_t truncate_thermo(const fs::path& file, std::uint64_t step,
                              std::optional<std::uint64_t> rows) {
    if (!fs::exists(file)) return 0;
    const std::string text = read_text(file);
    std::string out;
    std::size_t pos = 0;
    std::uint64_t kept = 0, stage_ends = 0;
    bool header = true, right_after = true;
    while (pos < text.size()) {
        std::size_t end = text.find('\n', pos);
        if (end == std::string::npos) break;  // a partial last line is dropped
        const std::string line = text.substr(pos, end - pos + 1);
        pos = end + 1;
        if (header) {
            out += line;
            header = false;
            continue;
        }
        const std::uint64_t row_step = std::stoull(line.substr(0, line.find(',')));
        if (!rows) {
            if (row_step <= step) out += line;
        } else if (kept < *rows) {
            out += line;
            ++kept;
        } else if (right_after && row_step == step) {
            out += line;  // the end row of a stage that ended at the resume point's step
            ++stage_ends;
        } else {
            right_after = false;
        }
    }
    if (rows && kept < *rows)
        throw Error(file.string() + ": holds " + std::to_string(kept) + " rows, the manifest " +
                    std::to_string(*rows) + " before the resume point (was it edited?)");
    if (out != text) write_text_atomic(file, out);
    return stage_ends;
}

bool holds_run_of(const RunConfig& config, const fs::path& dir) {
    const fs::path file = dir / layout::kConfig;
    if (!fs::exists(file)) return false;
    const auto diff = RunConfig::from_file(file).differences(config);
    if (diff.empty()) return true;
    std::string list;
    for (const auto& d : diff)
        list += "\n  " + d.key + " = " + d.mine + " in the run, " + d.theirs + " in the config";
    throw Error(dir.string() + ": holds a run of another configuration (" +
                std::to_string(diff.size()) + " key" + (diff.size() == 1 ? "" : "s") + " differ):" +
                list + "\nchoose another --out, or continue the run with its own " + file.string());
}

RunStatus prepare_run(const RunConfig& config, const fs::path& dir, const RunOptions& options) {
    const bool existing = holds_run_of(config, dir);
    Manifest m;
    if (existing && fs::exists(dir / layout::kManifest)) {
        m = Manifest::read(dir);
        if (!m.prepared_hash.empty()) {
            if (!options.quiet)
                std::fprintf(stderr, "grainfork: %s: already prepared\n", dir.c_str());
            return RunStatus::Ok;
        }
    }
    // the starting point: the preparation's checkpoint, or the gas from the seed
    settle_checkpoint(dir, m);
    const bool resume = !m.checkpoint_hash.empty() && fs::exists(dir / layout::kCheckpoint);
    std::uint64_t stage_ends = 0;
    State s;
    if (resume) {
        s = load_snapshot(dir / layout::kCheckpoint).state;
        check_checkpoint(dir, m, state_hash(s));
        stage_ends =
            truncate_thermo(dir / layout::kThermo, m.checkpoint_step, m.checkpoint_thermo_rows);
    } else {
        fs::create_directories(dir);
        if (!existing) write_text_atomic(dir / layout::kConfig, config.to_toml());
        m = Manifest{};
        m.config_hash = sha256_hex(read_text(dir / layout::kConfig));
        s = random_gas(config.system.n, config.preparation.phi_initial, config.system.seed,
                       Bidisperse{config.system.size_ratio});
        s.dynamics.law = config.preparation_law();
        s.dynamics.kinematics = config.kinematics();
        s.dynamics.dt = config.preparation.dt;
        s.dynamics.max_overlap_fraction = config.material.max_overlap_fraction;
    }
    m.message.clear();
    Simulation sim(std::move(s), SimulationOptions{options.skin});
    const Protocol protocol = config.preparation_protocol();
    Recorder rec(dir, config, m, resume,
                 resume ? m.checkpoint_thermo_rows.value_or(0) + stage_ends : 0, "", stage_ends);
    const RunOutcome out =
        run_protocol(protocol, sim, rec.observers(protocol, options.quiet), options.stop);
    if (out.kind != RunOutcome::Kind::Finished)
        return stop(out, false, m, dir, rec, sim, options.quiet);
    save_snapshot(dir / layout::kPrepared, sim.state(), run_provenance(dir, ""));
    m.prepared_hash = state_hash(sim.state());
    m.prepared_step = sim.step_count();
    m.prepared_thermo_rows = rec.rows();
    m.checkpoint_hash.clear();
    m.checkpoint_step = 0;
    m.checkpoint_thermo_rows.reset();
    m.write(dir);
    fs::remove(dir / layout::kCheckpoint);  // the preparation's: listed nowhere any more
    return RunStatus::Ok;
}

RunStatus shear_run(const fs::path& dir, bool resume, const RunOptions& options) {
    Manifest m = Manifest::read(dir);
    const RunConfig config = RunConfig::from_file(dir / layout::kConfig);
    if (m.prepared_hash.empty())
        throw Error(dir.string() + ": the preparation has not finished (run `grainfork prepare`)");
    if (m.shear_status == "complete" && resume) {
        if (!options.quiet)
            std::fprintf(stderr, "grainfork: shear already complete in %s\n", dir.c_str());
        if (options.on_snapshot)
            for (const auto& e : m.snapshots) options.on_snapshot(e);
        return finish_events(dir, m, config, options);
    }
    // the starting point: prepared state, or the latest resume point
    settle_checkpoint(dir, m);
    fs::path start = dir / layout::kPrepared;
    std::uint64_t start_step = m.prepared_step;
    std::optional<std::uint64_t> start_rows = m.prepared_thermo_rows;
    std::string start_events;  // the event detectors' state at the start point
    bool fresh = true;
    if (resume) {
        if (!m.checkpoint_hash.empty() && m.checkpoint_step >= start_step &&
            fs::exists(dir / layout::kCheckpoint)) {
            start = dir / layout::kCheckpoint;
            start_step = m.checkpoint_step;
            start_rows = m.checkpoint_thermo_rows;
            start_events = m.checkpoint_events_state;
            fresh = false;
        }
        for (const auto& e : m.snapshots)
            if (e.step > start_step || (fresh && e.step >= start_step)) {
                start = dir / e.file;
                start_step = e.step;
                start_rows = e.thermo_rows;
                start_events = e.events_state;
                fresh = false;
            }
    }
    Snapshot snap = load_snapshot(start);
    const std::string start_hash = state_hash(snap.state);
    if (start == dir / layout::kCheckpoint) check_checkpoint(dir, m, start_hash);
    if (fresh) {
        if (start_hash != m.prepared_hash)
            throw Error(start.string() + ": state hash does not match manifest.json prepared_hash");
        snap.state.protocol = ProtocolState{};
        m.snapshots.clear();
        m.checkpoint_hash.clear();
        m.checkpoint_step = 0;
        m.checkpoint_thermo_rows.reset();
        m.checkpoint_events_state.clear();
        m.keyframes.clear();
        m.event_snapshots.clear();
        m.event_warnings.clear();
        fs::remove(dir / layout::kCheckpoint);
        fs::remove_all(dir / layout::kEvents);
        fs::remove(dir / layout::kEventsCsv);
    }
    // the event detectors where the start point left them, events.csv cut back to their events
    std::unique_ptr<EventObserver> events;
    if (config.events.enabled()) {
        if (!fresh && start_events.empty())
            throw Error(start.string() +
                        ": the manifest holds no event detector state for this resume point");
        EventDetectors detectors =
            fresh ? EventDetectors(config.events.detect)
                  : EventDetectors::from_state_json(config.events.detect, start_events,
                                                    (dir / layout::kManifest).string());
        open_events_csv(dir / layout::kEventsCsv, detectors.confirmed());
        events = std::make_unique<EventObserver>(dir / layout::kEventsCsv, std::move(detectors));
    }
    std::erase_if(m.keyframes, [&](const KeyframeEntry& k) { return k.step > start_step; });
    m.event_snapshots.clear();  // listed once the shear is complete
    const std::uint64_t stage_ends = truncate_thermo(dir / layout::kThermo, start_step, start_rows);
    // drop manifest entries the resumed run will write again
    std::erase_if(m.snapshots, [&](const SnapshotEntry& e) { return e.step > start_step; });
    if (events) {
        // the early rewinds of the events seen before the start point, then of each as it comes
        for (const CatalogEvent& e : read_catalog(dir)) queue_early_rewind(m, config, options, e);
        events->on_confirmed = [&](const CatalogEvent& e) {
            queue_early_rewind(m, config, options, e);
        };
    }
    m.shear_status = "running";
    m.final_hash.clear();
    m.message.clear();
    m.write(dir);
    fs::create_directories(dir / layout::kSnapshots);
    if (options.on_snapshot)
        for (const auto& e : m.snapshots) options.on_snapshot(e);

    // the rows the file holds now: counted, or (a manifest without counts) read back
    std::uint64_t rows = 0;
    if (start_rows) {
        rows = *start_rows + stage_ends;
    } else if (fs::exists(dir / layout::kThermo)) {
        const std::string t = read_text(dir / layout::kThermo);
        rows = static_cast<std::uint64_t>(std::count(t.begin(), t.end(), '\n'));
        rows -= rows > 0;  // the header
    }
    Simulation sim(std::move(snap.state), SimulationOptions{options.skin});
    const Protocol protocol = config.shear_protocol();
    Recorder rec(dir, config, m, true, rows, start_hash, stage_ends);
    CallbackObserver snapshots(Event::Kind::StrainReached, [&](const Event& e, Simulation& s) {
        const std::string rel = layout::snapshot_file(e.index, e.target_strain);
        const State& st = s.state();
        save_snapshot(dir / rel, st, run_provenance(dir, rec.parent()));
        SnapshotEntry entry{e.index,        e.target_strain,
                            st.strain,      st.step,
                            st.time,        rel,
                            state_hash(st), static_cast<std::uint64_t>(fs::file_size(dir / rel)),
                            rec.rows(),     events ? events->state() : ""};
        rec.set_parent(entry.state_hash);
        m.put(entry);
        m.write(dir);
        if (options.on_snapshot) options.on_snapshot(entry);
    });
    // keyframes: kept states the rewinds replay from (not resume points)
    const std::uint64_t keyframe_every = events ? config.events.keyframe_every : 0;
    CallbackObserver keyframes(
        Event::Kind::Every,
        [&](const Event&, Simulation& s) {
            const State& st = s.state();
            const std::string rel = layout::keyframe_file(st.step);
            fs::create_directories((dir / rel).parent_path());
            save_snapshot(dir / rel, st, run_provenance(dir, rec.parent()));
            m.keyframes.push_back({st.step, st.strain, rel, state_hash(st)});
            m.write(dir);
        },
        keyframe_every);
    // keyframes first: an event confirmed at a step rewinds from the bases written up to it;
    // then the detectors: every resume point after them records what they have seen
    std::vector<Observer*> more;
    if (keyframe_every > 0) more.push_back(&keyframes);
    if (events) more.push_back(events.get());
    more.push_back(&snapshots);
    rec.set_events(events.get());
    const RunOutcome out =
        run_protocol(protocol, sim, rec.observers(protocol, options.quiet, more), options.stop);
    if (out.kind != RunOutcome::Kind::Finished)
        return stop(out, true, m, dir, rec, sim, options.quiet);
    rec.rows();      // flushed
    events.reset();  // events.csv closed
    m.shear_status = "complete";
    m.final_hash = state_hash(sim.state());
    m.write(dir);
    return finish_events(dir, m, config, options);
}

}  // namespace grainfork
