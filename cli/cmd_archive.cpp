// grainfork archive pack|list|verify|unpack: a run directory as one shareable tar file.
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/Command.hpp"
#include "snapshot/Archive.hpp"

namespace grainfork::cli {

namespace {

nlohmann::ordered_json members_json(const ArchiveManifest& m) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const ArchiveMember& e : m.members) {
        nlohmann::ordered_json j = {{"path", e.path}, {"size", e.size}, {"sha256", e.sha256}};
        if (e.snapshot)
            j["snapshot"] = {{"state_hash", e.snapshot->state_hash},
                             {"step", e.snapshot->step},
                             {"n", e.snapshot->n}};
        a.push_back(std::move(j));
    }
    return a;
}

void print_members(const ArchiveManifest& m) {
    for (const ArchiveMember& e : m.members) {
        std::printf("%12" PRIu64 "  %.12s  %s", e.size, e.sha256.c_str(), e.path.c_str());
        if (e.snapshot)
            std::printf("  [snapshot: %" PRIu64 " grains, step %" PRIu64 ", state %.12s]",
                        e.snapshot->n, e.snapshot->step, e.snapshot->state_hash.c_str());
        std::printf("\n");
    }
}

}  // namespace

void register_archive(CLI::App& app) {
    CLI::App* arch = app.add_subcommand(
        "archive",
        "one shareable file for a run directory: config, manifest, snapshots, results "
        "(a tar, zstd-compressed for .tar.zst, with a SHA-256 manifest)");
    arch->require_subcommand(1);

    {
        struct Opt {
            std::string dir, out;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd =
            arch->add_subcommand("pack", "pack a run directory into FILE (.tar or .tar.zst)");
        cmd->add_option("DIR", o->dir, "run directory")->required()->check(CLI::ExistingDirectory);
        cmd->add_option("-o,--out", o->out, "archive to write (.tar or .tar.zst)")->required();
        cmd->callback([o] {
            const ArchiveManifest m = pack_archive(o->dir, o->out);
            std::uint64_t total = 0;
            for (const auto& e : m.members) total += e.size;
            std::printf("%s: %zu members, %" PRIu64 " bytes before compression\n", o->out.c_str(),
                        m.members.size(), total);
            set_exit(kOk);
        });
    }
    {
        struct Opt {
            std::string file;
            bool json = false;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = arch->add_subcommand("list", "list the members recorded in the manifest");
        cmd->add_option("FILE", o->file, "archive")->required();
        cmd->add_flag("--json", o->json, "print the manifest as JSON");
        cmd->callback([o] {
            const ArchiveManifest m = list_archive(o->file);
            if (o->json) {
                nlohmann::ordered_json j = {{"file", o->file},
                                            {"format_version", m.format_version},
                                            {"created_utc", m.created_utc},
                                            {"grainfork_version", m.grainfork_version},
                                            {"git_commit", m.git_commit},
                                            {"members", members_json(m)}};
                std::printf("%s\n", j.dump(2).c_str());
            } else {
                std::printf("%s: %zu members, packed %s by grainfork %s (%s)\n", o->file.c_str(),
                            m.members.size(), m.created_utc.c_str(), m.grainfork_version.c_str(),
                            m.git_commit.c_str());
                print_members(m);
            }
            set_exit(kOk);
        });
    }
    {
        struct Opt {
            std::string file;
            bool json = false;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = arch->add_subcommand(
            "verify",
            "read every member and check it against the manifest; exit 1 and name each "
            "corrupted, missing or extra member if any");
        cmd->add_option("FILE", o->file, "archive")->required();
        cmd->add_flag("--json", o->json, "print the report as JSON");
        cmd->callback([o] {
            const ArchiveReport r = verify_archive(o->file);
            if (o->json) {
                nlohmann::ordered_json j = {{"file", o->file},       {"ok", r.ok()},
                                            {"checked", r.checked},  {"corrupted", r.corrupted},
                                            {"missing", r.missing},  {"extra", r.extra},
                                            {"problems", r.problems}};
                std::printf("%s\n", j.dump(2).c_str());
            } else {
                for (const auto& p : r.corrupted) std::printf("corrupted: %s\n", p.c_str());
                for (const auto& p : r.missing) std::printf("missing:   %s\n", p.c_str());
                for (const auto& p : r.extra) std::printf("extra:     %s\n", p.c_str());
                for (const auto& p : r.problems) std::printf("problem:   %s\n", p.c_str());
                if (r.ok())
                    std::printf("%s: OK, %zu members match the manifest\n", o->file.c_str(),
                                r.checked);
                else
                    std::printf("%s: FAILED\n", o->file.c_str());
            }
            set_exit(r.ok() ? kOk : kFailure);
        });
    }
    {
        struct Opt {
            std::string file, out;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = arch->add_subcommand(
            "unpack",
            "unpack into a new run directory (checked against the manifest first; "
            "nothing is left behind if it does not match)");
        cmd->add_option("FILE", o->file, "archive")->required();
        cmd->add_option("-o,--out", o->out, "run directory to create (absent or empty)")
            ->required();
        cmd->callback([o] {
            const ArchiveManifest m = unpack_archive(o->file, o->out);
            std::printf("%s: %zu members unpacked and verified\n", o->out.c_str(),
                        m.members.size());
            set_exit(kOk);
        });
    }
}

}  // namespace grainfork::cli
