// Scaffolding: replaced by the real `ertvr accuracy` in this same change series.
#include "commands.hpp"

#include <stdexcept>

namespace ertvr::cli {

void addAccuracyCommand(CLI::App& app) {
    auto* command = app.add_subcommand("accuracy", "(not yet available)");
    command->callback([] { throw std::runtime_error("accuracy: not yet available"); });
}

}  // namespace ertvr::cli
