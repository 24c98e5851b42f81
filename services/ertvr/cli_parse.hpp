// What the commands of `ertvr` and of `ertvr-lab` parse alike: grid sizes and the default thread count.
#pragma once

#include <CLI/CLI.hpp>

#include <array>
#include <string>

namespace ertvr::cli {

// Parses "AxBxC" (each a positive integer) or throws std::invalid_argument naming `option`.
std::array<int, 3> parseDims(const std::string& text, const std::string& option);

// Parses "AxB" (each a positive integer) or throws std::invalid_argument naming `option`.
std::array<int, 2> parseDimsPair(const std::string& text, const std::string& option);

// std::thread::hardware_concurrency(), at least 1.
int defaultThreads();

// Runs `app` on the command line: its callbacks do the work; a parse error exits as CLI11 says, any
// other exception prints "NAME: error: what" and returns 1.
int runApp(CLI::App& app, const char* name, int argc, char** argv);

}  // namespace ertvr::cli
