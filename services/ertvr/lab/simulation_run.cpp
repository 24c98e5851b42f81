#include "simulation_run.hpp"

#include "guideline.hpp"
#include "macrocell_grid.hpp"
#include "simulated_cluster.hpp"
#include "volume_source.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace ertvr::cli {

void chooseProcesses(const Scene& scene, int p, SimulationConfig& config) {
    const VolumeHeader header = describeVolume(scene.volume);
    // The model's costs stand for w1 and w2 (w2 at least 1e-3 ns: a free compositor would take no processes).
    const GuidelineCosts costs{config.costs.sampleNs * 1e-9, std::max(config.costs.pixelNs, 1e-3) * 1e-9};
    const ProcessPlan plan = planProcesses({p, config.frame.method == proto::Method::Cyclic, costs, header.dims,
                                            scene.render.macrocellSize, {scene.image.width, scene.image.height},
                                            config.blocks, config.tiles},
                                           GridRule::Cyclic);
    config.renderers = plan.split.renderers;
    config.compositors = plan.split.compositors;
    config.blocks = plan.blocks;
    config.tiles = plan.tiles;
}

void raiseReadyScheduleTiles(const Scene& scene, SimulationConfig& config) {
    const proto::FrameOptions& f = config.frame;
    if (f.method == proto::Method::Cyclic && f.ert == proto::ErtMode::Global && f.schedule == proto::Schedule::Ready)
        config.tiles = readyScheduleTiles(config.tiles, config.blocks, {scene.image.width, scene.image.height});
}

namespace {

nlohmann::json nodeJson(const std::string& role, int rank, const sim::NodeStats& now, const sim::NodeStats& before,
                        double frameMs) {
    const double busy = now.busyMs - before.busyMs;
    return {{"role", role},
            {"rank", rank},
            {"busy_ms", busy},
            {"idle_ms", std::max(0.0, frameMs - busy)},
            {"contention_ms", now.contentionMs - before.contentionMs},
            {"messages_in", now.messagesIn - before.messagesIn},
            {"bytes_in", now.bytesIn - before.bytesIn},
            {"messages_out", now.messagesOut - before.messagesOut},
            {"bytes_out", now.bytesOut - before.bytesOut},
            {"queue_max", now.queueMax},
            {"queue_mean", now.queueMean},
            {"peer_queue_max", now.peerQueueMax},
            {"hwm_waits", now.hwmWaits - before.hwmWaits},
            {"hwm_wait_ms", now.hwmWaitMs - before.hwmWaitMs}};
}

}  // namespace

std::vector<SimulatedFrame> simulateViews(const Scene& scene, const SimulationConfig& config, const std::vector<int>& views,
                                          double* simSeconds) {
    const auto start = std::chrono::steady_clock::now();
    sim::VirtualNetwork network(config.network, config.costs, config.cores,
                                static_cast<std::size_t>(std::max(0, config.dealerHighWaterMark)));
    sim::SimulatedCluster cluster(network, config.renderers, config.compositors, service::LogLevel::Warn);
    service::Logger log("ertvr-simulate", service::LogLevel::Warn);
    launcher::Options d;
    d.frame = config.frame;
    d.blocks = config.blocks;
    d.tiles = config.tiles;
    d.marginVoxels = config.marginVoxels;
    d.serviceThreads = config.threads;
    const launcher::ClusterEndpoints endpoints = launcher::simulatedEndpoints(cluster);

    std::vector<SimulatedFrame> frames;
    {
        launcher::Launcher pipeline(scene, endpoints, d, log, cluster.launcherTransport());
        const auto snapshot = [&] {
            std::vector<sim::NodeStats> s;
            for (int i = 0; i < network.nodeCount(); ++i) s.push_back(network.stats(i));
            return s;
        };
        for (int view : views) {
            network.resetQueueStats();
            const std::vector<sim::NodeStats> before = snapshot();
            SimulatedFrame f;
            f.frame = pipeline.render(view);
            const std::vector<sim::NodeStats> after = snapshot();
            const double frameMs = f.frame.wallMs;
            nlohmann::json processes = nlohmann::json::array();
            double rendererBusy = 0, rendererBusyMax = 0, compositorBusy = 0, compositorBusyMax = 0;
            std::uint64_t messages = 0, bytes = 0;
            // The launcher's own waits (shipping blocks, starting frames) count with the services'.
            std::uint64_t hwmWaits = after[0].hwmWaits - before[0].hwmWaits;
            std::size_t queueMax = 0, peerQueueMax = after[0].peerQueueMax;
            double queueMeanMax = 0;
            const auto add = [&](const std::string& role, int rank, int node) {
                const std::size_t i = static_cast<std::size_t>(node);
                nlohmann::json e = nodeJson(role, rank, after[i], before[i], frameMs);
                const double busy = e["busy_ms"].get<double>();
                peerQueueMax = std::max(peerQueueMax, after[i].peerQueueMax);
                hwmWaits += e["hwm_waits"].get<std::uint64_t>();
                if (role == "renderer") {
                    rendererBusy += busy;
                    rendererBusyMax = std::max(rendererBusyMax, busy);
                } else {
                    compositorBusy += busy;
                    compositorBusyMax = std::max(compositorBusyMax, busy);
                    queueMax = std::max(queueMax, after[i].queueMax);
                    queueMeanMax = std::max(queueMeanMax, after[i].queueMean);
                }
                messages += e["messages_out"].get<std::uint64_t>();
                bytes += e["bytes_out"].get<std::uint64_t>();
                processes.push_back(std::move(e));
            };
            for (int r = 0; r < config.renderers; ++r) add("renderer", r, cluster.rendererNode(r));
            for (int c = 0; c < config.compositors; ++c) add("compositor", c, cluster.compositorNode(c));
            const sim::NodeStats& l0 = before[0];
            const sim::NodeStats& l1 = after[0];
            messages += l1.messagesOut - l0.messagesOut;
            bytes += l1.bytesOut - l0.bytesOut;
            const double rendererMean = config.renderers > 0 ? rendererBusy / config.renderers : 0;
            f.simulation = {{"predicted_frame_ms", frameMs},
                            {"renderer_busy_ms_mean", rendererMean},
                            {"renderer_busy_ms_max", rendererBusyMax},
                            {"load_imbalance", rendererMean > 0 ? rendererBusyMax / rendererMean : 1.0},
                            {"compositor_busy_ms_max", compositorBusyMax},
                            {"compositor_share", rendererBusy + compositorBusy > 0
                                                     ? compositorBusy / (rendererBusy + compositorBusy) : 0.0},
                            {"compositor_queue_max", queueMax},
                            {"compositor_queue_mean_max", queueMeanMax},
                            {"peer_queue_max", peerQueueMax},
                            {"hwm_waits", hwmWaits},
                            {"messages", messages},
                            {"bytes", bytes},
                            {"processes", processes}};
            frames.push_back(std::move(f));
        }
    }  // the launcher shuts the services down
    cluster.finish();
    if (!cluster.failures().empty()) throw std::runtime_error("simulated service failed: " + cluster.failures().front());
    if (simSeconds) *simSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return frames;
}

}  // namespace ertvr::cli
