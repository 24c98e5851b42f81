// ertvr: the launcher and client of the distributed volume renderer.
#include "commands.hpp"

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

}  // namespace ertvr::cli

int main(int argc, char** argv) {
    CLI::App app{"ertvr: distributed direct volume rendering with global early ray termination"};
    app.require_subcommand(1);
    ertvr::cli::addRenderCommand(app);
    ertvr::cli::addInfoCommand(app);
    ertvr::cli::addResampleCommand(app);
    ertvr::cli::addBenchKernelCommand(app);
    ertvr::cli::addBenchBlocksCommand(app);
    ertvr::cli::addBenchCommand(app);
    ertvr::cli::addKeygenCommand(app);
    ertvr::cli::addTuneCommand(app);
    ertvr::cli::addAccuracyCommand(app);
    ertvr::cli::addBenchEffectsCommand(app);
    ertvr::cli::addSoakCommand(app);
    ertvr::cli::addSimulateCommand(app);
    ertvr::cli::addServeCommand(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "ertvr: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
