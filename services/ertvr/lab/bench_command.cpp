// `ertvr bench`: the paper's experiment (Table 1) on our data. For each data set and each p it runs
// the sequential renderer, SRC, SRCLB and the block-cyclic method with local and with global ERT on
// a ring of viewpoints, interleaved view by view so that machine noise hits all methods alike, and
// writes every frame (frames.csv), every process's peak memory (processes.csv) and what was run
// (meta.json); bench/report.py turns them into table1.md, table2.md and plots.
#include "strategy_names.hpp"
#include "cli_checks.hpp"
#include "frame_options_cli.hpp"
#include "lab_commands.hpp"

#include "bench_datasets.hpp"
#include "bench_simulate.hpp"
#include "launcher.hpp"
#include "image_file.hpp"
#include "guideline.hpp"
#include "run.hpp"
#include "machine_info.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace ertvr::cli {
namespace {

struct BenchOptions {
    std::vector<std::string> datasets;
    std::vector<int> processes;
    int views = 24;
    bool quick = false;
    int marginVoxels = 16;
    std::string outDir;
    std::string tiles = "16x16";
    std::vector<std::string> schedules = proto::allNames<proto::Schedule>();  // of the block-cyclic method with global ERT
    proto::FrameOptions frame;  // the knobs (--ready-wait, --prefetch); each pipeline sets the method and modes
    bool simulate = false;
    std::string parameters = "paper";
};

std::string grid(const std::array<int, 3>& v) {
    return std::to_string(v[0]) + "x" + std::to_string(v[1]) + "x" + std::to_string(v[2]);
}
std::string grid(const std::array<int, 2>& s) { return std::to_string(s[0]) + "x" + std::to_string(s[1]); }

struct Pipeline {
    std::string method;
    int renderers = 0, compositors = 0;
    std::string blocks = "-", tiles = "-";
    std::unique_ptr<launcher::Run> run;
};

// The pipelines of one data set at p processes: SRC, SRCLB, the block-cyclic method with local
// ERT, and with global ERT per schedule; each recorded in meta["parameters"].
std::vector<Pipeline> makePipelines(const BenchOptions& o, const Scene& scene, const VolumeHeader& header,
                                    const GuidelineCosts& costs, const std::string& name, int p, service::Logger& log,
                                    nlohmann::json& meta) {
    // The block-cyclic method's r, c, v (and --tiles, unless the compositors need more).
    const ProcessPlan plan = planProcesses({std::max(p, 2), true, costs, header.dims, scene.render.macrocellSize,
                                            {scene.image.width, scene.image.height}, {1, 1, 1},
                                            parseDimsPair(o.tiles, "--tiles")},
                                           GridRule::Cyclic);
    const ProcessSplit& split = plan.split;
    std::vector<Pipeline> pipelines;
    const auto add = [&](const std::string& method, proto::Method m, proto::ErtMode ert,
                         proto::Schedule schedule = proto::Schedule::Paper) {
        Pipeline pipe;
        pipe.method = method;
        launcher::Options d;
        d.frame = o.frame;
        d.frame.method = m;
        d.frame.ert = ert;
        d.frame.schedule = schedule;
        d.marginVoxels = o.marginVoxels;
        if (m == proto::Method::Cyclic) {
            pipe.renderers = split.renderers;
            pipe.compositors = split.compositors;
            d.blocks = plan.blocks;
            d.tiles = plan.tiles;
            pipe.blocks = grid(d.blocks);
            pipe.tiles = grid(d.tiles);
        } else {
            pipe.renderers = p;
        }
        pipe.run = std::make_unique<launcher::Run>(scene, launcher::LocalServices{pipe.renderers, pipe.compositors}, d, log);
        meta["parameters"].push_back({{"dataset", name}, {"p", p}, {"method", method}, {"renderers", pipe.renderers},
                                      {"compositors", pipe.compositors}, {"blocks", pipe.blocks},
                                      {"tiles", pipe.tiles}, {"margin_voxels", m == proto::Method::Srclb ? o.marginVoxels : 0},
                                      {"schedule", proto::nameOf(schedule)},
                                      {"ready_wait_ms", o.frame.readyWaitMs}});
        pipelines.push_back(std::move(pipe));
    };
    add("src", proto::Method::Src, proto::ErtMode::Local);
    add("srclb", proto::Method::Srclb, proto::ErtMode::Local);
    add("cyclic-local", proto::Method::Cyclic, proto::ErtMode::Local);
    // One pipeline per schedule: cyclic-global is the paper's, cyclic-ready the ready schedule.
    for (const std::string& scheduleName : o.schedules) {
        const proto::Schedule schedule = proto::parseName<proto::Schedule>(scheduleName).value();  // CLI11 checked the names
        add(schedule == proto::Schedule::Ready ? "cyclic-ready" : "cyclic-global", proto::Method::Cyclic,
            proto::ErtMode::Global, schedule);
    }
    return pipelines;
}

// Where in the run a frame is: the data set, p, the view, its sequential frame, whether its image is kept.
struct FrameAt {
    const std::string& name;
    int p, view;
    const FrameResult& sequential;
    bool keepImage;
};

// One frame of `pipe`: its row of frames.csv (CPU of every process, the critical path, memory, idle
// time, staleness) and every process's peak memory into `peak` ((method, role#rank) -> bytes).
void measureFrame(Pipeline& pipe, const FrameAt& at, const std::filesystem::path& out, const std::array<float, 4>& background,
                  std::ofstream& frames, std::map<std::pair<std::string, std::string>, std::uint64_t>& peak) {
    const double launcherCpu0 = service::cpuMilliseconds();
    const launcher::Frame f = pipe.run->launcher().render(at.view);
    double cpu = service::cpuMilliseconds() - launcherCpu0, critical = 0, idleMax = 0, idleSum = 0;
    std::uint64_t rss = 0;
    for (const proto::RendererFinish& r : f.report.renderers) {
        cpu += r.cpuMs;
        idleMax = std::max(idleMax, r.idleMs);
        idleSum += r.idleMs;
        critical = std::max(critical, r.renderMs);
        rss = std::max(rss, r.peakRssBytes);
        auto& slot = peak[{pipe.method, "renderer#" + std::to_string(r.rank)}];
        slot = std::max(slot, r.peakRssBytes);
    }
    for (const proto::CompositorFinish& c : f.report.compositors) {
        cpu += c.cpuMs;
        auto& slot = peak[{pipe.method, "compositor#" + std::to_string(c.rank)}];
        slot = std::max(slot, c.peakRssBytes);
    }
    frames << at.name << ',' << at.p << ',' << pipe.method << ',' << at.view << ',' << f.wallMs << ',' << f.samples
           << ',' << critical << ',' << cpu << ',' << pipe.renderers << ',' << pipe.compositors << ','
           << pipe.blocks << ',' << pipe.tiles << ',' << maxDifference(f.image, at.sequential.image) << ',' << rss << ','
           << idleMax << ',' << idleSum / std::max<std::size_t>(1, f.report.renderers.size()) << ','
           << f.report.blocksExact() << ',' << f.report.blocksStale() << ',' << f.report.stalenessMean()
           << '\n';
    if (at.keepImage) writeImage(f.image, out / "images" / (at.name + "_" + pipe.method + ".png"), background);
    std::printf(" | %s %.0f ms N %.2fM", pipe.method.c_str(), f.wallMs, f.samples / 1e6);
}

void run(const BenchOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::string> names =
        !o.datasets.empty() ? o.datasets
                            : (o.quick ? std::vector<std::string>{"hydrogen-256", "ct-head"}
                                       : std::vector<std::string>{"hydrogen-256", "hydrogen-512", "ct-head", "chest-ct", "big-head"});
    const std::vector<int> ps = !o.processes.empty() ? o.processes : (o.quick ? std::vector<int>{2, 4} : std::vector<int>{2, 4, 8, 16});
    const int views = o.quick && o.views == 24 ? 4 : o.views;
    const std::filesystem::path out = o.outDir.empty() ? std::filesystem::path("bench/results") / today() : std::filesystem::path(o.outDir);
    std::filesystem::create_directories(out / "images");

    std::printf("measuring w1 and w2 for the guideline's r/c split...\n");
    const GuidelineCosts costs = measureCosts();
    std::printf("w1 = %.2f ns/sample, w2 = %.2f ns/pixel\n", costs.w1 * 1e9, costs.w2 * 1e9);

    std::ofstream frames(out / "frames.csv");
    frames << "dataset,p,method,view,wall_ms,samples,critical_path_ms,cpu_ms,renderers,compositors,blocks,tiles,"
              "max_abs_diff,peak_rss_max_bytes,idle_ms_max,idle_ms_mean,blocks_exact,blocks_stale,staleness_mean\n";
    std::ofstream processes(out / "processes.csv");
    processes << "dataset,p,method,role,rank,peak_rss_bytes,volume_bytes\n";
    nlohmann::json meta{{"machine", machineJson()}, {"date", today()}, {"started", utcNow()}, {"commit", sourceCommit()},
                        {"views", views}, {"processes", ps}, {"quick", o.quick}, {"schedules", o.schedules},
                        {"ready_wait_ms", o.frame.readyWaitMs}, {"prefetch", o.frame.prefetch},
                        {"costs", {{"w1_seconds", costs.w1}, {"w2_seconds", costs.w2}}},
                        {"datasets", nlohmann::json::array()}, {"parameters", nlohmann::json::array()}};
    service::Logger log("ertvr-bench", service::LogLevel::Warn);

    for (const std::string& name : names) {
        const Dataset* found = &findDataset(name, "--datasets");
        const Scene scene = ringScene(*found, views);
        if (scene.volume.file && !std::filesystem::exists(*scene.volume.file)) {
            std::printf("%s: %s is missing; run deploy/fetch-datasets.sh. Skipped.\n", name.c_str(),
                        scene.volume.file->string().c_str());
            continue;
        }
        const VolumeHeader header = describeVolume(scene.volume);
        const double voxels = 1.0 * header.dims[0] * header.dims[1] * header.dims[2];
        const std::uint64_t volumeBytes = static_cast<std::uint64_t>(voxels) * 4u;
        meta["datasets"].push_back({{"name", name}, {"paper", found->paper}, {"dims", header.dims},
                                    {"image", {scene.image.width, scene.image.height}}});
        std::printf("%s: %d x %d x %d, %d x %d pixels, %d views\n", name.c_str(), header.dims[0], header.dims[1],
                    header.dims[2], scene.image.width, scene.image.height, views);
        // The sequential reference, in this process on all cores.
        SequentialRenderer sequential(scene, loadVolume(scene.volume), defaultThreads());

        for (int p : ps) {
            std::vector<Pipeline> pipelines = makePipelines(o, scene, header, costs, name, p, log, meta);
            std::map<std::pair<std::string, std::string>, std::uint64_t> peak;  // (method, role#rank) -> bytes

            for (int view = 0; view < views; ++view) {
                const double cpu0 = service::cpuMilliseconds();
                const FrameResult s = sequential.render(view);
                frames << name << ',' << p << ",sequential," << view << ',' << s.wallMs << ',' << s.counters.samples << ','
                       << s.wallMs << ',' << service::cpuMilliseconds() - cpu0 << ",1,0,-,-,0," << service::peakRssBytes()
                       << ",0,0,0,0,0\n";
                const bool keepImage = view == 0 && p == ps.back();
                if (keepImage) writeImage(s.image, out / "images" / (name + "_sequential.png"), scene.image.background);
                std::printf("  p %2d view %2d: sequential %.0f ms N %.2fM", p, view, s.wallMs, s.counters.samples / 1e6);
                for (Pipeline& pipe : pipelines)
                    measureFrame(pipe, {name, p, view, s, keepImage}, out, scene.image.background, frames, peak);
                std::printf("\n");
                frames.flush();
            }
            for (const auto& [key, bytes] : peak) {
                const std::string& who = key.second;
                const auto hash = who.find('#');
                processes << name << ',' << p << ',' << key.first << ',' << who.substr(0, hash) << ',' << who.substr(hash + 1)
                          << ',' << bytes << ',' << volumeBytes << '\n';
            }
            processes.flush();
            // Kept up to date after every p, so an interrupted run still has its record.
            meta["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            writeJsonFile(out / "meta.json", meta);
        }
    }
    completeBenchRecord(meta, out, start, "frames.csv", "bench/report.py", "ertvr bench");
}

}  // namespace

void addBenchCommand(CLI::App& app) {
    auto options = std::make_shared<BenchOptions>();
    CLI::App* cmd = app.add_subcommand(
        "bench", "The paper's Table 1 on our data: sequential, SRC, SRCLB, block-cyclic with local and global ERT");
    cmd->add_option("--datasets", options->datasets,
                    "Data sets: hydrogen-256 hydrogen-512 ct-head chest-ct big-head (default all; --quick: "
                    "hydrogen-256 ct-head). Missing data files are skipped with a message")
        ->delimiter(',');
    cmd->add_option("--processes", options->processes, "Values of p (default 2,4,8,16; --quick: 2,4)")->delimiter(',');
    cmd->add_option("--views", options->views, "Viewpoints on the ring (default 24; --quick: 4)")->check(service::integerAtLeast(1));
    cmd->add_flag("--quick", options->quick, "A short run: two data sets, p = 2 and 4, 4 views (a few minutes)");
    cmd->add_option("--margin", options->marginVoxels, "SRCLB's marginal region in voxels (default 16)");
    cmd->add_option("--tiles", options->tiles, "Screen tiles of the block-cyclic method (default 16x16)");
    cmd->add_option("--schedules", options->schedules,
                    "Schedules of the block-cyclic method with global ERT, each run as its own pipeline: paper "
                    "(method cyclic-global, the paper's) and/or ready (cyclic-ready) (default both)")
        ->delimiter(',')
        ->check(CLI::IsMember(proto::allNames<proto::Schedule>()));
    addFrameOptions(*cmd, options->frame, FrameOptionSet::Knobs);
    cmd->add_option("--out-dir", options->outDir, "Where to write (default bench/results/<date>)");
    cmd->add_flag("--simulate", options->simulate,
                  "Simulate (ertvr simulate) instead: p = 4..128 (to 1024 on big-head) for SRC, the paper's and the ready "
                  "schedule under the paper's and a current network, calibrated against real runs at p = 2, 3, 4; "
                  "--quick: ct-head, one view (a few minutes)");
    cmd->add_option("--parameters", options->parameters,
                    "--simulate: r, c, v, s of the block-cyclic method from the paper's Table 2 (paper, default) or from "
                    "the guideline's equations (guideline)")
        ->check(CLI::IsMember({"paper", "guideline"}));
    cmd->callback([options] {
        if (!options->simulate) return run(*options);
        SimulatedBenchOptions s;
        s.datasets = options->datasets;
        s.processes = options->processes;
        s.views = options->views == 24 ? 0 : options->views;
        s.quick = options->quick;
        s.outDir = options->outDir;
        s.frame = options->frame;
        s.parameters = options->parameters;
        runSimulatedBench(s);
    });
}

}  // namespace ertvr::cli
