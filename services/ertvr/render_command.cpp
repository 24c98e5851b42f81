// `ertvr render`: renders a scene and writes the image(s) and the stats file.
#include "commands.hpp"

#include "image.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

namespace ertvr::cli {
namespace {

struct RenderOptions {
    std::string scene;
    std::string out;
    std::string stats;
    int views = 0;  // 0: all
    int threads = 0;
    bool sequential = false;
    std::string pngEncoding = "srgb";
};

// One view: FILE. Several: <stem>_<NN><ext>, numbered from 00.
std::filesystem::path viewOutput(const std::filesystem::path& out, int view, int viewCount) {
    if (viewCount == 1) return out;
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "_%02d", view);
    return out.parent_path() / (out.stem().string() + suffix + out.extension().string());
}

void run(const RenderOptions& o) {
    const auto setupStart = std::chrono::steady_clock::now();
    const Scene scene = loadScene(o.scene);
    const int viewCount = o.views > 0 ? std::min<int>(o.views, static_cast<int>(scene.camera.views.size()))
                                      : static_cast<int>(scene.camera.views.size());
    const std::filesystem::path out = o.out.empty() ? std::filesystem::path("out") / (scene.source.stem().string() + ".png")
                                                    : std::filesystem::path(o.out);
    const std::string ext = out.extension().string();
    if (ext != ".png" && ext != ".exr")
        throw std::invalid_argument("--out: expected a file name ending in .png or .exr, got '" + out.string() + "'");
    const std::filesystem::path statsPath =
        o.stats.empty() ? out.parent_path() / (out.stem().string() + ".stats.json") : std::filesystem::path(o.stats);
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    if (!statsPath.parent_path().empty()) std::filesystem::create_directories(statsPath.parent_path());
    const PngEncoding encoding = o.pngEncoding == "linear" ? PngEncoding::Linear : PngEncoding::Srgb;
    const int threads = o.threads > 0 ? o.threads : defaultThreads();

    Volume volume = loadVolume(scene.volume);
    const std::array<int, 3> dims = volume.dims;
    const std::array<double, 3> spacing = volume.spacing;
    const std::string sourceType(toString(volume.sourceType));
    SequentialRenderer renderer(scene, std::move(volume), threads);
    const double setupMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - setupStart).count();

    nlohmann::json frames = nlohmann::json::array();
    RenderCounters total;
    double totalMs = 0;
    for (int view = 0; view < viewCount; ++view) {
        const FrameResult frame = renderer.render(view);
        const std::filesystem::path file = viewOutput(out, view, viewCount);
        writeImage(frame.image, file, scene.image.background, encoding);
        nlohmann::json entry = countersJson(frame.counters);
        entry["view"] = view;
        entry["wall_ms"] = frame.wallMs;
        entry["output"] = file.string();
        frames.push_back(entry);
        total += frame.counters;
        totalMs += frame.wallMs;
        std::printf("view %d: %.1f ms, N = %llu samples, %llu skipped (empty), %llu rays terminated early -> %s\n", view,
                    frame.wallMs, static_cast<unsigned long long>(frame.counters.samples),
                    static_cast<unsigned long long>(frame.counters.samplesSkippedEmpty),
                    static_cast<unsigned long long>(frame.counters.raysTerminatedEarly), file.string().c_str());
    }

    nlohmann::json stats;
    stats["ertvr_stats_version"] = kStatsVersion;
    stats["method"] = "sequential";
    stats["scene_file"] = scene.source.string();
    stats["scene"] = scene.echo;
    stats["volume"] = {{"dims", dims},
                       {"spacing", spacing},
                       {"source_type", sourceType},
                       {"brick_bytes", renderer.brick().bytes()}};
    stats["image"] = {{"width", scene.image.width}, {"height", scene.image.height}, {"png_encoding", o.pngEncoding}};
    stats["macrocells"] = {{"size", renderer.grid().cellSize()},
                           {"cells", renderer.grid().cells()},
                           {"empty", renderer.grid().emptyCellCount()}};
    stats["threads"] = threads;
    stats["setup_ms"] = setupMs;
    stats["frames"] = frames;
    nlohmann::json totals = countersJson(total);
    totals["frames"] = viewCount;
    totals["wall_ms"] = totalMs;
    stats["totals"] = totals;
    writeJsonFile(statsPath, stats);
    std::printf("stats -> %s\n", statsPath.string().c_str());
}

}  // namespace

void addRenderCommand(CLI::App& app) {
    auto options = std::make_shared<RenderOptions>();
    CLI::App* cmd = app.add_subcommand("render", "Render a scene file to an image (PNG or EXR) and a stats file");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--out", options->out,
                    "Image file, .png (8-bit, over the background) or .exr (float premultiplied RGBA). With several "
                    "views, <stem>_<NN><ext> per view. Default out/<scene name>.png");
    cmd->add_option("--stats", options->stats, "Stats file (JSON). Default <out stem>.stats.json beside the image");
    cmd->add_option("--views", options->views, "Render only the first K views of the scene (default all)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--threads", options->threads, "Rendering threads (default: all cores)")->check(CLI::PositiveNumber);
    cmd->add_flag("--sequential", options->sequential, "Use the sequential ray caster (the reference renderer)");
    cmd->add_option("--png-encoding", options->pngEncoding,
                    "How PNG stores linear colour: srgb (default) or linear (as VTK and ParaView write it)")
        ->check(CLI::IsMember({"srgb", "linear"}));
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
