// `ertvr bench --simulate`: the paper's Table 1 at the paper's scale and beyond (p = 4..128, and to
// 1024 for the big volume), simulated (ertvr simulate) for SRC, the paper's schedule and the ready
// schedule under the paper's network and a current one; with a calibration against real ZeroMQ runs
// at p = 2, 3, 4 on this machine. Writes simulate.csv, calibration.csv and meta.json, then
// bench/simulate_report.py makes simulate.md and the plots.
#pragma once

#include "frame_options.hpp"

#include <string>
#include <vector>

namespace ertvr::cli {

struct SimulatedBenchOptions {
    std::vector<std::string> datasets;  // default ct-head and big-head (--quick: ct-head)
    std::vector<int> processes;         // default 4..128, and to 1024 for big-head
    int views = 0;                      // 0: 4 (--quick: 1)
    bool quick = false;
    std::string outDir;
    proto::FrameOptions frame;  // the knobs (--ready-wait, --prefetch); the method and modes are the bench's
    // The block-cyclic method's r, c, v, s: "paper" (the paper's Table 2 for the data set it stands
    // for, where it has the p) or "guideline" (equations 1 and 2 with the fitted costs, cyclicBlockGrid).
    std::string parameters = "paper";
};

void runSimulatedBench(const SimulatedBenchOptions& options);

}  // namespace ertvr::cli
