// grainfork laws: the registered contact laws and their parameters (engine/ContactLaw.hpp).
// `--markdown` prints docs/config.md's table, which a test keeps equal to it.
#include <cstdio>
#include <memory>

#include "cli/Command.hpp"
#include "run/RunConfig.hpp"

namespace grainfork::cli {

void register_laws(CLI::App& app) {
    auto markdown = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "laws", "the contact laws: name, parameters ([material] keys, md/import flags), defaults");
    cmd->add_flag("--markdown", *markdown, "as the Markdown table of docs/config.md");
    cmd->callback([markdown] {
        if (*markdown) {
            std::fputs(contact_laws_markdown().c_str(), stdout);
            return;
        }
        Laws::for_each([](auto law) {
            using L = typename decltype(law)::type;
            const typename L::Params defaults{};
            std::printf("%s (schema id %u): %s\n", L::name, L::schema_id, L::summary);
            for (const auto& e : L::params)
                std::printf("  %-12s %s, default %g, %s [%s]: %s\n", e.info.key, e.info.symbol,
                            defaults.*e.field, range_text(e.info).c_str(), e.info.unit,
                            e.info.help);
        });
    });
}

}  // namespace grainfork::cli
