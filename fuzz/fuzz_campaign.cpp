// libFuzzer target for the campaign file (CampaignSpec::from_string, CampaignPlan::expand),
// scripts/fuzz.sh. Any input either parses and expands or throws grainfork::Error; an expanded
// plan survives its plan.json round trip and yields a task graph whose dependencies come first.
#include <unistd.h>

#include <filesystem>
#include <set>

#include "campaign/Campaign.hpp"
#include "engine/Error.hpp"
#include "fuzz/FuzzInput.hpp"
#include "io/TextFile.hpp"

namespace {

/// A directory with the base configs a fuzzed campaign file can name.
std::filesystem::path base_dir() {
    static const std::filesystem::path dir = [] {
        const auto d = std::filesystem::temp_directory_path() /
                       ("grainfork-fuzz-campaign-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        grainfork::write_text_atomic(d / "base.toml",
                                     "[system]\nn = 100\n[shear]\nrate = 1e-4\ngamma_max = 0.2\n"
                                     "[snapshots]\nstrains = [0.0, 0.1]\n");
        grainfork::write_text_atomic(d / "bad.toml", "[system]\nn = -1\n");
        return d;
    }();
    return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace grainfork;
    const std::string text = fuzz::text(data, size);
    // `base` may name any file: keep the fuzzer away from the special ones (reading
    // /proc/kcore or /dev/zero is not what is tested)
    for (const char* p : {"/proc", "/dev", "/sys"})
        if (text.find(p) != std::string::npos) return 0;
    try {
        const CampaignSpec spec = CampaignSpec::from_string(text, "fuzz-campaign.toml", base_dir());
        if (spec.seeds.size() * spec.loading.size() > 64) return 0;  // time, not coverage
        const CampaignPlan plan = CampaignPlan::expand(spec);
        const std::string json = plan.to_json();
        fuzz::require(CampaignPlan::from_json(json, "plan.json").to_json() == json,
                      "plan.json round trip", json);
        std::set<std::string> seen;
        for (const TaskUnit& u : plan.units()) {
            for (const auto& d : u.deps)
                fuzz::require(seen.count(d) > 0, "dependencies come first", u.id + " needs " + d);
            seen.insert(u.id);
        }
    } catch (const Error&) {
    }
    return 0;
}
