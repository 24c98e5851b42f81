// Scaffolding: replaced by the real `ertvr bench-effects` in this same change series.
#include "commands.hpp"

#include <stdexcept>

namespace ertvr::cli {

void addBenchEffectsCommand(CLI::App& app) {
    auto* command = app.add_subcommand("bench-effects", "(not yet available)");
    command->callback([] { throw std::runtime_error("bench-effects: not yet available"); });
}

}  // namespace ertvr::cli
