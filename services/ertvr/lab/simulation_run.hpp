// One simulated run: the launcher (launcher::Launcher) and r renderers and c compositors, the same
// code as a real run, on a VirtualNetwork instead of ZeroMQ. `ertvr simulate` and
// `ertvr bench --simulate` are built on it.
#pragma once

#include "cost_model.hpp"
#include "guideline.hpp"
#include "launcher.hpp"
#include "network_model.hpp"
#include "scene.hpp"
#include "transport.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <vector>

namespace ertvr::cli {

struct SimulationConfig {
    proto::FrameOptions frame;  // the method, ERT mode, schedule and knobs of every frame
    int renderers = 1, compositors = 1;  // compositors: 0 for SRC and SRCLB
    std::array<int, 3> blocks{4, 4, 4};
    std::array<int, 2> tiles{16, 16};
    int marginVoxels = 16;  // SRCLB
    sim::NetworkModel network;
    sim::CostModel costs;
    int cores = 0;    // 0: a core per process; else the processes share this many
    int threads = 1;  // threads each renderer's ray casting uses here (speed only: the model charges one core)
    // Where a DEALER's send waits for its peer to read, as in a real run (0: never, to compare).
    int dealerHighWaterMark = service::kDealerHighWaterMark;
};

struct SimulatedFrame {
    launcher::Frame frame;     // image, stats as a real run's; wallMs is the predicted frame time
    nlohmann::json simulation;  // per process: busy, idle, queue lengths, messages, bytes
};

// Sets up the simulated cluster, renders `views` in order and shuts it down. `simSeconds` (if
// given) receives the real time the whole simulation took. Throws on a service's error or a deadlock.
std::vector<SimulatedFrame> simulateViews(const Scene& scene, const SimulationConfig& config, const std::vector<int>& views,
                                          double* simSeconds = nullptr);

// The processes of `method` for p (planProcesses, GridRule::Cyclic): SRC and SRCLB p renderers; the
// block-cyclic method the guideline's split of p (equations 1 and 2 with the model's costs), its v
// (cyclicBlockGrid) and s raised until s >= c.
void chooseProcesses(const Scene& scene, int p, SimulationConfig& config);

// For the block-cyclic method's ready schedule under global ERT: config.tiles raised by
// readyScheduleTiles for its blocks and `scene`'s image; any other frame keeps its tiles.
void raiseReadyScheduleTiles(const Scene& scene, SimulationConfig& config);

}  // namespace ertvr::cli
