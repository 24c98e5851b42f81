// `ertvr bench-kernel`: throughput of the sequential kernel (samples per second per thread) on
// scenes, with shading off and on, written as JSON, CSV and a Markdown table with the machine and date.
#include "cli_checks.hpp"
#include "bench_statistics.hpp"
#include "lab_commands.hpp"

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
    std::string outDir;
};

struct Row {
    std::string scene;
    bool shading;
    double medianMs, medianCpuMs;
    std::uint64_t samples, gradients;
    double samplesPerSecondPerThread;
};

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
    cmd->add_option("--out-dir", options->outDir, "Where to write kernel.{json,csv,md} (default bench/results/<date>)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
