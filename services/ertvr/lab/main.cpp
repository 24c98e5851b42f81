// ertvr-lab: the measurement harnesses of the distributed volume renderer (bench, bench-kernel,
// bench-blocks, bench-effects, accuracy, soak, simulate, tune). `ertvr` runs this for those
// subcommands, argv unchanged: its messages then name the executable the user typed.
#include "lab_commands.hpp"

#include <filesystem>
#include <string>

int main(int argc, char** argv) {
    CLI::App app{"ertvr-lab: the measurement harnesses of ertvr (benchmarks, accuracy, soak, simulation, tuning)"};
    app.require_subcommand(1);
    ertvr::cli::addBenchKernelCommand(app);
    ertvr::cli::addBenchBlocksCommand(app);
    ertvr::cli::addBenchCommand(app);
    ertvr::cli::addTuneCommand(app);
    ertvr::cli::addAccuracyCommand(app);
    ertvr::cli::addBenchEffectsCommand(app);
    ertvr::cli::addSoakCommand(app);
    ertvr::cli::addSimulateCommand(app);
    const std::string name = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : "ertvr-lab";
    return ertvr::cli::runApp(app, name.c_str(), argc, argv);
}
