// `ertvr bench-kernel`: throughput of the sequential kernel (samples per second per thread) on
// scenes, with shading off and on, written as JSON, CSV and a Markdown table with the machine and date.
#include "cli_checks.hpp"
#include "commands.hpp"

#include "block_grid.hpp"
#include "frame_plan.hpp"
#include "machine_info.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"


#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <memory>
#include <vector>

namespace ertvr::cli {
namespace {

struct BenchKernelOptions {
    std::vector<std::string> scenes;
    int threads = 1;
    int frames = 5;
    std::vector<int> blocks{4, 8};
    std::string outDir;
};

struct Row {
    std::string scene;
    bool shading;
    double medianMs, medianCpuMs;
    std::uint64_t samples, gradients;
    double samplesPerSecondPerThread;
};

double median(std::vector<double> values) {
    std::sort(values.begin(), values.end());
    return values[values.size() / 2];
}

Row measure(const Scene& base, bool shading, const BenchKernelOptions& o) {
    Scene scene = base;
    scene.render.shading.enabled = shading;
    SequentialRenderer renderer(scene, loadVolume(scene.volume), o.threads);
    renderer.render(0);  // warm caches and pages
    std::vector<double> ms, cpuMs;
    FrameResult last;
    for (int i = 0; i < o.frames; ++i) {
        const double cpuBefore = service::cpuMilliseconds();
        last = renderer.render(0);
        cpuMs.push_back(service::cpuMilliseconds() - cpuBefore);
        ms.push_back(last.wallMs);
    }
    const double cpu = median(cpuMs);
    return {scene.source.stem().string(), shading, median(ms), cpu, last.counters.samples,
            last.counters.gradientEvaluations, static_cast<double>(last.counters.samples) / (cpu / 1000.0)};
}

// What a distributed renderer's kernel pays for cutting the volume into blocks: the frame rendered
// whole against the same frame rendered block by block front to back on one thread, each block from
// the exact transparency of the blocks in front (as the ready schedule gives it), once over the
// blocks' occupied cells (FramePlan's footprints, as the services render) and once over whole blocks.
struct BlockRow {
    std::string scene;
    int blocks;
    double wholeCpuMs, occupiedCpuMs, fullCpuMs;
    std::uint64_t wholeRays, occupiedRays, fullRays, occupiedPixels, fullPixels, samplesWhole, samplesOccupied;
};

BlockRow measureBlocks(const Scene& scene, int perAxis, const BenchKernelOptions& o) {
    SequentialRenderer renderer(scene, loadVolume(scene.volume), 1);
    const MacrocellGrid& grid = renderer.grid();
    const BlockGrid blocks(grid, renderer.spacing(), {perAxis, perAxis, perAxis});
    std::vector<CellBox> occupied, full;
    for (const Block& b : blocks.blocks()) {
        occupied.push_back(grid.occupiedBox(b.cells));
        full.push_back(b.cells);
    }
    const Box box = volumeBox(renderer.volumeDims(), renderer.spacing());
    const int width = scene.image.width, height = scene.image.height;
    BlockRow row{scene.source.stem().string(), perAxis, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    // One frame block by block; returns its CPU ms and adds its rays and footprint pixels.
    const auto byBlocks = [&](const std::vector<CellBox>& cells, std::uint64_t& rays, std::uint64_t& pixels, std::uint64_t& samples) {
        const FramePlan plan = FramePlan::make(scene.camera, scene.camera.views.front(), scene.image, blocks, box, cells);
        std::vector<float> transparency(static_cast<std::size_t>(width) * height, 1.0f), in;
        rays = pixels = samples = 0;
        const double before = service::cpuMilliseconds();
        for (int id : plan.order) {
            const PixelRect& f = plan.footprints[static_cast<std::size_t>(id)];
            if (f.isEmpty()) continue;
            in.resize(static_cast<std::size_t>(f.area()));
            for (int y = f.y0; y < f.y1; ++y)
                for (int x = f.x0; x < f.x1; ++x)
                    in[static_cast<std::size_t>(y - f.y0) * f.width() + (x - f.x0)] = transparency[static_cast<std::size_t>(y) * width + x];
            SubImage sub;
            const RenderCounters n = renderer.caster().render(renderer.brick(), cells[static_cast<std::size_t>(id)], plan.camera, f,
                                                              in.data(), sub, 1);
            for (int y = f.y0; y < f.y1; ++y)
                for (int x = f.x0; x < f.x1; ++x) transparency[static_cast<std::size_t>(y) * width + x] *= sub.at(x, y)[3];
            rays += n.raysCast;
            samples += n.samples;
            pixels += static_cast<std::uint64_t>(f.area());
        }
        return service::cpuMilliseconds() - before;
    };
    std::vector<double> whole, occ, all;
    std::uint64_t ignored = 0;
    renderer.render(0);  // warm caches and pages
    for (int i = 0; i < o.frames; ++i) {
        // Interleaved, so that a busy machine slows all three alike.
        const double before = service::cpuMilliseconds();
        const FrameResult f = renderer.render(0);
        whole.push_back(service::cpuMilliseconds() - before);
        row.wholeRays = f.counters.raysCast;
        row.samplesWhole = f.counters.samples;
        occ.push_back(byBlocks(occupied, row.occupiedRays, row.occupiedPixels, row.samplesOccupied));
        all.push_back(byBlocks(full, row.fullRays, row.fullPixels, ignored));
    }
    row.wholeCpuMs = median(whole);
    row.occupiedCpuMs = median(occ);
    row.fullCpuMs = median(all);
    return row;
}

// A long column of medium seen end on, 64x64 rays of 4096 samples, ERT off. Opacity 0.05 per voxel
// drives the transparency below 1e-38 within about 1700 samples (denormal floats from there on);
// opacity 1e-9 keeps it near 1. Same samples, same work: the times should match.
double columnMs(double opacity, int threads) {
    const nlohmann::json json = {
        {"volume", {{"generator", "slab"}, {"size", {8, 8, 4096}}, {"value", 1.0}}},
        {"transfer_function", {{"points", {{{"value", 1}, {"color", {1, 0.5, 0.25}}, {"opacity", opacity}}}}}},
        {"camera", {{"projection", "orthographic"}, {"half_height", 3.9}, {"orbit", {{"azimuth", 0}, {"elevation", 90}}}}},
        {"image", {{"width", 64}, {"height", 64}}},
        {"render", {{"ert_threshold", 1.0}}}};
    const Scene scene = parseScene(json, ".", "denormal column");
    SequentialRenderer renderer(scene, loadVolume(scene.volume), threads);
    renderer.render(0);
    std::vector<double> ms;
    for (int i = 0; i < 3; ++i) ms.push_back(renderer.render(0).wallMs);
    std::sort(ms.begin(), ms.end());
    return ms[1];
}

void run(const BenchKernelOptions& o) {
    std::vector<Row> rows;
    for (const std::string& path : o.scenes) {
        const Scene scene = loadScene(path);
        for (bool shading : {false, true}) {
            const Row row = measure(scene, shading, o);
            std::printf("%-12s shading %-3s  %8.1f ms  %8.1f CPU ms  N = %10llu  %7.2f M samples/s/thread\n", row.scene.c_str(),
                        shading ? "on" : "off", row.medianMs, row.medianCpuMs, static_cast<unsigned long long>(row.samples),
                        row.samplesPerSecondPerThread / 1e6);
            rows.push_back(row);
        }
    }
    const std::filesystem::path dir = o.outDir.empty() ? std::filesystem::path("bench/results") / today() : std::filesystem::path(o.outDir);
    std::filesystem::create_directories(dir);
    nlohmann::json machine = machineJson();
    machine["date"] = today();
    nlohmann::json json{{"machine", machine}, {"threads", o.threads}, {"frames", o.frames}, {"commit", sourceCommit()}};
    std::ofstream csv(dir / "kernel.csv");
    csv << "scene,shading,threads,median_ms,median_cpu_ms,samples,gradient_evaluations,samples_per_second_per_thread\n";
    std::ofstream md(dir / "kernel.md");
    md << "# Sequential kernel throughput\n\n" << "Machine: " << cpuModel() << ", " << defaultThreads()
       << " hardware threads; date " << today() << "; " << o.threads << " rendering thread(s); median of " << o.frames
       << " frames after one warm-up; view 0 of each scene. Throughput is N over the process's CPU time (all\n"
       << "rendering threads), which other programs sharing the machine do not inflate as they do the wall time.\n\n"
       << "| scene | shading | median ms | median CPU ms | N (samples) | gradients | M samples/s/thread |\n|---|---|---|---|---|---|---|\n";
    for (const Row& r : rows) {
        json["results"].push_back({{"scene", r.scene}, {"shading", r.shading}, {"median_ms", r.medianMs}, {"median_cpu_ms", r.medianCpuMs},
                                   {"samples", r.samples}, {"gradient_evaluations", r.gradients},
                                   {"samples_per_second_per_thread", r.samplesPerSecondPerThread}});
        csv << r.scene << ',' << (r.shading ? "on" : "off") << ',' << o.threads << ',' << r.medianMs << ',' << r.medianCpuMs << ',' << r.samples
            << ',' << r.gradients << ',' << r.samplesPerSecondPerThread << '\n';
        char line[256];
        std::snprintf(line, sizeof line, "| %s | %s | %.1f | %.1f | %llu | %llu | %.2f |\n", r.scene.c_str(),
                      r.shading ? "on" : "off", r.medianMs, r.medianCpuMs, static_cast<unsigned long long>(r.samples),
                      static_cast<unsigned long long>(r.gradients), r.samplesPerSecondPerThread / 1e6);
        md << line;
    }
    md << "\nPer-block overhead: view 0 rendered whole, and block by block front to back on one thread (each block\n"
       << "from the exact transparency in front), over the blocks' occupied cells as the services render them, and\n"
       << "over whole blocks; median CPU of " << o.frames << " interleaved frames, with the scene's own effects.\n\n"
       << "| scene | blocks | whole CPU ms | occupied blocks CPU ms | ratio | whole blocks CPU ms | ratio | rays whole / occupied / whole blocks | footprint pixels occupied / whole blocks | N blocks / N whole |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& path : o.scenes) {
        const Scene scene = loadScene(path);
        for (int perAxis : o.blocks) {
            if (perAxis < 1) continue;
            const BlockRow b = measureBlocks(scene, perAxis, o);
            std::printf("%-12s %d^3 blocks: whole %.1f ms, occupied blocks %.1f ms (%.3fx), whole blocks %.1f ms (%.3fx)\n",
                        b.scene.c_str(), perAxis, b.wholeCpuMs, b.occupiedCpuMs, b.occupiedCpuMs / b.wholeCpuMs, b.fullCpuMs,
                        b.fullCpuMs / b.wholeCpuMs);
            json["block_overhead"].push_back({{"scene", b.scene}, {"blocks_per_axis", perAxis}, {"whole_cpu_ms", b.wholeCpuMs},
                                              {"occupied_blocks_cpu_ms", b.occupiedCpuMs}, {"whole_blocks_cpu_ms", b.fullCpuMs},
                                              {"rays_whole", b.wholeRays}, {"rays_occupied_blocks", b.occupiedRays},
                                              {"rays_whole_blocks", b.fullRays}, {"footprint_pixels_occupied", b.occupiedPixels},
                                              {"footprint_pixels_whole_blocks", b.fullPixels}, {"samples_whole", b.samplesWhole},
                                              {"samples_occupied_blocks", b.samplesOccupied}});
            char line[512];
            std::snprintf(line, sizeof line, "| %s | %d^3 | %.1f | %.1f | %.3f | %.1f | %.3f | %llu / %llu / %llu | %llu / %llu | %.5f |\n",
                          b.scene.c_str(), perAxis, b.wholeCpuMs, b.occupiedCpuMs, b.occupiedCpuMs / b.wholeCpuMs, b.fullCpuMs,
                          b.fullCpuMs / b.wholeCpuMs, static_cast<unsigned long long>(b.wholeRays),
                          static_cast<unsigned long long>(b.occupiedRays), static_cast<unsigned long long>(b.fullRays),
                          static_cast<unsigned long long>(b.occupiedPixels), static_cast<unsigned long long>(b.fullPixels),
                          static_cast<double>(b.samplesOccupied) / static_cast<double>(std::max<std::uint64_t>(b.samplesWhole, 1)));
            md << line;
        }
    }
    const double faint = columnMs(1e-9, o.threads), decayed = columnMs(0.05, o.threads);
    json["denormals"] = {{"faint_column_ms", faint}, {"decayed_column_ms", decayed}, {"ratio", decayed / faint}};
    md << "\nDenormals: a column whose transparency decays below 1e-38 (ERT off) takes " << decayed
       << " ms against " << faint << " ms for the same samples kept near T = 1: ratio " << decayed / faint
       << " (the kernel flushes denormals to zero).\n";
    std::printf("denormal column: %.1f ms vs %.1f ms (ratio %.2f)\n", decayed, faint, decayed / faint);
    writeJsonFile(dir / "kernel.json", json);
    std::printf("results -> %s/kernel.{json,csv,md}\n", dir.string().c_str());
}

}  // namespace

void addBenchKernelCommand(CLI::App& app) {
    auto options = std::make_shared<BenchKernelOptions>();
    CLI::App* cmd = app.add_subcommand("bench-kernel",
                                       "Measure the sequential kernel's samples per second per thread, shading off and on");
    cmd->add_option("scenes", options->scenes, "Scene files (default: deploy/scenes/hydrogen.json)")
        ->default_val(std::vector<std::string>{"deploy/scenes/hydrogen.json"});
    cmd->add_option("--threads", options->threads, "Rendering threads (default 1: per-core figures)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--frames", options->frames, "Timed frames per case; the median is reported")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--blocks", options->blocks, "Blocks per axis for the per-block overhead table (default 4 8; 0: none)")
        ->delimiter(',');
    cmd->add_option("--out-dir", options->outDir, "Where to write kernel.{json,csv,md} (default bench/results/<date>)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
