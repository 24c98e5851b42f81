// The paper's guideline (section 4.2) run on this machine for one scene: measures w1 and w2, splits
// the processes into renderers and compositors by equations (1) and (2), then raises v from r and s
// from c (planProcesses with GridRule::Search), timing real distributed frames on a fresh local
// cluster per candidate, until the frame time stops falling. `ertvr-lab tune` reports it; `ertvr
// render --auto` and `ertvr serve --auto` render with what it chooses.
#pragma once

#include "guideline.hpp"
#include "scene.hpp"

#include <array>
#include <vector>

namespace ertvr::launcher {

// One candidate's frames: each frame's wall time, their mean and the mean samples.
struct GridMeasurement {
    std::array<int, 3> blocks;
    std::array<int, 2> tiles;
    std::vector<double> frameMs;
    double meanMs = 0;
    double meanSamples = 0;
};

struct Tuning {
    ProcessPlan plan;
    GuidelineCosts costs;
    double volumeN = 0, screenN = 0;  // the cube root of the voxels, the square root of the pixels
    std::vector<GridMeasurement> vSearch, sSearch;
    double seconds = 0;
};

// Runs the whole search: every candidate is a fresh local cluster of the split's renderers and
// compositors with global ERT, timed as the mean wall time of `views` frames (views 0, 1, ... of the
// scene, starting over when it has fewer) after one warm-up frame. With `verbose`, prints the costs,
// the split and every measurement as it is taken. Throws std::invalid_argument naming "--processes"
// for processes < 2 (before measuring anything) and "--views" for views < 1.
Tuning tune(const Scene& scene, int processes, int views, bool verbose);

std::string gridText(const std::array<int, 3>& v);  // "4x4x4"
std::string gridText(const std::array<int, 2>& s);  // "8x8"

}  // namespace ertvr::launcher
