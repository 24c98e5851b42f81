#include "cli_parse.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <thread>

namespace ertvr::cli {

std::array<int, 3> parseDims(const std::string& text, const std::string& option) {
    std::array<int, 3> dims{};
    int used = 0;
    if (std::sscanf(text.c_str(), "%dx%dx%d%n", &dims[0], &dims[1], &dims[2], &used) != 3 ||
        used != static_cast<int>(text.size()) || dims[0] < 1 || dims[1] < 1 || dims[2] < 1)
        throw std::invalid_argument(option + ": expected AxBxC with positive integers, got '" + text + "'");
    return dims;
}

std::array<int, 2> parseDimsPair(const std::string& text, const std::string& option) {
    std::array<int, 2> dims{};
    int used = 0;
    if (std::sscanf(text.c_str(), "%dx%d%n", &dims[0], &dims[1], &used) != 2 || used != static_cast<int>(text.size()) ||
        dims[0] < 1 || dims[1] < 1)
        throw std::invalid_argument(option + ": expected AxB with positive integers, got '" + text + "'");
    return dims;
}

int defaultThreads() { return std::max(1u, std::thread::hardware_concurrency()); }

int runApp(CLI::App& app, const char* name, int argc, char** argv) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: error: %s\n", name, e.what());
        return 1;
    }
    return 0;
}

}  // namespace ertvr::cli
