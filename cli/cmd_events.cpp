// grainfork events: the catalog of plastic events of a run (DIR/events.csv, docs/events.md),
// with the rewound states the manifest lists.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/Command.hpp"
#include "run/EventRewind.hpp"
#include "run/RunDirectory.hpp"

namespace grainfork::cli {

namespace {

struct EventsOpts {
    std::string dir;
    std::string kind;
    bool csv = false;
};

void run_events(const EventsOpts& o) {
    const std::filesystem::path dir(o.dir);
    const Manifest m = Manifest::read(dir);
    if (o.csv) {
        std::fputs(read_events_csv(dir).c_str(), stdout);
        return;
    }
    const std::vector<CatalogEvent> catalog = read_catalog(dir);
    std::printf("%6s  %-10s  %10s  %10s  %12s  %12s  %12s  %10s  %12s  %6s  %s\n", "id", "kind",
                "onset_step", "end_step", "onset_strain", "size", "value", "duration", "energy",
                "dZc", "rewound");
    std::size_t shown = 0;
    for (const CatalogEvent& e : catalog) {
        if (!o.kind.empty() && e.kind != o.kind) continue;
        std::string rewound;
        for (const EventSnapshotEntry& s : m.event_snapshots)
            if (s.event == e.id) rewound += (rewound.empty() ? "" : " ") + s.file;
        std::printf(
            "%6llu  %-10s  %10llu  %10llu  %12.6g  %12.6g  %12.6g  %10.4g  %12.6g  %6lld  %s\n",
            static_cast<unsigned long long>(e.id), e.kind.c_str(),
            static_cast<unsigned long long>(e.onset.step),
            static_cast<unsigned long long>(e.end.step), e.onset.strain, e.size, e.value,
            e.duration(), e.energy_released(), static_cast<long long>(e.contacts_lost()),
            rewound.c_str());
        ++shown;
    }
    std::size_t counts[4] = {0, 0, 0, 0};
    for (const CatalogEvent& e : catalog)
        ++counts[e.kind == "drop" ? 0 : e.kind == "peak" ? 1 : e.kind == "ke_burst" ? 2 : 3];
    std::printf(
        "%zu events (%zu drops, %zu peak, %zu ke bursts, %zu Z crossings)%s; %zu rewound "
        "states\n",
        catalog.size(), counts[0], counts[1], counts[2], counts[3],
        shown == catalog.size() ? "" : (", " + std::to_string(shown) + " shown").c_str(),
        m.event_snapshots.size());
    for (const std::string& w : m.event_warnings) std::printf("warning: %s\n", w.c_str());
}

}  // namespace

void register_events(CLI::App& app) {
    auto o = std::make_shared<EventsOpts>();
    CLI::App* cmd = app.add_subcommand(
        "events", "print the catalog of plastic events of a run (DIR/events.csv, [events])");
    cmd->add_option("DIR", o->dir, "run directory")->required();
    cmd->add_option("--kind", o->kind, "only events of this kind: drop, peak, ke_burst, z_crossing")
        ->check(CLI::IsMember({"drop", "peak", "ke_burst", "z_crossing"}));
    cmd->add_flag("--csv", o->csv, "print events.csv as it is");
    cmd->callback([o] { run_events(*o); });
}

}  // namespace grainfork::cli
