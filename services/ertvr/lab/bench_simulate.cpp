#include "bench_simulate.hpp"

#include "bench_datasets.hpp"
#include "lab_commands.hpp"
#include "guideline.hpp"
#include "run.hpp"
#include "machine_info.hpp"
#include "render_stats.hpp"
#include "sequential_renderer.hpp"
#include "simulation_run.hpp"
#include "volume_source.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

namespace ertvr::cli {
namespace {

struct Network {
    std::string name;
    sim::NetworkModel model;
};

// ZeroMQ over TCP between processes of one host, encoding included: an assumption (30 us, 3 GB/s),
// which the calibration's error includes.
constexpr sim::NetworkModel kLoopback{30, 3};

// The memory the simulated SRC renderers' whole-frame buffers may take together.
constexpr double kSrcFrameBudget = 6.0 * 1073741824.0;

struct MethodChoice {
    std::string name;
    proto::Method method;
    proto::ErtMode ert;
    proto::Schedule schedule;
};

const std::vector<MethodChoice> kMethods{
    {"src", proto::Method::Src, proto::ErtMode::Local, proto::Schedule::Paper},
    {"cyclic-paper", proto::Method::Cyclic, proto::ErtMode::Global, proto::Schedule::Paper},
    {"cyclic-ready", proto::Method::Cyclic, proto::ErtMode::Global, proto::Schedule::Ready},
};

// The paper's Table 2: r, and v and s per axis, by p, for its data sets. Our data sets stand in for
// them (ct-head for D1, big-head for D4, ...), so the block-cyclic runs use the paper's own choices.
struct PaperParameters {
    int p, renderers, blocksPerAxis, tilesPerAxis;
};
const std::map<std::string, std::vector<PaperParameters>> kPaperTable2{
    {"D1", {{4, 3, 2, 23}, {8, 7, 2, 22}, {16, 14, 4, 24}, {32, 27, 7, 22}, {64, 55, 8, 18}, {128, 109, 8, 14}}},
    {"D2", {{4, 3, 3, 24}, {8, 7, 8, 24}, {16, 15, 8, 23}, {32, 29, 10, 20}, {64, 59, 9, 16}, {128, 111, 12, 11}}},
    {"D3", {{4, 3, 6, 24}, {8, 7, 6, 18}, {16, 14, 6, 19}, {32, 27, 8, 16}, {64, 50, 8, 10}, {128, 106, 8, 14}}},
    {"D4", {{8, 7, 4, 24}, {16, 15, 5, 23}, {32, 27, 7, 23}, {64, 55, 8, 24}, {128, 109, 11, 20}}},
};

// The block-cyclic parameters of `paper` (a Table 2 column) at p: the paper's row; beyond its largest
// p the same share of renderers, v from cyclicBlockGrid and the largest p's s (raised until s >= c);
// false below its smallest p (the guideline decides there).
bool paperParameters(const std::string& paper, int p, std::array<int, 3> cells, SimulationConfig& config) {
    const auto column = kPaperTable2.find(paper);
    if (column == kPaperTable2.end() || p < column->second.front().p) return false;
    const PaperParameters* row = &column->second.back();
    for (const PaperParameters& r : column->second)
        if (r.p == p) row = &r;
    if (row->p != p && p < row->p) return false;  // a p between the paper's rows
    SimulationConfig c = config;
    if (row->p == p) {
        c.renderers = row->renderers;
        c.blocks = {std::min(row->blocksPerAxis, cells[0]), std::min(row->blocksPerAxis, cells[1]),
                    std::min(row->blocksPerAxis, cells[2])};
    } else {
        c.renderers = static_cast<int>(std::lround(1.0 * p * row->renderers / row->p));
        c.blocks = cyclicBlockGrid(c.renderers, cells);
    }
    c.compositors = p - c.renderers;
    c.tiles = tilesForCompositors({row->tilesPerAxis, row->tilesPerAxis}, c.compositors);
    if (1LL * c.blocks[0] * c.blocks[1] * c.blocks[2] < c.renderers) return false;
    config = c;
    return true;
}

std::string grid3(const std::array<int, 3>& v) {
    return std::to_string(v[0]) + "x" + std::to_string(v[1]) + "x" + std::to_string(v[2]);
}
std::string grid2(const std::array<int, 2>& s) { return std::to_string(s[0]) + "x" + std::to_string(s[1]); }

// Real runs of the block-cyclic method (ready schedule) at p = 2, 3, 4 here, against the simulation
// of the same configuration with the processes sharing this machine's cores.
void calibrateAgainstRealRuns(const std::string& name, const Scene& scene, const SimulationConfig& base,
                              const std::vector<int>& views, std::ofstream& csv) {
    service::Logger log("ertvr-bench", service::LogLevel::Warn);
    const VolumeHeader header = describeVolume(scene.volume);
    const auto cells = CellGeometry(header.dims, scene.render.macrocellSize).cells();
    for (int p : {2, 3, 4}) {
        SimulationConfig config = base;
        config.frame.method = proto::Method::Cyclic;
        config.frame.ert = proto::ErtMode::Global;
        config.frame.schedule = proto::Schedule::Ready;
        config.renderers = p - 1;
        config.compositors = 1;
        config.blocks = cyclicBlockGrid(config.renderers, cells);
        config.network = kLoopback;
        config.cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        config.threads = 1;
        const std::vector<SimulatedFrame> simulated = simulateViews(scene, config, views);

        launcher::Options d;
        d.blocks = config.blocks;
        d.tiles = config.tiles;
        d.frame = config.frame;
        launcher::Run real(scene, launcher::LocalServices{config.renderers, config.compositors}, d, log);
        (void)real->render(views.front());  // warm-up: page cache, first-touch allocations
        for (std::size_t i = 0; i < views.size(); ++i) {
            const launcher::Frame f = real->render(views[i]);
            double cpu = 0;
            for (const proto::RendererFinish& r : f.report.renderers) cpu = std::max(cpu, r.cpuMs);
            const SimulatedFrame& s = simulated[i];
            csv << name << ',' << p << ',' << config.renderers << ',' << config.compositors << ',' << views[i] << ','
                << f.wallMs << ',' << cpu << ',' << s.frame.wallMs << ',' << s.simulation["renderer_busy_ms_max"].get<double>()
                << ',' << f.samples << ',' << s.frame.samples << '\n';
            std::printf("  calibration p %d view %d: real %.1f ms (renderer CPU %.1f ms), simulated %.1f ms (busy %.1f ms); N %llu / %llu\n",
                        p, views[i], f.wallMs, cpu, s.frame.wallMs, s.simulation["renderer_busy_ms_max"].get<double>(),
                        static_cast<unsigned long long>(f.samples), static_cast<unsigned long long>(s.frame.samples));
        }
        csv.flush();
    }
}

}  // namespace

// One simulated configuration of a data set, for its rows of simulate.csv.
struct SimulatedRow {
    const std::string& name;
    const std::string& paper;
    const Network& network;
    int p;
    const MethodChoice& method;
    const SimulationConfig& config;
    double seconds;  // the simulation's real time over all views
};

// Writes a row of simulate.csv per view; returns the mean predicted frame time and the mean N/N_s.
std::pair<double, double> writeRows(std::ofstream& csv, const SimulatedRow& row, const std::vector<int>& views,
                                    const std::vector<SimulatedFrame>& frames, const std::vector<FrameResult>& reference) {
    double predicted = 0, ratio = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const SimulatedFrame& f = frames[i];
        const FrameResult& s = reference[i];
        const double nn = static_cast<double>(f.frame.samples) / static_cast<double>(std::max<std::uint64_t>(1, s.counters.samples));
        predicted += f.frame.wallMs / static_cast<double>(frames.size());
        ratio += nn / static_cast<double>(frames.size());
        const nlohmann::json& sim = f.simulation;
        const bool cyclic = row.method.method == proto::Method::Cyclic;
        csv << row.name << ',' << row.paper << ',' << row.network.name << ',' << row.network.model.latencyUs << ','
            << row.network.model.bandwidthGBps << ',' << row.p << ',' << row.method.name << ',' << row.config.renderers << ','
            << row.config.compositors << ',' << (cyclic ? grid3(row.config.blocks) : "-") << ','
            << (cyclic ? grid2(row.config.tiles) : "-") << ',' << views[i] << ',' << f.frame.wallMs << ','
            << f.frame.samples << ',' << s.counters.samples << ',' << nn << ','
            << maxDifference(f.frame.image, s.image) << ',' << sim["renderer_busy_ms_mean"].get<double>() << ','
            << sim["renderer_busy_ms_max"].get<double>() << ',' << sim["load_imbalance"].get<double>() << ','
            << sim["compositor_busy_ms_max"].get<double>() << ',' << sim["compositor_share"].get<double>() << ','
            << sim["compositor_queue_max"].get<std::size_t>() << ',' << sim["messages"].get<std::uint64_t>() << ','
            << sim["bytes"].get<std::uint64_t>() << ',' << f.frame.report.blocksStale()
            << ',' << row.seconds / static_cast<double>(frames.size()) << '\n';
    }
    return {predicted, ratio};
}

// A data set's base configuration: the cost model calibrated on this machine (block renders at
// view 0, ZeroMQ messages over loopback), also recorded in meta["cost_models"].
SimulationConfig calibratedBase(const std::string& name, const Scene& scene, const std::array<int, 3>& cells, nlohmann::json& meta) {
    SimulationConfig base;
    std::printf("%s: calibrating the cost model (block renders at view 0)...\n", name.c_str());
    const sim::Calibration fitted = sim::calibrate(scene, cyclicBlockGrid(8, cells));
    base.costs = fitted.model;
    base.costs.messageNs = sim::calibrateMessageNs();
    std::printf("%s: %s (fit over %d block renders: total %+.1f %%, time-weighted RMS %.1f %%)\n", name.c_str(),
                base.costs.describe().c_str(), fitted.blockRenders, 100 * fitted.fitErrorTotal,
                100 * fitted.fitErrorWeighted);
    meta["cost_models"][name] = {{"sample_ns", base.costs.sampleNs}, {"ray_ns", base.costs.rayNs},
                                 {"pixel_ns", base.costs.pixelNs}, {"message_ns", base.costs.messageNs},
                                 {"fit_error_total", fitted.fitErrorTotal},
                                 {"fit_error_weighted", fitted.fitErrorWeighted},
                                 {"block_renders", fitted.blockRenders}};
    return base;
}

void runSimulatedBench(const SimulatedBenchOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::string> names = o.datasets;
    if (names.empty()) names = o.quick ? std::vector<std::string>{"ct-head"} : std::vector<std::string>{"ct-head", "big-head"};
    if (o.quick && o.datasets.empty()) {
        // A fresh clone has no data sets until deploy/fetch-datasets.sh runs: the embedded hydrogen
        // atom (the paper's D3) stands in.
        const Scene head = loadScene(findDataset("ct-head", "--datasets").scene);
        if (head.volume.file && !std::filesystem::exists(*head.volume.file)) {
            std::printf("ct-head: %s is missing (deploy/fetch-datasets.sh fetches it); simulating hydrogen-256 instead\n",
                        head.volume.file->string().c_str());
            names = {"hydrogen-256"};
        }
    }
    const int viewCount = o.views > 0 ? o.views : (o.quick ? 1 : 4);
    const std::filesystem::path out = !o.outDir.empty() ? std::filesystem::path(o.outDir)
                                      : std::filesystem::path("bench/results") / today() / (o.quick ? "simulate-quick" : "simulate");
    std::filesystem::create_directories(out);
    const std::vector<Network> networks{{"myrinet", sim::kMyrinet}, {"modern", sim::kModern}};

    std::ofstream csv(out / "simulate.csv");
    csv << "dataset,paper,network,latency_us,bandwidth_gbps,p,method,renderers,compositors,blocks,tiles,view,predicted_ms,"
           "samples,samples_sequential,n_over_ns,max_abs_diff,renderer_busy_ms_mean,renderer_busy_ms_max,load_imbalance,"
           "compositor_busy_ms_max,compositor_share,compositor_queue_max,messages,bytes,blocks_stale,sim_seconds\n";
    std::ofstream calibration(out / "calibration.csv");
    calibration << "dataset,p,renderers,compositors,view,real_ms,real_renderer_cpu_ms,sim_ms,sim_renderer_busy_ms,real_samples,"
                   "sim_samples\n";
    nlohmann::json meta{{"machine", machineJson()}, {"date", today()}, {"started", utcNow()}, {"commit", sourceCommit()},
                        {"quick", o.quick}, {"views", viewCount}, {"parameters", o.parameters},
                        {"ready_wait_ms", o.frame.readyWaitMs}, {"prefetch", o.frame.prefetch},
                        {"networks", nlohmann::json::object()}, {"cost_models", nlohmann::json::object()},
                        {"loopback_network", {{"latency_us", kLoopback.latencyUs}, {"bandwidth_gbps", kLoopback.bandwidthGBps}}}};
    for (const Network& n : networks)
        meta["networks"][n.name] = {{"latency_us", n.model.latencyUs}, {"bandwidth_gbps", n.model.bandwidthGBps}};
    bool calibrated = false;

    for (const std::string& name : names) {
        const Dataset& dataset = findDataset(name, "--datasets");
        const Scene scene = ringScene(dataset, std::max(viewCount, 1));
        if (scene.volume.file && !std::filesystem::exists(*scene.volume.file)) {
            std::printf("%s: %s is missing; run deploy/fetch-datasets.sh. Skipped.\n", name.c_str(),
                        scene.volume.file->string().c_str());
            continue;
        }
        std::vector<int> views;
        for (int v = 0; v < viewCount; ++v) views.push_back(v);
        const VolumeHeader header = describeVolume(scene.volume);
        const auto cells = CellGeometry(header.dims, scene.render.macrocellSize).cells();
        SimulationConfig base = calibratedBase(name, scene, cells, meta);
        base.frame = o.frame;  // the knobs; each method choice sets the method, ERT mode and schedule

        std::vector<FrameResult> reference;
        {
            const SequentialRenderer sequential(scene, loadVolume(scene.volume), defaultThreads());
            for (int v : views) reference.push_back(sequential.render(v));
        }
        if (!calibrated) {
            calibrateAgainstRealRuns(name, scene, base, views, calibration);
            calibrated = true;
        }

        std::vector<int> ps = o.processes;
        if (ps.empty()) {
            ps = {4, 8, 16, 32, 64, 128};
            if (!o.quick && name == "big-head") ps.insert(ps.end(), {256, 512, 1024});
        }
        for (int p : ps)
            for (const Network& network : networks)
                for (const MethodChoice& m : kMethods) {
                    // SRC's renderers each hold a whole frame for binary swap: p of them in this one
                    // process must fit in its memory.
                    const double frameBytes = 16.0 * scene.image.width * scene.image.height;
                    if (m.method == proto::Method::Src && p * frameBytes > kSrcFrameBudget) {
                        std::printf("%s p %4d %-7s %-12s skipped: %d whole frames of %.0f MiB exceed this run's %.0f GiB\n",
                                    name.c_str(), p, network.name.c_str(), m.name.c_str(), p, frameBytes / 1048576.0,
                                    kSrcFrameBudget / 1073741824.0);
                        continue;
                    }
                    SimulationConfig config = base;
                    config.frame.method = m.method;
                    config.frame.ert = m.ert;
                    config.frame.schedule = m.schedule;
                    config.network = network.model;
                    chooseProcesses(scene, p, config);
                    if (m.method == proto::Method::Cyclic && o.parameters == "paper") paperParameters(dataset.paper, p, cells, config);
                    raiseReadyScheduleTiles(scene, config);
                    config.threads = p <= 8 ? defaultThreads() : 1;  // fewer, larger renders run faster on threads
                    double seconds = 0;
                    const std::vector<SimulatedFrame> frames = simulateViews(scene, config, views, &seconds);
                    const auto [predicted, ratio] = writeRows(csv, {name, dataset.paper, network, p, m, config, seconds},
                                                              views, frames, reference);
                    csv.flush();
                    std::printf("%s p %4d %-7s %-12s r %4d c %3d: predicted %8.2f ms, N/N_s %.3f (%.1f s)\n", name.c_str(), p,
                                network.name.c_str(), m.name.c_str(), config.renderers, config.compositors, predicted, ratio,
                                seconds);
                }
        meta["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        writeJsonFile(out / "meta.json", meta);
    }
    completeBenchRecord(meta, out, start, "simulate.csv", "bench/simulate_report.py", "ertvr bench --simulate");
}

}  // namespace ertvr::cli
