#include "tuning.hpp"

#include "run.hpp"
#include "volume_source.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

namespace ertvr::launcher {

std::string gridText(const std::array<int, 3>& v) {
    return std::to_string(v[0]) + "x" + std::to_string(v[1]) + "x" + std::to_string(v[2]);
}
std::string gridText(const std::array<int, 2>& s) { return std::to_string(s[0]) + "x" + std::to_string(s[1]); }

namespace {

// One candidate on a fresh local cluster: a warm-up frame (connections, page faults), then `frames`
// timed frames over the scene's views in turn.
GridMeasurement measureFrames(const Scene& scene, const ProcessSplit& split, const std::array<int, 3>& blocks,
                              const std::array<int, 2>& tiles, int frames) {
    Options options;
    options.blocks = blocks;
    options.tiles = tiles;
    options.frame.ert = proto::ErtMode::Global;

    GridMeasurement m{blocks, tiles, {}, 0, 0};
    Run pipeline(scene, LocalServices{split.renderers, split.compositors, "warn", std::chrono::seconds(300)}, options,
                 service::Logger("ertvr-tune", service::LogLevel::Warn));
    pipeline->render(0);
    const int viewCount = static_cast<int>(scene.camera.views.size());
    double samples = 0;
    for (int i = 0; i < frames; ++i) {
        const Frame f = pipeline->render(i % viewCount);
        m.frameMs.push_back(f.wallMs);
        samples += static_cast<double>(f.samples);
    }
    m.meanMs = std::accumulate(m.frameMs.begin(), m.frameMs.end(), 0.0) / frames;
    m.meanSamples = samples / frames;
    return m;
}

void printMeasurement(const GridMeasurement& m) {
    const long long v = 1LL * m.blocks[0] * m.blocks[1] * m.blocks[2], s = 1LL * m.tiles[0] * m.tiles[1];
    std::printf("  v %-9s (%4lld)  s %-6s (%4lld)  %9.1f ms  N = %.3g\n", gridText(m.blocks).c_str(), v,
                gridText(m.tiles).c_str(), s, m.meanMs, m.meanSamples);
    std::fflush(stdout);
}

// Before the first candidate of each search: what it raises (and, before the v search, the costs and split).
void printSearchStart(const Tuning& t, const GridTrial& trial, double voxels, double pixels, int views) {
    const ProcessSplit& split = trial.split;
    if (trial.raisingTiles) {
        std::printf("s from c = %d (blocks %s):\n", split.compositors, gridText(trial.blocks).c_str());
        return;
    }
    std::printf("w1 = %.2f ns per sample (ray-casting kernel, 1 thread)\n", t.costs.w1 * 1e9);
    std::printf("w2 = %.2f ns per pixel (TileCompositor::accept)\n", t.costs.w2 * 1e9);
    std::printf("r/c = (w1 + w2)/w2 * n^3/n^2 = %.2f * %.0f voxels / %.0f pixels = %.1f  ->  r = %d, c = %d\n",
                (t.costs.w1 + t.costs.w2) / t.costs.w2, voxels, pixels, split.ratio, split.renderers, split.compositors);
    std::fflush(stdout);
    std::printf("v from r = %d (tiles fixed at %s), %d frame(s) each:\n", split.renderers, gridText(trial.tiles).c_str(), views);
}

}  // namespace

Tuning tune(const Scene& scene, int processes, int views, bool verbose) {
    if (views < 1) throw std::invalid_argument("--views: expected at least 1");
    const auto start = std::chrono::steady_clock::now();
    Tuning t;
    const VolumeHeader header = describeVolume(scene.volume);
    const double voxels = static_cast<double>(header.dims[0]) * header.dims[1] * header.dims[2];
    const double pixels = static_cast<double>(scene.image.width) * scene.image.height;
    t.volumeN = std::cbrt(voxels);
    t.screenN = std::sqrt(pixels);
    // Checked before the costs are measured, so a bad --processes fails at once.
    splitProcesses(processes, {1, 1}, t.volumeN, t.screenN);
    t.costs = measureCosts();

    PlanInput input;
    input.processes = processes;
    input.costs = t.costs;
    input.volumeDims = header.dims;
    input.cellSize = scene.render.macrocellSize;
    input.image = {scene.image.width, scene.image.height};
    t.plan = planProcesses(input, GridRule::Search, [&](const GridTrial& trial) {
        if (verbose && trial.index == 0) printSearchStart(t, trial, voxels, pixels, views);
        auto& search = trial.raisingTiles ? t.sSearch : t.vSearch;
        search.push_back(measureFrames(scene, trial.split, trial.blocks, trial.tiles, views));
        if (verbose) printMeasurement(search.back());
        return search.back().meanMs;
    });
    t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return t;
}

}  // namespace ertvr::launcher
