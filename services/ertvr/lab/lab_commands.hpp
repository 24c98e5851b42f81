// The subcommands of `ertvr-lab`, the measurement harnesses: bench, bench-kernel, bench-blocks,
// bench-effects, accuracy, soak, simulate, tune. `ertvr COMMAND ...` runs `ertvr-lab COMMAND ...`
// for each of these (kLabCommands, lab_names.hpp), so both command lines work.
#pragma once

#include "cli_parse.hpp"

#include <CLI/CLI.hpp>

namespace ertvr::cli {

void addBenchKernelCommand(CLI::App& app);
void addBenchBlocksCommand(CLI::App& app);
void addBenchCommand(CLI::App& app);
void addTuneCommand(CLI::App& app);
void addAccuracyCommand(CLI::App& app);
void addBenchEffectsCommand(CLI::App& app);
void addSoakCommand(CLI::App& app);
void addSimulateCommand(CLI::App& app);

}  // namespace ertvr::cli
