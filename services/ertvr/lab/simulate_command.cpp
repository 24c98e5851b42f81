// `ertvr simulate`: p logical processes of the real renderer and compositor code in this one process,
// on a discrete-event clock (services/simulation/). The ray casting is real, so N and the image are
// the real ones; time is charged by a cost model fitted here (or given with --cost) and a network
// model (--network). Writes the image, and a stats file with the real run's fields plus the
// simulation's: predicted frame time, per-process busy and idle time, compositor queues, traffic.
#include "strategy_names.hpp"
#include "cli_checks.hpp"
#include "frame_options_cli.hpp"
#include "lab_commands.hpp"

#include "guideline.hpp"
#include "image_file.hpp"
#include "machine_info.hpp"
#include "render_stats.hpp"
#include "sequential_renderer.hpp"
#include "simulation_run.hpp"
#include "transport.hpp"
#include "volume_source.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace ertvr::cli {
namespace {

struct SimulateOptions {
    std::string scene, out, stats;
    int processes = 0, renderers = 0, compositors = 0;
    std::string blocks, tiles;  // tiles empty: 16x16, raised by readyScheduleTiles for the ready schedule
    std::string network = "10,2";
    proto::FrameOptions frame;
    int views = 1, cores = 0, threads = 1, marginVoxels = 16;
    int dealerHighWaterMark = service::kDealerHighWaterMark;
    std::string cost;
    bool noReference = false;
};

// The simulation of the options: method, modes, network, the cost model (given, or calibrated here:
// `calibration` says how) and the processes and grids.
SimulationConfig configure(const SimulateOptions& o, const Scene& scene, nlohmann::json& calibration) {
    SimulationConfig config;
    config.frame = o.frame;
    if (config.frame.method != proto::Method::Cyclic) config.frame.ert = proto::ErtMode::Local;  // SRC's own ERT is local
    config.network = sim::NetworkModel::parse(o.network, "--network");
    config.cores = o.cores;
    config.threads = o.threads;
    config.marginVoxels = o.marginVoxels;
    config.dealerHighWaterMark = o.dealerHighWaterMark;
    config.tiles = parseDimsPair(o.tiles.empty() ? "16x16" : o.tiles, "--tiles");

    const VolumeHeader header = describeVolume(scene.volume);
    if (!o.cost.empty()) {
        config.costs = sim::CostModel::parse(o.cost, "--cost");
        calibration = {{"given", true}};
    } else {
        std::printf("calibrating the cost model on this machine (timing each block of 4x4x4 at view 0, and ZeroMQ messages)...\n");
        const sim::Calibration c = sim::calibrate(scene, cyclicBlockGrid(8, CellGeometry(header.dims, scene.render.macrocellSize).cells()));
        config.costs = c.model;
        config.costs.messageNs = sim::calibrateMessageNs();
        std::printf("fit over %d block renders: total %+.1f %%, time-weighted RMS %.1f %%\n", c.blockRenders,
                    100 * c.fitErrorTotal, 100 * c.fitErrorWeighted);
        calibration = {{"given", false}, {"block_renders", c.blockRenders}, {"fit_error_total", c.fitErrorTotal}, {"fit_error_weighted", c.fitErrorWeighted},
                       {"measured_ms", c.measuredMs}};
    }
    std::printf("cost model: %s\n", config.costs.describe().c_str());
    std::printf("network: %s%s\n", config.network.describe().c_str(),
                o.cores > 0 ? (", processes share " + std::to_string(o.cores) + " cores").c_str() : "");

    if (o.processes > 0) chooseProcesses(scene, o.processes, config);
    if (o.renderers > 0) config.renderers = o.renderers;
    if (o.compositors > 0) config.compositors = config.frame.method == proto::Method::Cyclic ? o.compositors : 0;
    if (config.frame.method == proto::Method::Cyclic && o.processes == 0 && o.compositors == 0) config.compositors = 1;
    if (!o.blocks.empty()) config.blocks = parseDims(o.blocks, "--blocks");
    else if (o.processes == 0)
        config.blocks = cyclicBlockGrid(config.renderers, CellGeometry(header.dims, scene.render.macrocellSize).cells());
    if (o.tiles.empty()) raiseReadyScheduleTiles(scene, config);
    if (config.frame.method == proto::Method::Cyclic) {
        const long long v = 1LL * config.blocks[0] * config.blocks[1] * config.blocks[2];
        if (v < config.renderers)
            throw std::invalid_argument("--blocks: " + std::to_string(v) + " blocks for " +
                                        std::to_string(config.renderers) + " renderers; need v >= r");
    }
    return config;
}

void run(const SimulateOptions& o) {
    if (o.processes == 0 && o.renderers == 0) throw std::invalid_argument("--processes or --renderers: how many processes to simulate");
    const Scene scene = loadScene(o.scene);
    nlohmann::json calibration;
    const SimulationConfig config = configure(o, scene, calibration);

    const int viewCount = std::min<int>(o.views, static_cast<int>(scene.camera.views.size()));
    std::vector<int> views;
    for (int v = 0; v < viewCount; ++v) views.push_back(v);
    std::printf("simulating %d renderers and %d compositors (%s), blocks %dx%dx%d, tiles %dx%d, %d view(s)\n",
                config.renderers, config.compositors, std::string(proto::nameOf(o.frame.method)).c_str(), config.blocks[0], config.blocks[1],
                config.blocks[2], config.tiles[0], config.tiles[1], viewCount);
    double simSeconds = 0;
    const std::vector<SimulatedFrame> frames = simulateViews(scene, config, views, &simSeconds);

    // The sequential reference of each view: N_s and the image the simulated one must equal.
    Scene reference = scene;
    if (config.frame.ert == proto::ErtMode::None) reference.render.ertThreshold = 1.0;
    std::unique_ptr<SequentialRenderer> sequential;
    if (!o.noReference) sequential = std::make_unique<SequentialRenderer>(reference, loadVolume(reference.volume), defaultThreads());

    const std::filesystem::path out = o.out.empty() ? std::filesystem::path("out") / (scene.source.stem().string() + "-sim.png")
                                                    : std::filesystem::path(o.out);
    const std::filesystem::path statsPath =
        o.stats.empty() ? out.parent_path() / (out.stem().string() + ".stats.json") : std::filesystem::path(o.stats);
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    nlohmann::json stats{{"ertvr_stats_version", kStatsVersion},
                         {"scene_file", scene.source.string()},
                         {"machine", machineJson()},
                         {"date", today()},
                         {"simulation",
                          {{"network", {{"latency_us", config.network.latencyUs}, {"bandwidth_gbps", config.network.bandwidthGBps}}},
                           {"cost_model", {{"sample_ns", config.costs.sampleNs}, {"ray_ns", config.costs.rayNs},
                                           {"pixel_ns", config.costs.pixelNs},
                                           {"message_ns", config.costs.messageNs}}},
                           {"calibration", calibration},
                           {"cores", config.cores},
                           {"method", proto::nameOf(o.frame.method)},
                           {"schedule", proto::nameOf(o.frame.schedule)},
                           {"renderers", config.renderers},
                           {"compositors", config.compositors},
                           {"blocks", config.blocks},
                           {"tiles", config.tiles},
                           {"simulation_seconds", simSeconds}}},
                         {"frames", nlohmann::json::array()}};
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const SimulatedFrame& f = frames[i];
        nlohmann::json frame = launcher::toJson(f.frame.report);
        frame["simulation"] = f.simulation;
        std::printf("view %d: predicted frame %.2f ms, N %.3fM", views[i], f.frame.wallMs, f.frame.samples / 1e6);
        if (sequential) {
            const FrameResult s = sequential->render(views[i]);
            const double ratio = static_cast<double>(f.frame.samples) / static_cast<double>(std::max<std::uint64_t>(1, s.counters.samples));
            const double diff = maxDifference(f.frame.image, s.image);
            frame["samples_sequential"] = s.counters.samples;
            frame["n_over_ns"] = ratio;
            frame["max_abs_diff_sequential"] = diff;
            std::printf(", N/N_s %.4f, max difference to sequential %.2g", ratio, diff);
        }
        const auto pairQueue = f.simulation["peer_queue_max"].get<std::size_t>();
        std::printf(", renderer busy %.2f ms mean / %.2f max, compositor share %.3f, %llu messages, at most %zu queued "
                    "between one pair\n",
                    f.simulation["renderer_busy_ms_mean"].get<double>(), f.simulation["renderer_busy_ms_max"].get<double>(),
                    f.simulation["compositor_share"].get<double>(),
                    static_cast<unsigned long long>(f.simulation["messages"].get<std::uint64_t>()), pairQueue);
        if (const auto waits = f.simulation["hwm_waits"].get<std::uint64_t>(); waits > 0)
            std::printf("  %llu DEALER sends (renderer, launcher) waited at the high-water mark (%d) for their peer "
                        "to read; a ROUTER (compositor, renderer replying) queues on past it; nothing is dropped\n",
                        static_cast<unsigned long long>(waits), o.dealerHighWaterMark);
        stats["frames"].push_back(frame);
    }
    writeImage(frames.front().frame.image, out, scene.image.background);
    writeJsonFile(statsPath, stats);
    std::printf("image -> %s, stats -> %s (simulation took %.1f s)\n", out.string().c_str(), statsPath.string().c_str(),
                simSeconds);
}

}  // namespace

void addSimulateCommand(CLI::App& app) {
    auto options = std::make_shared<SimulateOptions>();
    CLI::App* cmd = app.add_subcommand(
        "simulate", "Runs p renderers and compositors (the real code) in this process on a discrete-event clock: "
                    "real N and image, predicted frame time under a network model");
    cmd->add_option("scene", options->scene, "Scene file (JSON)")->required();
    cmd->add_option("--processes", options->processes,
                    "p: for src and srclb p renderers; for cyclic split into r + c by the guideline with the model's costs")
        ->check(service::integerAtLeast(2));
    cmd->add_option("--renderers", options->renderers, "r (overrides the split)")->check(service::integerAtLeast(1));
    cmd->add_option("--compositors", options->compositors, "c (overrides the split)")->check(service::integerAtLeast(1));
    cmd->add_option("--blocks", options->blocks, "Volume blocks VXxVYxVZ (default: the smallest cube with 8 per renderer)");
    cmd->add_option("--tiles", options->tiles, "Screen tiles SXxSY (default 16x16, doubled until s >= c; for the ready schedule raised to 3.5 per block per axis, tiles of at least 8 pixels)");
    cmd->add_option("--network", options->network,
                    "LATENCY_US,BANDWIDTH_GBPS of every link (default 10,2: the paper's Myrinet class; 2,12.5 is 100 Gb/s)");
    addNameOption(*cmd, "--method", options->frame.method, "cyclic (default, the paper's), src or srclb");
    addFrameOptions(*cmd, options->frame, FrameOptionSet::ModesAndKnobs);
    cmd->add_option("--margin", options->marginVoxels, "srclb: the marginal region in voxels (default 16)");
    cmd->add_option("--views", options->views, "Simulate the first K views (default 1)")->check(service::integerAtLeast(1));
    cmd->add_option("--cost", options->cost,
                    "SAMPLE_NS,RAY_NS,PIXEL_NS[,MESSAGE_NS]: the cost model, instead of calibrating it here (a given model "
                    "makes the run repeatable; MESSAGE_NS, the CPU of a message at each end, defaults to 0)");
    cmd->add_option("--cores", options->cores,
                    "The processes share this many cores (default 0: one each), to compare with a run on this machine")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--threads", options->threads,
                    "Threads each simulated renderer's ray casting uses here (speed only; default 1)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--dealer-hwm", options->dealerHighWaterMark,
                    "Messages a DEALER may have unread at its peer before its send waits, as ZeroMQ's (default " +
                        std::to_string(service::kDealerHighWaterMark) + ", the real transport's; 0: no limit)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--out", options->out, "Image of the first view (.png or .exr; default out/<scene>-sim.png)");
    cmd->add_option("--stats", options->stats, "Stats file (default <out stem>.stats.json)");
    cmd->add_flag("--no-reference", options->noReference, "Skip the sequential reference (no N/N_s, no image check)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
