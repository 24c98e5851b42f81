// `ertvr soak`: renders many frames through the distributed pipeline with a camera that orbits the
// volume, and records what a long run does to the processes: the resident memory of the launcher and
// of every renderer and compositor (VmRSS and VmHWM from /proc/PID/status) once warm and at the end,
// the frame time percentiles, and any error. Writes a JSON file and a readable .md beside it.
#include "lab_commands.hpp"

#include "launcher.hpp"
#include "run.hpp"
#include "machine_info.hpp"
#include "render_stats.hpp"
#include "scene.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr::cli {
namespace {

// Growth of resident memory above which the soak counts as leaking (issue 7: under 5 percent).
constexpr double kRssGrowthGoalPercent = 5.0;

struct SoakOptions {
    std::string scene;
    int frames = 0;
    int warmup = 10;
    int turnFrames = 360;
    int renderers = 2, compositors = 1;
    std::string blocks = "4x4x4", tiles = "8x8";
    int width = 0, height = 0;  // 0: the scene's
    int timeout = 60;
    std::string out;
};

struct Memory {
    std::uint64_t rssBytes = 0, hwmBytes = 0;  // VmRSS, VmHWM
};

// VmRSS and VmHWM of a process; throws when it is gone.
Memory readMemory(pid_t pid) {
    const std::string path = "/proc/" + std::to_string(pid) + "/status";
    std::ifstream status(path);
    if (!status) throw std::runtime_error(path + ": cannot read (the process is gone)");
    Memory m;
    std::string line;
    while (std::getline(status, line)) {
        if (line.rfind("VmRSS:", 0) == 0) m.rssBytes = std::stoull(line.substr(6)) * 1024u;  // in kB
        if (line.rfind("VmHWM:", 0) == 0) m.hwmBytes = std::stoull(line.substr(6)) * 1024u;
    }
    return m;
}

// The 1-minute load average (/proc/loadavg): frame times mean little on a machine busy with other work.
double loadAverage() {
    std::ifstream in("/proc/loadavg");
    double load = -1;
    in >> load;
    return load;
}

struct Process {
    std::string role;
    int rank = 0;
    pid_t pid = -1;
    Memory start, end;
};

// Rotates `v` by `angle` radians about the unit axis `k` (Rodrigues).
Vec3 rotate(Vec3 v, Vec3 k, double angle) {
    return v * std::cos(angle) + cross(k, v) * std::sin(angle) + k * (dot(k, v) * (1 - std::cos(angle)));
}

// The first view turned about the volume by 360 degrees every `turnFrames` frames: an orbit view's
// azimuth moves; a look-at view's eye turns about the centre around the camera's up vector.
std::vector<ViewSpec> orbitViews(const CameraSpec& camera, int frames, int turnFrames) {
    const ViewSpec& first = camera.views.front();
    std::vector<ViewSpec> views(static_cast<std::size_t>(frames), first);
    for (int i = 0; i < frames; ++i) {
        const double degrees = 360.0 * i / turnFrames;
        ViewSpec& v = views[static_cast<std::size_t>(i)];
        if (first.kind == ViewSpec::Kind::Orbit) {
            v.azimuthDeg = first.azimuthDeg + degrees;
        } else {
            v.eye = first.center + rotate(first.eye - first.center, normalize(camera.up), degrees * std::numbers::pi / 180);
        }
    }
    return views;
}

// Nearest-rank percentile of sorted values.
double percentile(const std::vector<double>& sorted, double p) {
    if (sorted.empty()) return 0;
    const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
    return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

double growthPercent(std::uint64_t start, std::uint64_t end) {
    return start == 0 ? 0.0 : 100.0 * (static_cast<double>(end) - static_cast<double>(start)) / static_cast<double>(start);
}

std::string mib(std::uint64_t bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f", static_cast<double>(bytes) / (1024.0 * 1024.0));
    return text;
}

std::string fixed(double value, int digits) {
    char text[32];
    std::snprintf(text, sizeof text, "%.*f", digits, value);
    return text;
}

void writeReport(const std::filesystem::path& file, const nlohmann::json& r) {
    std::ofstream md(file);
    const auto& times = r["frame_ms"];
    md << "# Soak: " << r["frames_rendered"].get<int>() << " frames of " << r["scene_file"].get<std::string>() << "\n\n";
    md << r["image"][0].get<int>() << " x " << r["image"][1].get<int>() << " pixels, " << r["renderers"].get<int>()
       << " renderers, " << r["compositors"].get<int>() << " compositor(s), blocks " << r["blocks"].get<std::string>()
       << ", tiles " << r["tiles"].get<std::string>() << "; the camera turns 360 degrees every "
       << r["turn_frames"].get<int>() << " frames. " << r["machine"]["cpu"].get<std::string>() << ", "
       << r["date"].get<std::string>() << ", commit " << r["commit"].get<std::string>() << ", "
       << fixed(r["duration_s"].get<double>(), 0) << " s; 1-minute load average " << fixed(r["load_average"][0], 2)
       << " at the start, " << fixed(r["load_average"][1], 2) << " at the end, on " << r["machine"]["hardware_threads"]
       << " hardware threads.\n\n";
    md << "Command: `" << r["command"].get<std::string>() << "`\n\n";
    md << "## Resident memory\n\nStart: after frame " << r["warmup_frames"].get<int>() << " (warm); end: after frame "
       << r["frames_rendered"].get<int>() << ". VmRSS is the current resident set, VmHWM its peak.\n\n";
    md << "| process | pid | VmRSS start (MiB) | VmRSS end (MiB) | growth | VmHWM start (MiB) | VmHWM end (MiB) | growth |\n";
    md << "|---|---|---|---|---|---|---|---|\n";
    for (const auto& p : r["processes"])
        md << "| " << p["role"].get<std::string>() << " " << p["rank"].get<int>() << " | " << p["pid"].get<int>() << " | "
           << mib(p["start"]["rss_bytes"]) << " | " << mib(p["end"]["rss_bytes"]) << " | "
           << fixed(p["rss_growth_percent"].get<double>(), 2) << " % | " << mib(p["start"]["hwm_bytes"]) << " | "
           << mib(p["end"]["hwm_bytes"]) << " | " << fixed(p["hwm_growth_percent"].get<double>(), 2) << " % |\n";
    md << "\nLargest VmRSS growth: " << fixed(r["max_rss_growth_percent"].get<double>(), 2) << " % (goal: under "
       << fixed(kRssGrowthGoalPercent, 0) << " %: " << (r["rss_goal_met"].get<bool>() ? "met" : "NOT met") << ").\n\n";
    md << "VmRSS (MiB) along the run:\n\n| after frame |";
    for (const auto& p : r["processes"]) md << " " << p["role"].get<std::string>() << " " << p["rank"].get<int>() << " |";
    md << "\n|---|";
    for (std::size_t i = 0; i < r["processes"].size(); ++i) md << "---|";
    md << "\n";
    for (const auto& sample : r["rss_timeline"]) {
        md << "| " << sample["frame"].get<int>() << " |";
        for (const auto& bytes : sample["rss_bytes"]) md << " " << mib(bytes) << " |";
        md << "\n";
    }
    md << "\n## Frame times\n\nOver the " << times["count"].get<int>() << " frames after the warm-up (ms):\n\n";
    md << "| p50 | p90 | p99 | max | mean |\n|---|---|---|---|---|\n";
    md << "| " << fixed(times["p50"], 2) << " | " << fixed(times["p90"], 2) << " | " << fixed(times["p99"], 2) << " | "
       << fixed(times["max"], 2) << " | " << fixed(times["mean"], 2) << " |\n\n";
    md << "## Errors and recoveries\n\n" << r["errors"].size() << " errors, " << r["recoveries"].get<int>()
       << " recoveries from a lost service.\n";
    for (const auto& e : r["errors"])
        md << "- frame " << e["frame"].get<int>() << ": " << e["message"].get<std::string>() << "\n";
    md << "\nThe first view rendered again after the last frame differs from frame 0 by at most "
       << r["repeat_first_view_max_abs_difference"].get<double>()
       << " (global ERT reads transparency as it comes, so a repeat may differ within the ERT bound).\n";
}

// The options as a command that repeats the run.
std::string commandLine(const SoakOptions& o, const Scene& scene) {
    std::string text = "ertvr soak " + o.scene + " --frames " + std::to_string(o.frames) + " --warmup " +
                       std::to_string(o.warmup) + " --turn-frames " + std::to_string(o.turnFrames) + " --renderers " +
                       std::to_string(o.renderers) + " --compositors " + std::to_string(o.compositors) + " --blocks " +
                       o.blocks + " --tiles " + o.tiles + " --width " + std::to_string(scene.image.width) +
                       " --height " + std::to_string(scene.image.height);
    return o.out.empty() ? text : text + " --out " + o.out;
}

// What the frames of a soak measured, up to the first failed frame.
struct SoakFrames {
    std::vector<double> frameMs;  // after the warm-up
    nlohmann::json timeline = nlohmann::json::array();
    nlohmann::json errors = nlohmann::json::array();
    int recoveries = 0, rendered = 0;
    double repeatDifference = -1;
};

// Renders o.frames frames (then the first view again), sampling every process's memory 20 times
// (each Process's start after the warm-up, its end at the last sample); a failed frame stops it.
SoakFrames soakFrames(const SoakOptions& o, launcher::Launcher& pipeline, std::vector<Process>& processes) {
    SoakFrames run;
    const int samples = 20;
    const int sampleEvery = std::max(1, o.frames / samples);
    const auto sample = [&](int frame) {
        nlohmann::json rss = nlohmann::json::array();
        for (Process& p : processes) {
            p.end = readMemory(p.pid);
            rss.push_back(p.end.rssBytes);
        }
        run.timeline.push_back({{"frame", frame}, {"rss_bytes", rss}});
    };
    run.frameMs.reserve(static_cast<std::size_t>(o.frames));
    int& rendered = run.rendered;
    Image firstImage;
    try {
        for (int frame = 0; frame < o.frames; ++frame) {
            launcher::Frame f = pipeline.render(frame);
            ++rendered;
            run.recoveries += static_cast<int>(f.report.recoveries.size());
            if (frame == 0) firstImage = std::move(f.image);
            if (frame >= o.warmup) run.frameMs.push_back(f.wallMs);
            if (rendered == o.warmup) {
                for (Process& p : processes) p.start = readMemory(p.pid);
            }
            if (rendered % sampleEvery == 0 || rendered == o.frames) sample(rendered);
            if (rendered % 100 == 0) std::printf("  frame %d: %.1f ms\n", rendered, f.wallMs);
        }
        const launcher::Frame again = pipeline.render(o.frames);
        run.repeatDifference = maxDifference(again.image, firstImage);
    } catch (const std::exception& e) {
        // The pipeline's state after a failed frame is unknown: stop, and keep what was measured.
        run.errors.push_back({{"frame", rendered}, {"message", e.what()}});
        std::fprintf(stderr, "ertvr soak: frame %d failed: %s; stopping\n", rendered, e.what());
        if (rendered >= o.warmup) {
            try {
                sample(rendered);
            } catch (const std::exception&) {
                // A lost process has no memory to read; the error above says why.
            }
        }
    }
    return run;
}

// The scene at the asked image size, with one view per frame, and one more: the first view again,
// rendered after the last frame.
Scene soakScene(const SoakOptions& o) {
    const Scene original = loadScene(o.scene);
    nlohmann::json json = original.echo;
    if (o.width > 0) json["image"]["width"] = o.width;
    if (o.height > 0) json["image"]["height"] = o.height;
    Scene scene = parseScene(json, original.source.parent_path(), original.source.string());
    scene.source = original.source;
    scene.camera.views = orbitViews(original.camera, o.frames, o.turnFrames);
    scene.camera.views.push_back(scene.camera.views.front());
    return scene;
}

void run(const SoakOptions& o) {
    const auto startTime = std::chrono::steady_clock::now();
    const double loadAtStart = loadAverage();
    if (o.warmup >= o.frames)
        throw std::invalid_argument("--warmup: " + std::to_string(o.warmup) + " frames leave none of the " +
                                    std::to_string(o.frames) + " to measure; need --frames > --warmup");
    const std::filesystem::path out = o.out.empty() ? std::filesystem::path("bench/results") / today() / "soak.json"
                                                    : std::filesystem::path(o.out);
    if (out.extension() != ".json")
        throw std::invalid_argument("--out: expected a file name ending in .json, got '" + out.string() + "'");
    std::filesystem::path report = out;
    report.replace_extension(".md");

    const Scene scene = soakScene(o);

    launcher::Options d;
    d.blocks = parseDims(o.blocks, "--blocks");
    d.tiles = parseDimsPair(o.tiles, "--tiles");
    d.timeout = std::chrono::seconds(o.timeout);
    const long long blockCount = 1LL * d.blocks[0] * d.blocks[1] * d.blocks[2];
    if (blockCount < o.renderers)
        throw std::invalid_argument("--blocks: " + std::to_string(blockCount) + " blocks for " +
                                    std::to_string(o.renderers) + " renderers; need v >= r");
    launcher::Run pipeline(scene, launcher::LocalServices{o.renderers, o.compositors, "warn", std::chrono::seconds(o.timeout * 5)},
                           d, service::Logger("ertvr-soak", service::LogLevel::Warn));
    const launcher::LocalCluster& cluster = *pipeline.local();

    std::vector<Process> processes{{"launcher", 0, getpid(), {}, {}}};
    for (std::size_t i = 0; i < cluster.renderers().size(); ++i)
        processes.push_back({"renderer", static_cast<int>(i), cluster.renderers()[i].pid, {}, {}});
    for (std::size_t i = 0; i < cluster.compositors().size(); ++i)
        processes.push_back({"compositor", static_cast<int>(i), cluster.compositors()[i].pid, {}, {}});
    std::printf("soak: %d frames of %s at %d x %d, %d renderers, %d compositors\n", o.frames, o.scene.c_str(),
                scene.image.width, scene.image.height, o.renderers, o.compositors);
    SoakFrames run = soakFrames(o, pipeline.launcher(), processes);
    const nlohmann::json& errors = run.errors;
    const int rendered = run.rendered;
    nlohmann::json procs = nlohmann::json::array();
    double maxGrowth = 0;
    for (const Process& p : processes) {
        const double growth = growthPercent(p.start.rssBytes, p.end.rssBytes);
        maxGrowth = std::max(maxGrowth, growth);
        procs.push_back({{"role", p.role}, {"rank", p.rank}, {"pid", p.pid},
                         {"start", {{"rss_bytes", p.start.rssBytes}, {"hwm_bytes", p.start.hwmBytes}}},
                         {"end", {{"rss_bytes", p.end.rssBytes}, {"hwm_bytes", p.end.hwmBytes}}},
                         {"rss_growth_percent", growth},
                         {"hwm_growth_percent", growthPercent(p.start.hwmBytes, p.end.hwmBytes)}});
    }
    std::vector<double> sorted = run.frameMs;
    std::sort(sorted.begin(), sorted.end());
    double sum = 0;
    for (double t : sorted) sum += t;
    nlohmann::json result{
        {"ertvr_soak_version", 1},
        {"command", commandLine(o, scene)},
        {"scene_file", scene.source.string()},
        {"scene", scene.echo},
        {"frames", o.frames},
        {"frames_rendered", rendered},
        {"warmup_frames", o.warmup},
        {"turn_frames", o.turnFrames},
        {"image", {scene.image.width, scene.image.height}},
        {"renderers", o.renderers},
        {"compositors", o.compositors},
        {"blocks", o.blocks},
        {"tiles", o.tiles},
        {"machine", machineJson()},
        {"date", today()},
        {"commit", sourceCommit()},
        {"processes", procs},
        {"max_rss_growth_percent", maxGrowth},
        {"rss_goal_percent", kRssGrowthGoalPercent},
        {"rss_goal_met", maxGrowth < kRssGrowthGoalPercent},
        {"rss_timeline", run.timeline},
        {"frame_ms",
         {{"count", sorted.size()},
          {"p50", percentile(sorted, 50)},
          {"p90", percentile(sorted, 90)},
          {"p99", percentile(sorted, 99)},
          {"max", sorted.empty() ? 0.0 : sorted.back()},
          {"mean", sorted.empty() ? 0.0 : sum / static_cast<double>(sorted.size())}}},
        {"errors", errors},
        {"error_count", errors.size()},
        {"recoveries", run.recoveries},
        {"repeat_first_view_max_abs_difference", run.repeatDifference},
        {"load_average", {loadAtStart, loadAverage()}},
        {"duration_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - startTime).count()}};
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    writeJsonFile(out, result);
    writeReport(report, result);
    std::printf("frame ms p50 %.2f p90 %.2f p99 %.2f max %.2f; largest VmRSS growth %.2f %%; %zu errors\n",
                percentile(sorted, 50), percentile(sorted, 90), percentile(sorted, 99),
                sorted.empty() ? 0.0 : sorted.back(), maxGrowth, errors.size());
    std::printf("-> %s, %s\n", out.string().c_str(), report.string().c_str());
    if (!errors.empty())
        throw std::runtime_error("soak stopped at frame " + std::to_string(rendered) + ": " +
                                 errors[0]["message"].get<std::string>() + " (results so far in " + out.string() + ")");
}

}  // namespace

void addSoakCommand(CLI::App& app) {
    auto options = std::make_shared<SoakOptions>();
    CLI::App* cmd = app.add_subcommand(
        "soak", "Render many frames with an orbiting camera through the distributed pipeline; record every process's "
                "memory, the frame times and any error (JSON and .md)");
    cmd->add_option("scene", options->scene, "Scene file; its first view is where the orbit starts")->required();
    cmd->add_option("--frames", options->frames, "Frames to render")->required()->check(CLI::Range(1, 10000000));
    cmd->add_option("--warmup", options->warmup,
                    "Frames before the start memory is read (default 10); frame times count after them")
        ->check(CLI::Range(1, 10000000));
    cmd->add_option("--turn-frames", options->turnFrames, "Frames per full turn of the camera (default 360)")
        ->check(CLI::Range(1, 10000000));
    cmd->add_option("--renderers", options->renderers, "Renderer processes r (default 2)")->check(CLI::Range(1, 4096));
    cmd->add_option("--compositors", options->compositors, "Compositor processes c (default 1)")->check(CLI::Range(1, 4096));
    cmd->add_option("--blocks", options->blocks, "Volume blocks VXxVYxVZ (default 4x4x4)");
    cmd->add_option("--tiles", options->tiles, "Screen tiles SXxSY (default 8x8)");
    cmd->add_option("--width", options->width, "Image width (default the scene's)")->check(CLI::Range(1, 16384));
    cmd->add_option("--height", options->height, "Image height (default the scene's)")->check(CLI::Range(1, 16384));
    cmd->add_option("--timeout", options->timeout, "Seconds to wait for any answer from a service (default 60)")
        ->check(CLI::Range(1, 86400));
    cmd->add_option("--out", options->out,
                    "Results file (.json; the report goes beside it as .md). Default bench/results/<date>/soak.json");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
