// The subcommands of `ertvr`, the user's: render, info, resample, keygen, serve. Each registers
// itself on the app; its callback does the work and throws on error (main prints the message and
// exits non-zero). The measurement harnesses are ertvr-lab's (lab/lab_commands.hpp).
#pragma once

#include "cli_parse.hpp"

#include <CLI/CLI.hpp>

namespace ertvr::cli {

void addRenderCommand(CLI::App& app);
void addInfoCommand(CLI::App& app);
void addResampleCommand(CLI::App& app);
void addKeygenCommand(CLI::App& app);
void addServeCommand(CLI::App& app);

}  // namespace ertvr::cli
