// `ertvr tune`: the paper's guideline (section 4.2) on this machine for one scene. Measures w1 and
// w2, derives r and c, raises v from r and then s from c until the frame time stops falling, and
// writes every measurement with the machine and date as JSON.
#include "cli_checks.hpp"
#include "commands.hpp"
#include "tune.hpp"

#include "machine_info.hpp"

#include "distributed_render.hpp"
#include "local_cluster.hpp"
#include "log.hpp"
#include "macrocell_grid.hpp"
#include "render_stats.hpp"
#include "volume_source.hpp"


#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

namespace ertvr::cli {
namespace {

// Each search measures at most this many grids: with early stopping it keeps a p = 4 run on the
// default scene within a few minutes.
constexpr int kMaxCandidates = 6;
// A step must be faster by more than this fraction to count as falling: frame times on a shared
// machine scatter by a few percent.
constexpr double kTolerance = 0.03;
// The tiles of the v search, the render command's default, unless the compositors need more.
constexpr std::array<int, 2> kSearchTiles{8, 8};

struct TuneOptions {
    std::string scene;
    int processes = 0;
    int views = 4;
    std::string out;
};

struct Measurement {
    std::array<int, 3> blocks;
    std::array<int, 2> tiles;
    std::vector<double> frameMs;
    double meanMs = 0;
    double meanSamples = 0;
};

struct TuneReport {
    TunedParameters chosen;
    ProcessSplit split;
    double volumeN = 0, screenN = 0;
    std::vector<Measurement> vSearch, sSearch;
    double seconds = 0;
};

std::string gridText(const std::array<int, 3>& v) {
    return std::to_string(v[0]) + "x" + std::to_string(v[1]) + "x" + std::to_string(v[2]);
}
std::string gridText(const std::array<int, 2>& s) { return std::to_string(s[0]) + "x" + std::to_string(s[1]); }

// One candidate on a fresh local cluster: a warm-up frame (connections, page faults), then `frames`
// timed frames over the scene's views in turn.
Measurement measureFrames(const Scene& scene, const ProcessSplit& split, const std::array<int, 3>& blocks,
                          const std::array<int, 2>& tiles, int frames) {
    LocalCluster cluster(split.renderers, split.compositors, "warn", std::chrono::seconds(300));
    const ClusterEndpoints endpoints = cluster.endpoints();
    service::Logger log("ertvr-tune", service::LogLevel::Warn);
    DistributedOptions options;
    options.blocks = blocks;
    options.tiles = tiles;
    options.ert = proto::ErtMode::Global;

    Measurement m{blocks, tiles, {}, 0, 0};
    DistributedRenderer pipeline(scene, endpoints, options, log);
    pipeline.render(0);
    const int viewCount = static_cast<int>(scene.camera.views.size());
    double samples = 0;
    for (int i = 0; i < frames; ++i) {
        const DistributedFrame f = pipeline.render(i % viewCount);
        m.frameMs.push_back(f.wallMs);
        samples += static_cast<double>(f.samples);
    }
    m.meanMs = std::accumulate(m.frameMs.begin(), m.frameMs.end(), 0.0) / frames;
    m.meanSamples = samples / frames;
    return m;
}

void printMeasurement(const Measurement& m) {
    const long long v = 1LL * m.blocks[0] * m.blocks[1] * m.blocks[2], s = 1LL * m.tiles[0] * m.tiles[1];
    std::printf("  v %-9s (%4lld)  s %-6s (%4lld)  %9.1f ms  N = %.3g\n", gridText(m.blocks).c_str(), v,
                gridText(m.tiles).c_str(), s, m.meanMs, m.meanSamples);
    std::fflush(stdout);
}

// Measures candidates in order and stops at the first that is not faster than the one before;
// returns the index of the chosen one (the stop rule over what was measured).
template <class Grid>
std::size_t searchFalling(const std::vector<Grid>& candidates, const std::function<Measurement(const Grid&)>& measure,
                          std::vector<Measurement>& out, bool verbose) {
    std::vector<std::pair<int, double>> times;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        out.push_back(measure(candidates[i]));
        if (verbose) printMeasurement(out.back());
        times.emplace_back(static_cast<int>(i), out.back().meanMs);
        if (stopWhenNoLongerFalling(times, kTolerance) != static_cast<int>(i)) break;
    }
    return static_cast<std::size_t>(stopWhenNoLongerFalling(times, kTolerance));
}

TuneReport runTune(const Scene& scene, int processes, int views, bool verbose) {
    if (views < 1) throw std::invalid_argument("--views: expected at least 1");
    const auto start = std::chrono::steady_clock::now();
    TuneReport report;
    const VolumeHeader header = describeVolume(scene.volume);
    const double voxels = static_cast<double>(header.dims[0]) * header.dims[1] * header.dims[2];
    const double pixels = static_cast<double>(scene.image.width) * scene.image.height;
    report.volumeN = std::cbrt(voxels);
    report.screenN = std::sqrt(pixels);

    // Checked before the costs are measured, so a bad --processes fails at once.
    splitProcesses(processes, {1, 1}, report.volumeN, report.screenN);
    const GuidelineCosts costs = measureCosts();
    report.split = splitProcesses(processes, costs, report.volumeN, report.screenN);
    const ProcessSplit& split = report.split;
    if (verbose) {
        std::printf("w1 = %.2f ns per sample (ray-casting kernel, 1 thread)\n", costs.w1 * 1e9);
        std::printf("w2 = %.2f ns per pixel (TileCompositor::accept)\n", costs.w2 * 1e9);
        std::printf("r/c = (w1 + w2)/w2 * n^3/n^2 = %.2f * %.0f voxels / %.0f pixels = %.1f  ->  r = %d, c = %d\n",
                    (costs.w1 + costs.w2) / costs.w2, voxels, pixels, split.ratio, split.renderers, split.compositors);
        std::fflush(stdout);
    }

    const CellGeometry cells(header.dims, scene.render.macrocellSize);
    const auto vCandidates = blockCandidates(split.renderers, cells.cells(), kMaxCandidates);
    const auto sCandidates = tileCandidates(split.compositors, {scene.image.width, scene.image.height}, kMaxCandidates);
    const std::array<int, 2> searchTiles =
        kSearchTiles[0] * kSearchTiles[1] >= split.compositors ? kSearchTiles : sCandidates.front();

    if (verbose) std::printf("v from r = %d (tiles fixed at %s), %d frame(s) each:\n", split.renderers, gridText(searchTiles).c_str(), views);
    const std::function<Measurement(const std::array<int, 3>&)> withBlocks = [&](const std::array<int, 3>& v) {
        return measureFrames(scene, split, v, searchTiles, views);
    };
    const std::array<int, 3> blocks = vCandidates[searchFalling(vCandidates, withBlocks, report.vSearch, verbose)];

    if (verbose) std::printf("s from c = %d (blocks %s):\n", split.compositors, gridText(blocks).c_str());
    const std::function<Measurement(const std::array<int, 2>&)> withTiles = [&](const std::array<int, 2>& s) {
        return measureFrames(scene, split, blocks, s, views);
    };
    const std::array<int, 2> tiles = sCandidates[searchFalling(sCandidates, withTiles, report.sSearch, verbose)];

    report.chosen = {split.renderers, split.compositors, blocks, tiles, costs};
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
}

nlohmann::json searchJson(const std::vector<Measurement>& measured) {
    nlohmann::json out = nlohmann::json::array();
    for (const Measurement& m : measured)
        out.push_back({{"blocks", m.blocks}, {"tiles", m.tiles}, {"mean_wall_ms", m.meanMs}, {"frame_wall_ms", m.frameMs},
                       {"mean_samples", m.meanSamples}});
    return out;
}

void printTable(const char* title, const std::vector<Measurement>& measured, bool chosenIsBlocks,
                const TunedParameters& chosen) {
    std::printf("%s\n  %-9s %-6s %10s %12s\n", title, "v", "s", "mean ms", "N");
    for (const Measurement& m : measured) {
        const bool isChosen = chosenIsBlocks ? m.blocks == chosen.blocks : m.tiles == chosen.tiles;
        std::printf("%s %-9s %-6s %10.1f %12.4g\n", isChosen ? "*" : " ", gridText(m.blocks).c_str(),
                    gridText(m.tiles).c_str(), m.meanMs, m.meanSamples);
    }
}

void run(const TuneOptions& o) {
    const Scene scene = loadScene(o.scene);
    const TuneReport report = runTune(scene, o.processes, o.views, true);
    const TunedParameters& t = report.chosen;
    std::printf("\n");
    printTable("v search:", report.vSearch, true, t);
    printTable("s search:", report.sSearch, false, t);
    std::printf("chosen for p = %d: r = %d, c = %d, v = %s, s = %s  (%.0f s)\n", o.processes, t.renderers,
                t.compositors, gridText(t.blocks).c_str(), gridText(t.tiles).c_str(), report.seconds);

    const std::filesystem::path out = o.out.empty()
                                          ? std::filesystem::path("out") / ("tune-" + scene.source.stem().string() + ".json")
                                          : std::filesystem::path(o.out);
    nlohmann::json json{
        {"scene_file", scene.source.string()},
        {"processes", o.processes},
        {"views", o.views},
        {"date", utcNow()},
        {"machine", machineJson()},
        {"costs", {{"w1_seconds_per_sample", t.costs.w1}, {"w2_seconds_per_pixel", t.costs.w2}}},
        {"guideline",
         {{"volume_n", report.volumeN}, {"screen_n", report.screenN}, {"ratio", report.split.ratio},
          {"renderers", t.renderers}, {"compositors", t.compositors}}},
        {"tolerance", kTolerance},
        {"max_candidates", kMaxCandidates},
        {"v_search", searchJson(report.vSearch)},
        {"s_search", searchJson(report.sSearch)},
        {"chosen", {{"renderers", t.renderers}, {"compositors", t.compositors}, {"blocks", t.blocks}, {"tiles", t.tiles}}},
        {"duration_seconds", report.seconds}};
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    writeJsonFile(out, json);
    std::printf("-> %s\n", out.string().c_str());
}

}  // namespace

TunedParameters tuneParameters(const Scene& scene, int processes, int views, bool verbose) {
    return runTune(scene, processes, views, verbose).chosen;
}

void addTuneCommand(CLI::App& app) {
    auto options = std::make_shared<TuneOptions>();
    CLI::App* cmd = app.add_subcommand(
        "tune", "Choose r, c, v and s for a scene by the paper's guideline, timing distributed frames here");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--processes", options->processes, "Processes p = r + c to split (at least 2)")->required();
    cmd->add_option("--views", options->views,
                    "Frames timed per candidate, over the scene's views in turn (default 4)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--out", options->out, "Results file (JSON). Default out/tune-<scene name>.json");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
