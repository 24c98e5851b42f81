// `ertvr bench-effects`: the time of every combination of the effects a scene can ask for (shading,
// opacity correction, empty-space skipping, ERT) on the same scene and view, with the kernel's
// counters beside each time, so the table shows what an effect costs when on and that it costs
// nothing when off; and, for the distributed path, the voxels each renderer holds and the gradients
// it evaluates with shading off and on. Writes effects.{csv,json,md} with the machine, date and commit.
//
// The combinations are the sequential renderer's pipeline (Brick::extract, MacrocellGrid,
// TransferTable, RayCaster::render over the whole image, as SequentialRenderer does), with the two
// bricks (ghost 1 and 2) shared between them so that all fit in memory at once; their frames are
// measured round-robin, one frame of each combination per round, so that a change in the machine's
// load falls on all of them alike.
#include "strategy_names.hpp"
#include "cli_checks.hpp"
#include "bench_statistics.hpp"
#include "lab_commands.hpp"

#include "block_assignment.hpp"
#include "launcher.hpp"
#include "run.hpp"
#include "log.hpp"
#include "machine_info.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "session.hpp"
#include "tile_grid.hpp"
#include "volume_source.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace ertvr::cli {
namespace {

struct BenchEffectsOptions {
    std::vector<std::string> scenes;
    int threads = 1;
    int frames = 5;
    double step = 0.5;
    int renderers = 4, compositors = 2;
    std::string blocks = "4x4x4", tiles = "4x4";
    std::string outDir;
};

// One combination of effects. `macrocell` 0 means the scene's.
struct Effects {
    bool shading = false;
    double step = 1.0;
    bool skipping = true;
    bool ert = true;
    int macrocell = 0;
};

// One combination set up to render: its own table and grid, one of the shared bricks.
struct Case {
    Effects effects;
    int macrocell = 0;
    bool asScene = false;  // the settings the scene file asks for
    std::unique_ptr<TransferTable> table;
    std::unique_ptr<MacrocellGrid> grid;
    std::unique_ptr<RayCaster> caster;
    const Brick* brick = nullptr;
    std::vector<double> ms, cpuMs;  // wall and CPU time (all rendering threads) per frame
    RenderCounters counters;
    double medianMs = 0, minMs = 0, medianCpuMs = 0;
};

const char* onOff(bool on) { return on ? "on" : "off"; }

std::string stepText(double step) {
    std::ostringstream s;
    s << step;
    return s.str();
}

// The scene's JSON with shading switched on (keeping its parameters, if it has them) or off, parsed
// again so that the renderers, which get the JSON, see the same scene as the launcher.
Scene withShading(const Scene& scene, bool shading) {
    nlohmann::json json = scene.echo;
    nlohmann::json& entry = json["render"]["effects"]["shading"];
    if (!shading || !entry.is_object()) entry = shading;
    Scene out = parseScene(json, scene.source.parent_path(), scene.source.string());
    out.source = scene.source;
    return out;
}

// The median time of building the transfer table, in microseconds: opacity correction happens
// here, once per node, never per sample.
double tableBuildMicros(const TransferFunction& function, double step) {
    std::vector<double> us;
    for (int i = 0; i < 25; ++i) {
        const auto begin = std::chrono::steady_clock::now();
        const TransferTable table(function, step);
        us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count());
    }
    return median(us);
}

// Floats in [0, 1] (every 1024th) whose opacity correction at step 1 is not the identity.
std::uint64_t floatsChangedAtStepOne(std::uint64_t& checked) {
    std::uint64_t changed = 0;
    checked = 0;
    for (std::uint32_t bits = 0; bits <= std::bit_cast<std::uint32_t>(1.0f); bits += 1024, ++checked) {
        const float a = std::bit_cast<float>(bits);
        if (static_cast<float>(correctOpacity(a, 1.0)) != a) ++changed;
    }
    return changed;
}

std::vector<Effects> combinations(double step) {
    std::vector<Effects> out;
    for (bool shading : {false, true})
        for (double s : {1.0, step})
            for (bool skipping : {true, false})
                for (bool ert : {true, false}) out.push_back({shading, s, skipping, ert, 0});
    // Skipping off still walks the macrocell grid; one cell per axis leaves no walk to compare with.
    out.push_back({false, 1.0, false, true, 256});
    return out;
}

struct KernelResult {
    std::vector<Case> cases;
    double tableUs1 = 0, tableUsStep = 0;
};

KernelResult measureKernel(const Scene& scene, const BenchEffectsOptions& o) {
    const std::vector<Effects> effects = combinations(o.step);
    Volume volume = loadVolume(scene.volume);
    const std::array<int, 3> dims = volume.dims;
    const std::array<double, 3> spacing = volume.spacing;
    const Brick bricks[2] = {Brick::extract(volume, {0, 0, 0}, dims, 1), Brick::extract(volume, {0, 0, 0}, dims, 2)};
    volume = Volume();
    const TransferFunction function(scene.transfer);
    const double ertOn = scene.render.ertThreshold < 1.0 ? scene.render.ertThreshold : 0.99;

    KernelResult result;
    result.tableUs1 = tableBuildMicros(function, 1.0);
    result.tableUsStep = tableBuildMicros(function, o.step);
    for (const Effects& e : effects) {
        Case c;
        c.effects = e;
        c.macrocell = e.macrocell > 0 ? std::min(e.macrocell, std::max({dims[0], dims[1], dims[2]})) : scene.render.macrocellSize;
        RenderSpec spec = scene.render;
        spec.shading.enabled = e.shading;
        spec.step = e.step;
        spec.emptySpaceSkipping = e.skipping;
        spec.ertThreshold = e.ert ? ertOn : 1.0;
        spec.macrocellSize = c.macrocell;
        c.asScene = e.macrocell == 0 && e.shading == scene.render.shading.enabled && e.step == scene.render.step &&
                    e.skipping == scene.render.emptySpaceSkipping && e.ert == (scene.render.ertThreshold < 1.0);
        c.brick = &bricks[e.shading ? 1 : 0];
        c.table = std::make_unique<TransferTable>(function, e.step);
        c.grid = std::make_unique<MacrocellGrid>(dims, c.macrocell);
        c.grid->computeRanges(*c.brick, c.grid->all());
        c.grid->classify(*c.table, e.skipping);
        c.caster = std::make_unique<RayCaster>(*c.grid, *c.table, spec, spacing);
        if (c.caster->requiredGhost() != c.brick->ghost()) throw std::logic_error("bench-effects: brick ghost mismatch");
        result.cases.push_back(std::move(c));
    }

    const Camera camera = Camera::fromView(scene.camera, scene.camera.views.at(0), volumeBox(dims, spacing),
                                           scene.image.width, scene.image.height);
    const PixelRect rect{0, 0, scene.image.width, scene.image.height};
    SubImage sub;
    const auto frame = [&](Case& c) {
        const double cpu = service::cpuMilliseconds();
        const auto begin = std::chrono::steady_clock::now();
        c.counters = c.caster->render(*c.brick, c.grid->all(), camera, rect, nullptr, sub, o.threads);
        c.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count());
        c.cpuMs.push_back(service::cpuMilliseconds() - cpu);
    };
    for (Case& c : result.cases) {  // warm caches and pages
        frame(c);
        c.ms.clear();
        c.cpuMs.clear();
    }
    for (int round = 0; round < o.frames; ++round)
        for (Case& c : result.cases) frame(c);
    for (Case& c : result.cases) {
        c.medianMs = median(c.ms);
        c.minMs = *std::min_element(c.ms.begin(), c.ms.end());
        c.medianCpuMs = median(c.cpuMs);
    }
    return result;
}

// The Setup the launcher sends renderer `rank` for the paper's method or SRC (as launcher::Launcher
// builds it), from which Session derives what that renderer reads.
proto::Setup rendererSetup(const Scene& scene, const VolumeHeader& header, proto::Method method,
                           const BenchEffectsOptions& o, int rank) {
    proto::Setup s = launcher::sceneSetup(scene, header);
    s.role = proto::Role::Renderer;
    s.rank = static_cast<std::uint32_t>(rank);
    s.renderers = static_cast<std::uint32_t>(o.renderers);
    s.frame.method = method;
    if (method == proto::Method::Cyclic) {
        s.compositors = static_cast<std::uint32_t>(o.compositors);
        s.blockCounts = parseDims(o.blocks, "--blocks");
        s.tileCounts = parseDimsPair(o.tiles, "--tiles");
        s.blockOwner = BlockAssignment(s.blockCounts, o.renderers).owners();
        s.tileOwner = TileAssignment(TileGrid(scene.image.width, scene.image.height, s.tileCounts), o.compositors).owners();
    } else {
        s.blockCounts = {1, 1, 1};
        s.tileCounts = {1, 1};
    }
    return s;
}

// What one renderer holds with shading off ([0]) and on ([1]).
struct Holding {
    std::string method;
    int rank = 0;
    int ghost[2]{}, boxes[2]{};
    std::uint64_t sourceBytes[2]{}, brickBytes[2]{};  // voxels read or shipped; voxels in memory
};

std::vector<Holding> measureHoldings(const Scene& scene, const BenchEffectsOptions& o) {
    const VolumeHeader header = describeVolume(scene.volume);
    std::vector<Holding> out;
    for (proto::Method method : {proto::Method::Cyclic, proto::Method::Src})
        for (int rank = 0; rank < o.renderers; ++rank) {
            Holding h;
            h.method = proto::nameOf(method);
            h.rank = rank;
            for (bool shading : {false, true}) {
                const service::Session session(rendererSetup(withShading(scene, shading), header, method, o, rank));
                const int g = session.ghost();
                const auto holdings = session.holdings(rank);
                h.ghost[shading] = g;
                h.boxes[shading] = static_cast<int>(holdings.size());
                for (const auto& held : holdings) {
                    const auto d = held.source.dims();
                    h.sourceBytes[shading] += static_cast<std::uint64_t>(d[0]) * d[1] * d[2] * sizeof(float);
                    // The brick the renderer builds (Brick::fromRegion): the cells' voxels and the ghost on
                    // every side, the part beyond the volume repeating its edge.
                    const VoxelBox v = session.geometry.voxels(held.cells);
                    std::uint64_t brick = sizeof(float);
                    for (int a = 0; a < 3; ++a) brick *= static_cast<std::uint64_t>(v.hi[a] - v.lo[a] + 2 * g);
                    h.brickBytes[shading] += brick;
                }
            }
            out.push_back(h);
        }
    return out;
}

// One distributed frame (paper's method, global ERT, local services) with shading off and on: what
// every renderer's kernel counted and its peak memory after setup.
nlohmann::json measureDistributed(const Scene& scene, const BenchEffectsOptions& o) {
    service::Logger log("ertvr-bench-effects", service::LogLevel::Warn);
    nlohmann::json out = nlohmann::json::array();
    for (bool shading : {false, true}) {
        const Scene s = withShading(scene, shading);
        launcher::Options d;
        d.blocks = parseDims(o.blocks, "--blocks");
        d.tiles = parseDimsPair(o.tiles, "--tiles");
        d.serviceThreads = o.threads;
        launcher::Run run(s, launcher::LocalServices{o.renderers, o.compositors}, d, log);
        const launcher::Launcher& renderer = run.launcher();
        const launcher::Frame frame = run->render(0);
        nlohmann::json entry{{"shading", shading}, {"samples", frame.samples},
                             {"gradient_evaluations", frame.report.counters.gradientEvaluations}, {"renderers", nlohmann::json::array()}};
        std::vector<proto::RendererFinish> byRank = frame.report.renderers;
        std::sort(byRank.begin(), byRank.end(), [](const auto& a, const auto& b) { return a.rank < b.rank; });
        for (const proto::RendererFinish& r : byRank) {
            std::uint64_t readyRss = 0;
            for (const auto& ready : renderer.setupStats()["ready"])
                if (ready["role"] == "renderer" && ready["rank"] == r.rank) readyRss = ready["peak_rss_bytes"].get<std::uint64_t>();
            entry["renderers"].push_back({{"rank", r.rank}, {"samples", r.counters.samples},
                                          {"gradient_evaluations", r.counters.gradientEvaluations},
                                          {"peak_rss_after_setup_bytes", readyRss}});
        }
        out.push_back(entry);
    }
    return out;
}

// What the rows say about each effect when it is off, read off the counters and times.
std::string offCostsNothing(const KernelResult& k, double step) {
    const auto find = [&](bool shading, double s, bool skipping, bool ert, bool wholeCells = false) -> const Case& {
        for (const Case& c : k.cases)
            if (c.effects.shading == shading && c.effects.step == s && c.effects.skipping == skipping &&
                c.effects.ert == ert && (c.effects.macrocell > 0) == wholeCells)
                return c;
        throw std::logic_error("bench-effects: missing combination");
    };
    int offRows[4] = {0, 0, 0, 0}, clean[4] = {0, 0, 0, 0}, pairs = 0, pairsAdding = 0;
    for (const Case& c : k.cases) {
        if (c.effects.macrocell > 0) continue;
        const RenderCounters& n = c.counters;
        const bool off[4] = {!c.effects.shading, c.effects.step == 1.0, !c.effects.skipping, !c.effects.ert};
        const bool none[4] = {n.gradientEvaluations == 0, true, n.samplesSkippedEmpty == 0 && c.grid->emptyCellCount() == 0,
                              n.raysTerminatedEarly == 0};
        for (int e = 0; e < 4; ++e)
            if (off[e]) {
                ++offRows[e];
                clean[e] += none[e];
            }
        if (!c.effects.skipping) {
            const Case& on = find(c.effects.shading, c.effects.step, true, c.effects.ert);
            ++pairs;
            pairsAdding += n.samples == on.counters.samples + on.counters.samplesSkippedEmpty;
        }
    }
    const auto ns = [](const Case& c) {
        return c.counters.samples ? c.medianCpuMs * 1e6 / static_cast<double>(c.counters.samples) : 0.0;
    };
    char text[2048];
    const Case &plain = find(false, 1.0, true, true), &shaded = find(true, 1.0, true, true), &halfStep = find(false, step, true, true),
               &noSkip = find(false, 1.0, false, true), &noWalk = find(false, 1.0, false, true, true),
               &noErt = find(false, 1.0, true, false);
    const auto cpu = [](const Case& c) { return c.medianCpuMs; };
    std::snprintf(
        text, sizeof text,
        "\nEffects off (shading off, step 1, ESS on, ERT on unless said; median CPU ms, which the other load on "
        "the machine disturbs less than wall time):\n\n"
        "- Shading off: 0 gradient evaluations in %d of %d rows; %.1f ms (%.2f ns/sample) against %.1f ms (%.2f "
        "ns/sample) with shading on: the unshaded kernel is compiled without the gradient code.\n"
        "- Opacity correction: built into the transfer table (4096 nodes) once, %.0f us at step 1 and %.0f us at step "
        "%g; per sample the kernel reads the table either way: %.2f ns/sample at step 1, %.2f at step %g (N %.2fx).\n"
        "- ESS off: no empty cell and no skipped sample in %d of %d rows; N(off) = N(on) + skipped in %d of %d pairs; "
        "%.1f ms against %.1f ms on. The grid walk left with ESS off: %.1f ms with macrocells of %d against %.1f ms "
        "with one cell of %d (no walk, same N).\n"
        "- ERT off: no ray terminated early in %d of %d rows; %.1f ms against %.1f ms with ERT on (one compare per "
        "sample stays either way).\n",
        clean[0], offRows[0], cpu(plain), ns(plain), cpu(shaded), ns(shaded), k.tableUs1, k.tableUsStep, step,
        ns(plain), ns(halfStep), step, static_cast<double>(halfStep.counters.samples) / static_cast<double>(plain.counters.samples),
        clean[2], offRows[2], pairsAdding, pairs, cpu(noSkip), cpu(plain), cpu(noSkip), noSkip.macrocell,
        cpu(noWalk), noWalk.macrocell, clean[3], offRows[3], cpu(noErt), cpu(plain));
    return text;
}

std::string mib(std::uint64_t bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.2f", bytes / 1048576.0);
    return text;
}

// The kernel's rows of one scene: printed, and into the CSV, the markdown table and the scene's JSON.
void reportKernel(const KernelResult& k, const std::string& name, const BenchEffectsOptions& o, std::ostringstream& md,
                  std::ofstream& csv, nlohmann::json& sceneJson) {
    for (const Case& c : k.cases) {
        const Effects& e = c.effects;
        const RenderCounters& n = c.counters;
        const double ns = n.samples ? c.medianCpuMs * 1e6 / static_cast<double>(n.samples) : 0.0;
        std::printf("  shading %-3s step %-4s ESS %-3s ERT %-3s cell %3d  %8.1f ms  CPU %8.1f ms  %5.2f ns/sample  "
                    "N %10llu  skipped %10llu  terminated %7llu  gradients %10llu%s\n",
                    onOff(e.shading), stepText(e.step).c_str(), onOff(e.skipping), onOff(e.ert), c.macrocell,
                    c.medianMs, c.medianCpuMs, ns, static_cast<unsigned long long>(n.samples),
                    static_cast<unsigned long long>(n.samplesSkippedEmpty),
                    static_cast<unsigned long long>(n.raysTerminatedEarly),
                    static_cast<unsigned long long>(n.gradientEvaluations), c.asScene ? "  (scene)" : "");
        nlohmann::json row = countersJson(n);
        row.update({{"shading", e.shading}, {"step", e.step}, {"empty_space_skipping", e.skipping}, {"ert", e.ert},
                    {"macrocell", c.macrocell}, {"as_scene", c.asScene}, {"median_ms", c.medianMs}, {"min_ms", c.minMs},
                    {"cpu_ms", c.medianCpuMs}, {"frame_ms", c.ms}, {"frame_cpu_ms", c.cpuMs}, {"ns_per_sample", ns}, {"empty_cells", c.grid->emptyCellCount()}});
        sceneJson["rows"].push_back(row);
        csv << name << ',' << onOff(e.shading) << ',' << e.step << ',' << onOff(e.skipping) << ',' << onOff(e.ert)
            << ',' << c.macrocell << ',' << (c.asScene ? 1 : 0) << ',' << o.threads << ',' << c.medianMs << ',' << c.minMs << ','
            << c.medianCpuMs << ',' << ns
            << ',' << n.samples << ',' << n.samplesSkippedEmpty << ',' << c.grid->emptyCellCount() << ',' << n.raysCast
            << ',' << n.raysTerminatedEarly << ',' << n.gradientEvaluations << '\n';
        char line[320];
        std::snprintf(line, sizeof line, "| %s%s | %s | %s | %s | %d | %.1f | %.1f | %.1f | %.2f | %llu | %llu | %lld | %llu | %llu |\n",
                      onOff(e.shading), c.asScene ? " *" : "", stepText(e.step).c_str(), onOff(e.skipping),
                      onOff(e.ert), c.macrocell, c.medianMs, c.minMs, c.medianCpuMs, ns, static_cast<unsigned long long>(n.samples),
                      static_cast<unsigned long long>(n.samplesSkippedEmpty), c.grid->emptyCellCount(),
                      static_cast<unsigned long long>(n.raysTerminatedEarly),
                      static_cast<unsigned long long>(n.gradientEvaluations));
        md << line;
    }
}

// What each renderer holds of one scene, shading off and on: printed, and into the markdown and JSON.
void reportHoldings(const Scene& scene, const BenchEffectsOptions& o, std::ostringstream& md, nlohmann::json& sceneJson) {
    std::printf("  holdings of %d renderers, shading off and on...\n", o.renderers);
    const std::vector<Holding> holdings = measureHoldings(scene, o);
    md << "\nVoxels each renderer holds (Session::holdings; " << o.renderers << " renderers, paper's method with "
       << o.blocks << " blocks, and SRC): MiB read or shipped (source boxes) and MiB of bricks in memory, "
       << "ghost 1 with shading off, 2 with shading on.\n\n"
       << "| method | rank | boxes | read MiB off | read MiB on | bricks MiB off | bricks MiB on | on / off |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    sceneJson["holdings"] = nlohmann::json::array();
    std::uint64_t total[2][2] = {{0, 0}, {0, 0}};  // [cyclic, src][off, on] source bytes
    for (const Holding& h : holdings) {
        const int m = h.method == "cyclic" ? 0 : 1;
        total[m][0] += h.sourceBytes[0];
        total[m][1] += h.sourceBytes[1];
        sceneJson["holdings"].push_back(
            {{"method", h.method}, {"rank", h.rank}, {"boxes", h.boxes[0]},
             {"shading_off", {{"ghost", h.ghost[0]}, {"source_bytes", h.sourceBytes[0]}, {"brick_bytes", h.brickBytes[0]}}},
             {"shading_on", {{"ghost", h.ghost[1]}, {"source_bytes", h.sourceBytes[1]}, {"brick_bytes", h.brickBytes[1]}}}});
        char ratio[16];
        std::snprintf(ratio, sizeof ratio, "%.3f", static_cast<double>(h.sourceBytes[1]) / static_cast<double>(h.sourceBytes[0]));
        md << "| " << h.method << " | " << h.rank << " | " << h.boxes[0] << " | " << mib(h.sourceBytes[0]) << " | "
           << mib(h.sourceBytes[1]) << " | " << mib(h.brickBytes[0]) << " | " << mib(h.brickBytes[1]) << " | " << ratio
           << " |\n";
    }
    for (int m = 0; m < 2; ++m)
        std::printf("  %s: %s MiB read over all renderers with shading off, %s MiB with shading on\n",
                    m == 0 ? "cyclic" : "src", mib(total[m][0]).c_str(), mib(total[m][1]).c_str());
}

// One distributed frame of the scene, shading off and on: printed, and into the markdown and JSON.
void reportDistributed(const Scene& scene, const BenchEffectsOptions& o, std::ostringstream& md, nlohmann::json& sceneJson) {
    std::printf("  one distributed frame, shading off and on...\n");
    sceneJson["distributed"] = measureDistributed(scene, o);
    md << "\nOne distributed frame (" << o.renderers << " renderers, " << o.compositors << " compositors, " << o.blocks
       << " blocks, " << o.tiles << " tiles, global ERT, view 0): per renderer N, gradient evaluations and peak "
       << "memory after setup. N differs a little between the two frames: how fresh global ERT's transparency "
       << "is depends on the timing.\n\n| shading | rank | N (samples) | gradients | peak RSS after setup MiB |\n|---|---|---|---|---|\n";
    for (const auto& f : sceneJson["distributed"]) {
        for (const auto& r : f["renderers"])
            md << "| " << onOff(f["shading"].get<bool>()) << " | " << r["rank"].get<int>() << " | "
               << r["samples"].get<std::uint64_t>() << " | " << r["gradient_evaluations"].get<std::uint64_t>() << " | "
               << mib(r["peak_rss_after_setup_bytes"].get<std::uint64_t>()) << " |\n";
        std::printf("  shading %s: N %llu, gradients %llu\n", onOff(f["shading"].get<bool>()),
                    static_cast<unsigned long long>(f["samples"].get<std::uint64_t>()),
                    static_cast<unsigned long long>(f["gradient_evaluations"].get<std::uint64_t>()));
    }
}

void run(const BenchEffectsOptions& o) {
    if (o.step == 1.0) throw std::invalid_argument("--step: must differ from 1 (step 1 is always measured)");
    const std::filesystem::path dir =
        o.outDir.empty() ? std::filesystem::path("bench/results") / today() : std::filesystem::path(o.outDir);
    std::filesystem::create_directories(dir);
    nlohmann::json machine = machineJson();
    machine["date"] = today();
    std::uint64_t floatsChecked = 0;
    const std::uint64_t floatsChanged = floatsChangedAtStepOne(floatsChecked);
    nlohmann::json json{{"machine", machine},       {"date", today()},         {"started", utcNow()},
                        {"commit", sourceCommit()}, {"threads", o.threads},    {"frames", o.frames},
                        {"step", o.step},           {"renderers", o.renderers}, {"compositors", o.compositors},
                        {"blocks", o.blocks},       {"tiles", o.tiles},
                        {"step_one_identity", {{"floats_checked", floatsChecked}, {"floats_changed", floatsChanged}}},
                        {"scenes", nlohmann::json::array()}};

    std::ofstream csv(dir / "effects.csv");
    csv << "scene,shading,step,empty_space_skipping,ert,macrocell,as_scene,threads,median_ms,min_ms,cpu_ms,ns_per_sample,samples,"
           "samples_skipped_empty,empty_cells,rays_cast,rays_terminated_early,gradient_evaluations\n";
    std::ostringstream md;
    md << "# What each effect costs, and that an effect that is off costs nothing\n\n"
       << "Machine: " << cpuModel() << ", " << defaultThreads() << " hardware threads; date " << today() << "; commit "
       << sourceCommit().substr(0, 12) << "; " << o.threads << " rendering thread(s); median of " << o.frames
       << " frames after one warm-up, the combinations measured round-robin in one run; view 0 of each scene, "
          "the sequential kernel over the whole image. Produced by `ertvr bench-effects`.\n\n"
       << "Columns: step in voxels (opacity corrected for it), ESS = empty-space skipping, ERT at the scene's "
          "threshold or off (threshold 1.0); median ms = wall time; min ms = the fastest frame; CPU ms = median CPU time of the rendering threads (the "
          "machine is shared, and CPU time is what other load disturbs least); ns/sample = CPU ms / N; skipped = samples that fell in empty "
          "macrocells; terminated = rays stopped by ERT; * = the settings of the scene file.\n";

    for (const std::string& path : o.scenes) {
        const Scene scene = loadScene(path);
        const std::string name = scene.source.stem().string();
        std::printf("%s: %d combinations x %d frames...\n", name.c_str(), static_cast<int>(combinations(o.step).size()),
                    o.frames + 1);
        const KernelResult k = measureKernel(scene, o);
        nlohmann::json sceneJson{{"scene", name}, {"file", path}, {"rows", nlohmann::json::array()},
                                 {"table_build_us", {{"step_1", k.tableUs1}, {"step_" + stepText(o.step), k.tableUsStep}}}};
        md << "\n## " << name << "\n\n"
           << "| shading | step | ESS | ERT | macrocell | median ms | min ms | CPU ms | ns/sample | N (samples) | skipped | empty cells | "
              "terminated | gradients |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        reportKernel(k, name, o, md, csv, sceneJson);
        md << offCostsNothing(k, o.step);

        reportHoldings(scene, o, md, sceneJson);

        reportDistributed(scene, o, md, sceneJson);
        json["scenes"].push_back(sceneJson);
    }
    md << "\nAt step 1 the transfer table applies no correction: correctOpacity(a, 1), rounded to float, gave back a "
       << "for " << floatsChecked - floatsChanged << " of " << floatsChecked << " floats checked in [0, 1] (every "
       << "1024th; tests/common/test_effects.cpp checks the same).\n";
    std::ofstream(dir / "effects.md") << md.str();
    writeJsonFile(dir / "effects.json", json);
    std::printf("results -> %s/effects.{json,csv,md}\n", dir.string().c_str());
}

}  // namespace

void addBenchEffectsCommand(CLI::App& app) {
    auto options = std::make_shared<BenchEffectsOptions>();
    CLI::App* cmd = app.add_subcommand(
        "bench-effects", "Time every combination of shading, opacity correction, empty-space skipping and ERT, with the "
                         "kernel's counters, and the voxels distributed renderers hold with shading off and on");
    cmd->add_option("scenes", options->scenes, "Scene files (default: deploy/scenes/hydrogen.json)")
        ->default_val(std::vector<std::string>{"deploy/scenes/hydrogen.json"});
    cmd->add_option("--threads", options->threads, "Rendering threads (default 1: per-core figures)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--frames", options->frames, "Timed frames per combination; the median is reported")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--step", options->step, "The sample step other than 1, in voxels (default 0.5)")
        ->check(CLI::Range(1.0 / 64, 64.0));
    cmd->add_option("--renderers", options->renderers, "Renderers for the distributed part (default 4)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--compositors", options->compositors, "Compositors for the distributed part (default 2)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--blocks", options->blocks, "Blocks AxBxC for the distributed part (default 4x4x4)");
    cmd->add_option("--tiles", options->tiles, "Tiles AxB for the distributed part (default 4x4)");
    cmd->add_option("--out-dir", options->outDir, "Where to write effects.{json,csv,md} (default bench/results/<date>)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
