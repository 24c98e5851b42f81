// `ertvr render`: renders a scene and writes the image(s) and the stats file, with the distributed
// pipeline (renderers and compositors over ZeroMQ, the default) or the sequential renderer.
#include "strategy_names.hpp"
#include "commands.hpp"

#include "cli_checks.hpp"

#include "cluster_options.hpp"
#include "launcher.hpp"
#include "image_file.hpp"
#include "process_stats.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

namespace ertvr::cli {
namespace {

struct RenderOptions {
    std::string scene;
    std::string out;
    std::string stats;
    int views = 0;  // 0: all
    bool sequential = false;
    std::string method = "cyclic";
    std::string pngEncoding = "srgb";
    bool compareSequential = false;
    ClusterOptions cluster;  // the distributed methods'; also its threads, the sequential renderer's
};

// One view: FILE. Several: <stem>_<NN><ext>, numbered from 00.
std::filesystem::path viewOutput(const std::filesystem::path& out, int view, int viewCount) {
    if (viewCount == 1) return out;
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "_%02d", view);
    return out.parent_path() / (out.stem().string() + suffix + out.extension().string());
}

struct RenderedView {
    Image image;
    double wallMs;
    std::uint64_t samples;
    nlohmann::json stats;
};

// Renders every view before anything is written, so a failure leaves no image behind; with a
// sequential reference beside a distributed run (`compare`), compares each view with it.
std::vector<RenderedView> renderViews(const std::function<RenderedView(int)>& renderView, int viewCount,
                                      SequentialRenderer* compare, const std::string& label) {
    std::vector<RenderedView> rendered;
    for (int view = 0; view < viewCount; ++view) {
        rendered.push_back(renderView(view));
        RenderedView& r = rendered.back();
        std::printf("view %d: %.1f ms, N = %llu samples", view, r.wallMs, static_cast<unsigned long long>(r.samples));
        if (compare) {
            const FrameResult s = compare->render(view);
            const double ratio = static_cast<double>(r.samples) / static_cast<double>(std::max<std::uint64_t>(s.counters.samples, 1));
            const double diff = maxDifference(r.image, s.image);
            r.stats["sequential"] = {{"samples", s.counters.samples}, {"wall_ms", s.wallMs}, {"max_abs_difference", diff}};
            r.stats["samples_ratio_to_sequential"] = ratio;
            std::printf(", N (%s) / N_sequential = %.4f, max |difference| to sequential = %.2g", label.c_str(), ratio, diff);
        }
        std::printf("\n");
    }
    return rendered;
}

// Writes every view's image (viewOutput names them) and the stats file with the frames and totals.
void writeViews(std::vector<RenderedView>& rendered, const std::filesystem::path& out, const std::array<float, 4>& background,
                PngEncoding encoding, nlohmann::json& stats, const std::filesystem::path& statsPath) {
    const int viewCount = static_cast<int>(rendered.size());
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    if (!statsPath.parent_path().empty()) std::filesystem::create_directories(statsPath.parent_path());
    nlohmann::json frames = nlohmann::json::array();
    double totalMs = 0;
    std::uint64_t totalSamples = 0;
    for (int view = 0; view < viewCount; ++view) {
        RenderedView& r = rendered[static_cast<std::size_t>(view)];
        const std::filesystem::path file = viewOutput(out, view, viewCount);
        writeImage(r.image, file, background, encoding);
        r.stats["output"] = file.string();
        frames.push_back(r.stats);
        totalMs += r.wallMs;
        totalSamples += r.samples;
        std::printf("-> %s\n", file.string().c_str());
    }
    stats["frames"] = frames;
    stats["totals"] = {{"frames", viewCount}, {"wall_ms", totalMs}, {"samples", totalSamples}};
    writeJsonFile(statsPath, stats);
    std::printf("stats -> %s\n", statsPath.string().c_str());
}

void run(const RenderOptions& o) {
    const auto setupStart = std::chrono::steady_clock::now();
    Scene scene = loadScene(o.scene);
    const int viewCount = o.views > 0 ? std::min<int>(o.views, static_cast<int>(scene.camera.views.size()))
                                      : static_cast<int>(scene.camera.views.size());
    const std::filesystem::path out = o.out.empty() ? std::filesystem::path("out") / (scene.source.stem().string() + ".png")
                                                    : std::filesystem::path(o.out);
    const std::string ext = out.extension().string();
    if (ext != ".png" && ext != ".exr")
        throw std::invalid_argument("--out: expected a file name ending in .png or .exr, got '" + out.string() + "'");
    const std::filesystem::path statsPath =
        o.stats.empty() ? out.parent_path() / (out.stem().string() + ".stats.json") : std::filesystem::path(o.stats);
    const PngEncoding encoding = o.pngEncoding == "linear" ? PngEncoding::Linear : PngEncoding::Srgb;
    const int threads = o.cluster.threads > 0 ? o.cluster.threads : defaultThreads();
    const bool distributed = !o.sequential && o.method != "sequential";
    const proto::Method method = distributed ? proto::parseName<proto::Method>(o.method).value() : proto::Method::Cyclic;
    const proto::ErtMode ert = o.cluster.frame.ert;

    nlohmann::json stats;
    stats["ertvr_stats_version"] = kStatsVersion;
    stats["scene_file"] = scene.source.string();
    stats["scene"] = scene.echo;
    stats["image"] = {{"width", scene.image.width}, {"height", scene.image.height}, {"png_encoding", o.pngEncoding}};

    // The sequential renderer: the method itself, or the reference a distributed run is compared with.
    // With --ert none the reference renders without ERT too.
    Scene reference = scene;
    if (ert == proto::ErtMode::None) reference.render.ertThreshold = 1.0;
    std::unique_ptr<SequentialRenderer> sequential;
    if (!distributed || o.compareSequential) {
        Volume volume = loadVolume(reference.volume);
        stats["volume"] = {{"dims", volume.dims}, {"spacing", volume.spacing}, {"source_type", std::string(toString(volume.sourceType))}};
        sequential = std::make_unique<SequentialRenderer>(reference, std::move(volume), threads);
        stats["macrocells"] = {{"size", sequential->grid().cellSize()},
                               {"cells", sequential->grid().cells()},
                               {"empty", sequential->grid().emptyCellCount()}};
    }

    std::unique_ptr<launcher::Run> session;
    std::function<RenderedView(int)> renderView;
    if (distributed) {
        ClusterOptions c = o.cluster;
        c.frame.method = method;
        session = startDistributed(c, scene);
        launcher::Launcher* pipeline = &session->launcher();
        std::printf("%s", pipeline->assignmentText().c_str());
        stats["method"] = o.method;
        stats["ert"] = proto::nameOf(ert);
        stats["cluster"] = pipeline->setupStats();
        stats["cluster"]["mode"] = o.cluster.cluster.empty() ? "local" : "cluster";
        renderView = [pipeline](int view) {
            launcher::Frame f = pipeline->render(view);
            return RenderedView{std::move(f.image), f.wallMs, f.samples, launcher::toJson(f.report)};
        };
    } else {
        stats["method"] = "sequential";
        stats["threads"] = threads;
        stats["volume"]["brick_bytes"] = sequential->brick().bytes();
        renderView = [&](int view) {
            const double cpuBefore = service::cpuMilliseconds();
            FrameResult f = sequential->render(view);
            nlohmann::json entry = countersJson(f.counters);
            entry["view"] = view;
            entry["wall_ms"] = f.wallMs;
            // All rendering threads' CPU: unlike the wall time, not inflated by other programs.
            entry["cpu_ms"] = service::cpuMilliseconds() - cpuBefore;
            return RenderedView{std::move(f.image), f.wallMs, f.counters.samples, std::move(entry)};
        };
    }
    stats["setup_ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - setupStart).count();

    // SRC and SRCLB never share transparency: their ERT is local unless it is off.
    const std::string label = method == proto::Method::Cyclic ? std::string(proto::nameOf(ert))
                              : ert == proto::ErtMode::None     ? o.method + ", none"
                                                                : o.method + ", local";
    std::vector<RenderedView> rendered =
        renderViews(renderView, viewCount, distributed ? sequential.get() : nullptr, label);
    writeViews(rendered, out, scene.image.background, encoding, stats, statsPath);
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
        ->check(service::integerAtLeast(1));
    cmd->add_option("--threads", options->cluster.threads,
                    "Rendering threads: of the sequential renderer (default all cores), or of each renderer process "
                    "(default 1)")
        ->check(service::integerAtLeast(1));
    cmd->add_flag("--sequential", options->sequential,
                  "Use the sequential ray caster in this process (the reference; same as --method sequential)");
    cmd->add_option("--method", options->method,
                    "cyclic (the paper: block-cyclic decomposition, compositors, global ERT; the default), src "
                    "(block-block decomposition, local ERT, binary-swap compositing), srclb (src with marginal "
                    "regions that move per viewpoint to balance the render times), sequential")
        ->check(CLI::IsMember([] {
            std::vector<std::string> methods = proto::allNames<proto::Method>();
            methods.push_back("sequential");  // not a protocol method: no services at all
            return methods;
        }()));
    cmd->add_option("--margin", options->cluster.marginVoxels, "srclb: the marginal region in voxels (default 16)")
        ->check(service::integerAtLeast(0));
    cmd->add_option("--png-encoding", options->pngEncoding,
                    "How PNG stores linear colour: srgb (default) or linear (as VTK and ParaView write it)")
        ->check(CLI::IsMember({"srgb", "linear"}));
    addClusterOptions(*cmd, options->cluster);
    cmd->add_flag("--compare-sequential", options->compareSequential,
                  "Also render each view sequentially here and report N / N_sequential and the largest difference");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
