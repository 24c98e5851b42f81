// Scaffolding: replaced by the real `ertvr soak` in this same change series.
#include "commands.hpp"

#include <stdexcept>

namespace ertvr::cli {

void addSoakCommand(CLI::App& app) {
    auto* command = app.add_subcommand("soak", "(not yet available)");
    command->callback([] { throw std::runtime_error("soak: not yet available"); });
}

}  // namespace ertvr::cli
