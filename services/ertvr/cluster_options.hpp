// The options of a distributed run that say which services render and how they are set up: --local
// with r, c, v, s (or --processes and the guideline) or --cluster FILE, ERT mode, schedule,
// --ship-blocks, CURVE, timeouts, and the frame options. `ertvr render` and `ertvr serve` register and check them here, so
// both commands take them alike and refuse them with the same messages.
#pragma once

#include "run.hpp"
#include "log.hpp"
#include "messages.hpp"
#include "scene.hpp"

#include <CLI/CLI.hpp>

#include <memory>
#include <string>

namespace ertvr::cli {

struct ClusterOptions {
    // The method (set by `ertvr render`'s --method, registered there with the sequential method;
    // `ertvr serve` renders block-cyclic), ERT mode, schedule and knobs (frame_options_cli.hpp).
    proto::FrameOptions frame;
    int marginVoxels = 16;  // set by `ertvr render`'s --margin: SRCLB's is render's alone
    int threads = 0;     // each renderer process's (0: 1); registered by each command, whose meanings differ
    int processes = 0;   // 0: --renderers/--compositors decide
    int renderers = 0, compositors = 0;  // 0: not given (3 and 1, or from --processes)
    bool autoTune = false;
    std::string blocks = "4x4x4", tiles = "8x8";
    std::string cluster;
    bool shutdownServices = false;  // --cluster: Shutdown instead of Release at the end
    int waitSeconds = 0;            // --cluster: how long to retry a busy cluster
    bool local = false;  // the default unless --cluster is given
    int timeout = 60;
    bool shipBlocks = false;
    std::string subimagePrecision = "float";
    double peerTimeout = 5;
    std::string curveKey, curveServer;
    std::string logLevel = "warn";
};

// Registers every option of ClusterOptions on `cmd`, the frame options among them, except --method,
// --margin and --threads.
void addClusterOptions(CLI::App& cmd, ClusterOptions& options);

// Checks the options against each other and the scene (std::invalid_argument naming the option),
// starts the local services or reads the cluster file, and sets the services up for `scene`.
std::unique_ptr<launcher::Run> startDistributed(const ClusterOptions& options, const Scene& scene);

}  // namespace ertvr::cli
