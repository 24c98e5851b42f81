// The subcommands of `ertvr`. Each registers itself on the app; its callback does the work and
// throws on error (main prints the message and exits non-zero).
#pragma once

#include <CLI/CLI.hpp>

#include <array>
#include <string>

namespace ertvr::cli {

void addRenderCommand(CLI::App& app);
void addInfoCommand(CLI::App& app);
void addResampleCommand(CLI::App& app);
void addBenchKernelCommand(CLI::App& app);
void addBenchBlocksCommand(CLI::App& app);
void addBenchCommand(CLI::App& app);
void addKeygenCommand(CLI::App& app);
void addTuneCommand(CLI::App& app);
void addAccuracyCommand(CLI::App& app);
void addBenchEffectsCommand(CLI::App& app);
void addSoakCommand(CLI::App& app);
void addSimulateCommand(CLI::App& app);
void addServeCommand(CLI::App& app);

// Parses "AxBxC" (each a positive integer) or throws std::invalid_argument naming `option`.
std::array<int, 3> parseDims(const std::string& text, const std::string& option);

// Parses "AxB" (each a positive integer) or throws std::invalid_argument naming `option`.
std::array<int, 2> parseDimsPair(const std::string& text, const std::string& option);

// std::thread::hardware_concurrency(), at least 1.
int defaultThreads();

}  // namespace ertvr::cli
