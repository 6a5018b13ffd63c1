// libFuzzer target for the TOML run configuration (RunConfig::from_string), scripts/fuzz.sh.
// Any input either parses or throws grainfork::Error; a parsed config's resolved TOML
// (what `grainfork run` writes to DIR/config.toml) must parse again to the same resolved TOML,
// and its protocols must build.
#include "engine/Error.hpp"
#include "fuzz/FuzzInput.hpp"
#include "run/RunConfig.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace grainfork;
    RunConfig c;
    try {
        c = RunConfig::from_string(fuzz::text(data, size), "fuzz.toml");
    } catch (const Error&) {
        return 0;
    }
    const std::string resolved = c.to_toml();
    std::string again;
    try {
        again = RunConfig::from_string(resolved, "resolved.toml").to_toml();
    } catch (const Error& e) {
        fuzz::require(false, "the resolved config parses", std::string(e.what()) + "\n" + resolved);
    }
    // from_string(to_toml()) is the same config: only the inertial-number comment may go
    fuzz::require(RunConfig::from_string(again, "again.toml").to_toml() == again,
                  "resolving a resolved config changes nothing", resolved + "\n---\n" + again);
    fuzz::require(c.differences(RunConfig::from_string(again, "again.toml")).empty(),
                  "a config and its resolved form do not differ", resolved);
    fuzz::require(c.preparation_protocol().size() == 3 && c.shear_protocol().size() == 1,
                  "the protocols build");
    return 0;
}
