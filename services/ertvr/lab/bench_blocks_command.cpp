// `ertvr bench-blocks`: what cutting the volume into blocks costs a distributed renderer's kernel,
// measured in one process so that no messaging or scheduling is in it; written as JSON and a
// Markdown table with the machine, date and commit.
#include "bench_statistics.hpp"
#include "cli_checks.hpp"
#include "lab_commands.hpp"

#include "block_grid.hpp"
#include "frame_plan.hpp"
#include "machine_info.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

namespace ertvr::cli {
namespace {

struct BenchBlocksOptions {
    std::vector<std::string> scenes;
    std::vector<int> blocks{4, 8};
    int frames = 5;
    std::string outDir;
};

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

BlockRow measureBlocks(const Scene& scene, int perAxis, const BenchBlocksOptions& o) {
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

void run(const BenchBlocksOptions& o) {
    const std::filesystem::path dir = o.outDir.empty() ? std::filesystem::path("bench/results") / today() : std::filesystem::path(o.outDir);
    std::filesystem::create_directories(dir);
    nlohmann::json machine = machineJson();
    machine["date"] = today();
    nlohmann::json json{{"machine", machine}, {"frames", o.frames}, {"commit", sourceCommit()}};
    std::ofstream md(dir / "blocks.md");
    md << "# Per-block overhead of the kernel\n\nMachine: " << cpuModel() << "; date " << today() << "; commit " << sourceCommit() << ".\n\nPer-block overhead: view 0 rendered whole, and block by block front to back on one thread (each block\n"
       << "from the exact transparency in front), over the blocks' occupied cells as the services render them, and\n"
       << "over whole blocks; median CPU of " << o.frames << " interleaved frames, with the scene's own effects.\n\n"
       << "| scene | blocks | whole CPU ms | occupied blocks CPU ms | ratio | whole blocks CPU ms | ratio | rays whole / occupied / whole blocks | footprint pixels occupied / whole blocks | N blocks / N whole |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& path : o.scenes) {
        const Scene scene = loadScene(path);
        for (int perAxis : o.blocks) {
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
    writeJsonFile(dir / "blocks.json", json);
    std::printf("results -> %s/blocks.{json,md}\n", dir.string().c_str());
}

}  // namespace

void addBenchBlocksCommand(CLI::App& app) {
    auto options = std::make_shared<BenchBlocksOptions>();
    CLI::App* cmd = app.add_subcommand("bench-blocks",
                                       "Measure the kernel's per-block overhead: a frame whole against block by block");
    cmd->add_option("scenes", options->scenes, "Scene files (default: deploy/scenes/hydrogen.json)")
        ->default_val(std::vector<std::string>{"deploy/scenes/hydrogen.json"});
    cmd->add_option("--blocks", options->blocks, "Blocks per axis, one table row each (default 4,8)")
        ->delimiter(',')
        ->check(service::integerAtLeast(1));
    cmd->add_option("--frames", options->frames, "Timed frames per case, interleaved; the median is reported")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--out-dir", options->outDir, "Where to write blocks.{json,md} (default bench/results/<date>)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
