// ertvr: the launcher and client of the distributed volume renderer, for users. The measurement
// harnesses are a second executable, ertvr-lab; `ertvr bench ...` and the others run it from this
// executable's folder, so their command lines work with either name.
#include "commands.hpp"
#include "lab_names.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

namespace {

// Replaces this process with ertvr-lab beside it, argv unchanged (so its messages name `ertvr`, as
// the user typed); returns only when that fails.
int runLab(char** argv) {
    const std::string lab = (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "ertvr-lab").string();
    execv(lab.c_str(), argv);
    std::fprintf(stderr, "ertvr: error: %s is a measurement harness of ertvr-lab, which did not start from %s: %s\n",
                 argv[1], lab.c_str(), std::strerror(errno));
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    using ertvr::cli::kLabCommands;
    if (argc > 1 && std::find(kLabCommands.begin(), kLabCommands.end(), argv[1]) != kLabCommands.end())
        return runLab(argv);
    CLI::App app{"ertvr: distributed direct volume rendering with global early ray termination"};
    app.require_subcommand(1);
    ertvr::cli::addRenderCommand(app);
    ertvr::cli::addInfoCommand(app);
    ertvr::cli::addResampleCommand(app);
    ertvr::cli::addKeygenCommand(app);
    ertvr::cli::addServeCommand(app);
    app.footer("Measurement harnesses: bench, bench-kernel, bench-blocks, bench-effects, accuracy, soak, simulate, tune.\n"
               "They are ertvr-lab's; `ertvr COMMAND ...` runs `ertvr-lab COMMAND ...` from this folder (see "
               "`ertvr-lab --help`).");
    return ertvr::cli::runApp(app, "ertvr", argc, argv);
}
