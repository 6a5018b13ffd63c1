#include "branches/FaultHook.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "engine/Error.hpp"
#include "kinds/KindRegistry.hpp"

namespace grainfork {

namespace {

std::string field(const std::string& rule, const std::string& what) {
    return "GRAINFORK_TEST_BRANCH_FAULT rule '" + rule + "': " + what;
}

}  // namespace

Fault fault_for(const std::string& rules, const BranchKind& kind, const std::string& job_dir,
                int attempt) {
    std::size_t pos = 0;
    while (pos < rules.size()) {
        const std::size_t end = std::min(rules.find(',', pos), rules.size());
        const std::string rule = rules.substr(pos, end - pos);
        pos = end + 1;
        if (rule.empty()) continue;
        const std::size_t c1 = rule.find(':');
        if (c1 == std::string::npos) throw Error(field(rule, "expected MODE:KIND[@STEM][:N]"));
        const std::string mode = rule.substr(0, c1);
        std::string target = rule.substr(c1 + 1);
        int max_attempt = 0;  // 0: every attempt
        if (const std::size_t c2 = target.find(':'); c2 != std::string::npos) {
            const std::string n = target.substr(c2 + 1);
            char* e = nullptr;
            const long v = std::strtol(n.c_str(), &e, 10);
            if (n.empty() || *e != '\0' || v < 1)
                throw Error(field(rule, "N must be an integer >= 1"));
            max_attempt = static_cast<int>(v);
            target = target.substr(0, c2);
        }
        std::string kind_name = target, stem_part;
        if (const std::size_t at = target.find('@'); at != std::string::npos) {
            kind_name = target.substr(0, at);
            stem_part = target.substr(at + 1);
        }
        Fault f;
        if (mode == "crash")
            f = Fault::Crash;
        else if (mode == "hang")
            f = Fault::Hang;
        else if (mode == "fail")
            f = Fault::Fail;
        else
            throw Error(field(rule, "MODE must be crash, hang or fail"));
        if (kind_name != "*" && &find_kind(kind_name, field(rule, "KIND")) != &kind) continue;
        if (!stem_part.empty() && job_dir.find(stem_part) == std::string::npos) continue;
        if (max_attempt > 0 && attempt > max_attempt) continue;
        return f;
    }
    return Fault::None;
}

void apply_test_fault(const BranchKind& kind, const std::string& job_dir, int attempt) {
    const char* v = std::getenv("GRAINFORK_TEST_BRANCH_FAULT");
    if (!v || !*v) return;
    switch (fault_for(v, kind, job_dir, attempt)) {
        case Fault::None:
            return;
        case Fault::Crash:
            std::fprintf(stderr, "grainfork: test hook: crashing %s (attempt %d)\n",
                         kind.name.c_str(), attempt);
            std::fflush(stderr);
            std::abort();
        case Fault::Hang:
            std::fprintf(stderr, "grainfork: test hook: hanging %s (attempt %d)\n",
                         kind.name.c_str(), attempt);
            std::fflush(stderr);
            for (;;) ::pause();
        case Fault::Fail:
            std::fprintf(stderr, "grainfork: test hook: failing %s (attempt %d)\n",
                         kind.name.c_str(), attempt);
            std::fflush(stderr);
            std::_Exit(1);
    }
}

}  // namespace grainfork
