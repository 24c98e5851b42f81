// `ertvr accuracy`: what each knob costs in accuracy and what it buys in time. Renders a reference
// (float64 accumulation, step 1/8 voxel, ERT off, trilinear) with the sequential renderer, then sweeps
// one knob at a time away from the scene's settings and reports, per setting, the error against the
// reference on linear premultiplied RGBA (RMSE, max abs, PSNR), N, and the median wall and CPU time of
// a frame; beside it the knob's own error, from a frame with only that knob changed (see Variant).
// All settings are built at once and rendered in turn, frame after frame, so machine noise hits them
// alike. The distributed knobs (block count v, tile count s, subimage transport precision) run the
// block-cyclic pipeline with global ERT on local services. Writes accuracy.csv, accuracy.json and a
// false-colour diff-<knob>.png for the worst setting of each knob; bench/accuracy_report.py then
// writes accuracy.md and pareto.png.
#include "cli_checks.hpp"
#include "bench_statistics.hpp"
#include "lab_commands.hpp"

#include "launcher.hpp"
#include "image_file.hpp"
#include "run.hpp"
#include "machine_info.hpp"
#include "process_stats.hpp"
#include "macrocell_grid.hpp"
#include "pixel_encoding.hpp"
#include "render_stats.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr::cli {
namespace {

namespace fs = std::filesystem;

struct AccuracyOptions {
    std::string scene;
    std::string out;
    int frames = 3;
    int threads = 0;  // 0: all cores
    bool quick = false;
    bool noDistributed = false;
};

// The distributed pipeline's fixed part: ertvr render's defaults.
constexpr int kRenderers = 3, kCompositors = 1;

// ------------------------------------------------------------------------------------------ errors

struct ErrorMeasures {
    double rmse = 0, maxAbs = 0;
};

// Over every channel of every pixel (premultiplied linear RGBA, alpha included).
ErrorMeasures compare(const Image& image, const Image& reference) {
    const double maxAbs = maxDifference(image, reference);  // also refuses images of different sizes
    double sum = 0;
    for (std::size_t i = 0; i < image.rgba.size(); ++i) {
        const double d = static_cast<double>(image.rgba[i]) - reference.rgba[i];
        sum += d * d;
    }
    return {std::sqrt(sum / static_cast<double>(std::max<std::size_t>(image.rgba.size(), 1))), maxAbs};
}

// Peak signal 1 (the range of a channel): +inf for identical images.
double psnrDb(double rmse) {
    return rmse > 0 ? -20.0 * std::log10(rmse) : std::numeric_limits<double>::infinity();
}

// A perceptually ordered ramp (black, purple, red, orange, pale yellow; close to matplotlib's
// "inferno") for t in [0, 1]; linear RGB, written to PNG as is.
std::array<float, 3> falseColour(double t) {
    static constexpr std::array<std::array<float, 3>, 5> kRamp{{{0.0f, 0.0f, 0.02f},
                                                                {0.34f, 0.06f, 0.43f},
                                                                {0.73f, 0.21f, 0.33f},
                                                                {0.98f, 0.55f, 0.04f},
                                                                {0.99f, 1.0f, 0.64f}}};
    const double x = std::clamp(t, 0.0, 1.0) * (kRamp.size() - 1);
    const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(x), kRamp.size() - 2);
    const float f = static_cast<float>(x - i);
    std::array<float, 3> c{};
    for (int k = 0; k < 3; ++k) c[k] = kRamp[i][k] + f * (kRamp[i + 1][k] - kRamp[i][k]);
    return c;
}

// Per pixel the largest channel difference, mapped linearly from 0 (black) to `scale` (pale yellow).
Image differenceImage(const Image& image, const Image& reference, double scale) {
    Image out(image.width, image.height);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            double d = 0;
            for (int k = 0; k < 4; ++k)
                d = std::max(d, std::abs(static_cast<double>(image.at(x, y)[k]) - reference.at(x, y)[k]));
            const std::array<float, 3> c = falseColour(scale > 0 ? d / scale : 0.0);
            float* p = out.at(x, y);
            p[0] = c[0];
            p[1] = c[1];
            p[2] = c[2];
            p[3] = 1.0f;
        }
    return out;
}

// ------------------------------------------------------------------------------------ the settings

struct Frame {
    Image image;
    double ms = 0;     // wall
    double cpuMs = 0;  // CPU of every process that worked on the frame: robust when the machine is shared
    std::uint64_t samples = 0;
    std::optional<std::uint64_t> subimageBytes, transparencyRequests;  // distributed only
};

// One setting ready to render view 0 again and again.
class Setup {
public:
    virtual ~Setup() = default;
    virtual Frame render() = 0;
};

class SequentialSetup final : public Setup {
public:
    SequentialSetup(Scene scene, const Volume& volume, int threads)
        : scene_(std::move(scene)), renderer_(scene_, Volume(volume), threads) {}
    Frame render() override {
        const double cpu0 = service::cpuMilliseconds();
        FrameResult f = renderer_.render(0);
        return {std::move(f.image), f.wallMs, service::cpuMilliseconds() - cpu0, f.counters.samples, {}, {}};
    }

private:
    Scene scene_;  // the renderer keeps a reference to it
    SequentialRenderer renderer_;
};

class DistributedSetup final : public Setup {
public:
    DistributedSetup(const Scene& scene, const launcher::Options& options, service::Logger& log)
        : run_(scene, launcher::LocalServices{kRenderers, kCompositors}, options, log) {}
    Frame render() override {
        const double cpu0 = service::cpuMilliseconds();
        launcher::Frame f = run_->render(0);
        double cpu = service::cpuMilliseconds() - cpu0;
        std::uint64_t bytes = 0, requests = 0;
        for (const proto::RendererFinish& r : f.report.renderers) {
            for (const proto::TrafficEntry& e : r.traffic)
                if (e.type == proto::MessageType::Subimage) bytes += e.bytes;
            requests += r.transparencyRequests;
            cpu += r.cpuMs;
        }
        for (const proto::CompositorFinish& c : f.report.compositors) cpu += c.cpuMs;
        return {std::move(f.image), f.wallMs, cpu, f.samples, bytes, requests};
    }

private:
    launcher::Run run_;
};

struct Variant {
    std::string setting;
    bool baseline;  // the scene's own setting (for the distributed knobs: ertvr render's default)
    std::function<std::unique_ptr<Setup>()> make;  // at the scene's settings with this one changed: timed
    // The frame of the knob's own error, rendered once (at the scene's settings it hides under the
    // others', ERT's above all). Sequential knobs: the reference with only this setting changed; empty
    // when that is the reference itself (error 0). Distributed knobs: this setting with ERT none, whose
    // frame does not depend on when the transparency arrives, against the sequential frame with ERT off.
    std::function<std::unique_ptr<Setup>()> makeAlone;
    bool aloneIsReference = false;
};

struct Knob {
    std::string name;   // file-safe: diff-<name>.png
    std::string title;  // for tables
    std::string path;   // "sequential" or "distributed"
    std::vector<Variant> variants;
};

struct Row {
    std::string knob, setting, path;
    bool baseline = false;
    ErrorMeasures error, errorToScene, errorAlone;
    std::uint64_t samples = 0;
    double medianMs = 0, medianCpuMs = 0;
    std::optional<std::uint64_t> subimageBytes, transparencyRequests;
};

struct DiffImage {
    std::string knob, setting, file;
    std::string frame, against;  // what is compared with what
    double scale = 0;
};

std::string stepLabel(double step) {
    if (step >= 1 && step == std::floor(step)) return std::to_string(static_cast<int>(step));
    const double inverse = 1.0 / step;
    if (std::abs(inverse - std::round(inverse)) < 1e-9) return "1/" + std::to_string(static_cast<int>(std::round(inverse)));
    char text[32];
    std::snprintf(text, sizeof text, "%g", step);
    return text;
}

std::string thresholdLabel(double threshold) {
    if (threshold >= 1.0) return "off";
    char text[32];
    std::snprintf(text, sizeof text, "%g", threshold);
    return text;
}

std::string dims(const std::array<int, 3>& v) {
    return std::to_string(v[0]) + "x" + std::to_string(v[1]) + "x" + std::to_string(v[2]);
}
std::string dims(const std::array<int, 2>& s) { return std::to_string(s[0]) + "x" + std::to_string(s[1]); }

// `values` with the scene's own value added when it is not among them.
template <typename T>
std::vector<T> withSceneValue(std::vector<T> values, T sceneValue) {
    if (std::find(values.begin(), values.end(), sceneValue) == values.end()) values.push_back(sceneValue);
    return values;
}

// The knobs this command sweeps (shading stays as the scene has it).
bool sameSettings(const RenderSpec& a, const RenderSpec& b) {
    return a.step == b.step && a.ertThreshold == b.ertThreshold && a.interpolation == b.interpolation &&
           a.precision == b.precision && a.macrocellSize == b.macrocellSize &&
           a.emptySpaceSkipping == b.emptySpaceSkipping;
}

// ------------------------------------------------------------------------------------- the run

struct Timed {
    Frame last;
    std::vector<double> ms, cpuMs;
};

// Builds every setting of `knobs` at once, renders one warm-up frame of each and then `frames` timed
// rounds, each round every setting in turn: machine noise, slow drifts included, hits all alike.
// Returns per knob, per setting, its last frame and its times.
std::vector<std::vector<Timed>> timeSettings(const std::vector<const Knob*>& knobs, int frames) {
    std::vector<std::unique_ptr<Setup>> setups;
    std::vector<Timed*> slots;
    std::vector<std::vector<Timed>> timed;
    for (const Knob* knob : knobs) timed.emplace_back(knob->variants.size());
    for (std::size_t k = 0; k < knobs.size(); ++k) {
        std::printf("%s: building %zu settings...\n", knobs[k]->title.c_str(), knobs[k]->variants.size());
        std::fflush(stdout);
        for (std::size_t i = 0; i < knobs[k]->variants.size(); ++i) {
            setups.push_back(knobs[k]->variants[i].make());
            slots.push_back(&timed[k][i]);
        }
    }
    // Each round starts one setting further on, so none always runs first (after a cold pause) or last.
    for (int round = 0; round <= frames; ++round) {
        std::printf("%s %d of %d: %zu settings...\n", round == 0 ? "warm-up round" : "timed round", round, frames,
                    setups.size());
        std::fflush(stdout);
        for (std::size_t j = 0; j < setups.size(); ++j) {
            const std::size_t i = (j + static_cast<std::size_t>(round)) % setups.size();
            slots[i]->last = setups[i]->render();
            if (round == 0) continue;
            slots[i]->ms.push_back(slots[i]->last.ms);
            slots[i]->cpuMs.push_back(slots[i]->last.cpuMs);
        }
    }
    return timed;
}

struct Measured {
    std::vector<Row> rows;
    std::optional<DiffImage> diff;
};

// The rows of `knob` from its timed frames, with the knob-alone frames rendered once each here. The
// worst setting gets a difference image: of its knob-alone frame against the reference (sequential
// knobs), or of its frame against the sequential frame at the same settings (distributed knobs: their
// own effect).
Measured summarise(const Knob& knob, const std::vector<Timed>& timed, const Image& reference, const Image& sceneImage,
                   const Image& sceneWithoutErt, const fs::path& out) {
    const bool sequential = knob.path == "sequential";
    const Image& aloneAgainst = sequential ? reference : sceneWithoutErt;
    Measured result;
    std::vector<Image> alone(knob.variants.size());
    for (std::size_t i = 0; i < knob.variants.size(); ++i) {
        const Variant& v = knob.variants[i];
        const Frame& last = timed[i].last;
        Row row;
        row.knob = knob.name;
        row.setting = v.setting;
        row.path = knob.path;
        row.baseline = v.baseline;
        row.error = compare(last.image, reference);
        row.errorToScene = compare(last.image, sceneImage);
        row.samples = last.samples;
        row.medianMs = median(timed[i].ms);
        row.medianCpuMs = median(timed[i].cpuMs);
        row.subimageBytes = last.subimageBytes;
        row.transparencyRequests = last.transparencyRequests;
        alone[i] = v.aloneIsReference ? reference : v.makeAlone()->render().image;
        row.errorAlone = compare(alone[i], aloneAgainst);
        std::printf("  %-13s %-17s alone: RMSE %.2e max %.2e |", knob.name.c_str(), row.setting.c_str(),
                    row.errorAlone.rmse, row.errorAlone.maxAbs);
        std::printf(" RMSE %.2e max %.2e  PSNR %5.1f dB  N %10llu  %7.1f ms (CPU %7.1f ms)", row.error.rmse,
                    row.error.maxAbs, psnrDb(row.error.rmse), static_cast<unsigned long long>(row.samples),
                    row.medianMs, row.medianCpuMs);
        if (row.subimageBytes) std::printf("  subimages %.2f MB", *row.subimageBytes / 1e6);
        std::printf("\n");
        result.rows.push_back(row);
    }
    if (knob.name == "reference") return result;
    std::size_t worst = 0;
    for (std::size_t i = 1; i < result.rows.size(); ++i)
        if (result.rows[i].errorAlone.rmse > result.rows[worst].errorAlone.rmse) worst = i;
    const Row& w = result.rows[worst];
    DiffImage diff{knob.name, w.setting, "diff-" + knob.name + ".png",
                   sequential ? "the reference with only this setting changed" : "this setting with ERT none",
                   sequential ? "the reference" : "the sequential frame with ERT off", w.errorAlone.maxAbs};
    writeImage(differenceImage(alone[worst], aloneAgainst, diff.scale), out / diff.file, {0, 0, 0, 1},
               PngEncoding::Linear);
    result.diff = diff;
    return result;
}

// MemAvailable of /proc/meminfo, 0 when unknown.
std::uint64_t availableMemoryBytes() {
    std::ifstream in("/proc/meminfo");
    std::string key;
    std::uint64_t kib = 0;
    std::string unit;
    while (in >> key >> kib >> unit)
        if (key == "MemAvailable:") return kib * 1024;
    return 0;
}

// bench/accuracy_report.py beside the working directory or above the executable's folder (build/bin).
std::optional<fs::path> findReportScript() {
    const fs::path relative = fs::path("bench") / "accuracy_report.py";
    if (fs::exists(relative)) return fs::absolute(relative);
    std::error_code ec;
    for (fs::path dir = fs::read_symlink("/proc/self/exe", ec).parent_path(); !ec && !dir.empty();
         dir = dir.parent_path()) {
        if (fs::exists(dir / relative)) return dir / relative;
        if (dir == dir.root_path()) break;
    }
    return std::nullopt;
}

std::string shellQuoted(const std::string& text) {
    std::string out = "'";
    for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

nlohmann::json number(double x) {
    return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);  // JSON has no inf
}

void writeResults(const fs::path& out, const std::vector<Row>& rows, const std::vector<DiffImage>& diffs,
                  nlohmann::json meta) {
    std::ofstream csv(out / "accuracy.csv");
    csv << "knob,setting,path,baseline,rmse_alone,max_abs_alone,psnr_alone_db,rmse,max_abs,psnr_db,rmse_to_scene,"
           "max_abs_to_scene,samples,median_ms,median_cpu_ms,subimage_bytes,transparency_requests\n";
    csv.precision(6);
    for (const Row& r : rows) {
        csv << r.knob << ',' << r.setting << ',' << r.path << ',' << (r.baseline ? 1 : 0) << ',';
        csv << r.errorAlone.rmse << ',' << r.errorAlone.maxAbs << ',' << psnrDb(r.errorAlone.rmse) << ',';
        csv << r.error.rmse << ','
            << r.error.maxAbs << ',' << psnrDb(r.error.rmse) << ',' << r.errorToScene.rmse << ','
            << r.errorToScene.maxAbs << ',' << r.samples << ',' << r.medianMs << ',' << r.medianCpuMs << ','
            << (r.subimageBytes ? std::to_string(*r.subimageBytes) : "") << ','
            << (r.transparencyRequests ? std::to_string(*r.transparencyRequests) : "") << '\n';
        nlohmann::json j{{"knob", r.knob},
                         {"setting", r.setting},
                         {"path", r.path},
                         {"baseline", r.baseline},
                         {"rmse", r.error.rmse},
                         {"max_abs", r.error.maxAbs},
                         {"psnr_db", number(psnrDb(r.error.rmse))},
                         {"rmse_to_scene", r.errorToScene.rmse},
                         {"max_abs_to_scene", r.errorToScene.maxAbs},
                         {"samples", r.samples},
                         {"median_ms", r.medianMs},
                         {"median_cpu_ms", r.medianCpuMs}};
        j["alone"] = {{"rmse", r.errorAlone.rmse}, {"max_abs", r.errorAlone.maxAbs},
                      {"psnr_db", number(psnrDb(r.errorAlone.rmse))}};
        if (r.subimageBytes) j["subimage_bytes"] = *r.subimageBytes;
        if (r.transparencyRequests) j["transparency_requests"] = *r.transparencyRequests;
        meta["rows"].push_back(j);
    }
    for (const DiffImage& d : diffs)
        meta["diff_images"].push_back({{"knob", d.knob}, {"setting", d.setting}, {"file", d.file}, {"frame", d.frame},
                                       {"against", d.against}, {"scale_max_abs", d.scale}});
    writeJsonFile(out / "accuracy.json", meta);
}

// The makers of sequential setups of the scene with another RenderSpec.
struct SequentialMaker {
    const Scene& scene;
    const Volume& volume;
    int threads;
    std::function<std::unique_ptr<Setup>()> operator()(const RenderSpec& spec) const {
        return [&scene = scene, &volume = volume, threads = threads, spec]() -> std::unique_ptr<Setup> {
            Scene s = scene;
            s.render = spec;
            return std::make_unique<SequentialSetup>(std::move(s), volume, threads);
        };
    }
};

// The knobs of the sequential ray caster: the reference again, step, ERT threshold, interpolation,
// precision and empty-space skipping.
std::vector<Knob> sequentialKnobs(const AccuracyOptions& o, const SequentialMaker& sequential, const RenderSpec& sceneRender,
                                  const RenderSpec& referenceRender) {
    // One setting of a sequential knob: `apply` changes that knob, in the scene's settings (timed) and
    // in the reference's (the knob alone).
    const auto variant = [&](std::string setting, const std::function<void(RenderSpec&)>& apply) {
        RenderSpec atScene = sceneRender, alone = referenceRender;
        apply(atScene);
        apply(alone);
        const bool aloneIsReference = sameSettings(alone, referenceRender);
        return Variant{std::move(setting), sameSettings(atScene, sceneRender), sequential(atScene),
                       aloneIsReference ? std::function<std::unique_ptr<Setup>()>() : sequential(alone), aloneIsReference};
    };
    std::vector<Knob> knobs;
    knobs.push_back({"reference", "reference (rendered again)", "sequential",
                     {{"1/8; off; float64", false, sequential(referenceRender), nullptr, true}}});
    {
        Knob k{"step", "sample step (voxels)", "sequential", {}};
        for (double step : withSceneValue(o.quick ? std::vector<double>{2, 1, 0.5} : std::vector<double>{2, 1, 0.5, 0.25},
                                          sceneRender.step))
            k.variants.push_back(variant(stepLabel(step), [step](RenderSpec& r) { r.step = step; }));
        knobs.push_back(std::move(k));
    }
    {
        Knob k{"ert", "ERT threshold (opacity)", "sequential", {}};
        for (double t : withSceneValue(o.quick ? std::vector<double>{0.9, 0.99, 1.0}
                                               : std::vector<double>{0.9, 0.95, 0.99, 0.999, 1.0},
                                       sceneRender.ertThreshold))
            k.variants.push_back(variant(thresholdLabel(t), [t](RenderSpec& r) { r.ertThreshold = t; }));
        knobs.push_back(std::move(k));
    }
    {
        Knob k{"interpolation", "interpolation", "sequential", {}};
        for (auto [mode, label] : {std::pair{Interpolation::Nearest, "nearest"}, std::pair{Interpolation::Trilinear, "trilinear"}})
            k.variants.push_back(variant(label, [mode](RenderSpec& r) { r.interpolation = mode; }));
        knobs.push_back(std::move(k));
    }
    {
        Knob k{"precision", "accumulation precision", "sequential", {}};
        for (auto [p, label] : {std::pair{Precision::Float32, "float32"}, std::pair{Precision::Float64, "float64"}})
            k.variants.push_back(variant(label, [p](RenderSpec& r) { r.precision = p; }));
        knobs.push_back(std::move(k));
    }
    {
        Knob k{"macrocell", "empty-space skipping (macrocell voxels)", "sequential", {}};
        for (int size : withSceneValue(o.quick ? std::vector<int>{8} : std::vector<int>{4, 8, 16, 32},
                                       sceneRender.macrocellSize))
            k.variants.push_back(variant(std::to_string(size), [size](RenderSpec& r) {
                r.macrocellSize = size;
                r.emptySpaceSkipping = true;
            }));
        k.variants.push_back(variant("off", [](RenderSpec& r) { r.emptySpaceSkipping = false; }));
        knobs.push_back(std::move(k));
    }
    return knobs;
}

// The knobs of the distributed pipeline (block count, tile count, subimage precision), appended to `knobs`.
void distributedKnobs(const AccuracyOptions& o, const Scene& scene, const Volume& volume, service::Logger& log,
                      const launcher::Options& defaults, std::vector<Knob>& knobs) {
    const CellGeometry geometry(volume.dims, scene.render.macrocellSize);
    // Blocks are whole macrocells: no more blocks per axis than cells.
    const auto clamped = [&](std::array<int, 3> v) {
        for (int a = 0; a < 3; ++a) v[a] = std::min(v[a], geometry.cells()[a]);
        return v;
    };
    const auto distributed = [&scene, &log](launcher::Options d) {
        return [&scene, &log, d]() -> std::unique_ptr<Setup> { return std::make_unique<DistributedSetup>(scene, d, log); };
    };
    const auto distributedVariant = [&](std::string setting, bool baseline, const launcher::Options& d) {
        launcher::Options withoutErt = d;
        withoutErt.frame.ert = proto::ErtMode::None;
        return Variant{std::move(setting), baseline, distributed(d), distributed(withoutErt), false};
    };
    Knob blocks{"blocks", "block count v (global ERT)", "distributed", {}};
    for (int n : o.quick ? std::vector<int>{2, 4} : std::vector<int>{2, 4, 8}) {
        launcher::Options d = defaults;
        d.blocks = clamped({n, n, n});
        blocks.variants.push_back(distributedVariant(dims(d.blocks), d.blocks == defaults.blocks, d));
    }
    knobs.push_back(std::move(blocks));
    Knob tiles{"tiles", "tile count s (global ERT)", "distributed", {}};
    for (int n : o.quick ? std::vector<int>{4, 8} : std::vector<int>{4, 8, 16}) {
        launcher::Options d = defaults;
        d.tiles = {n, n};
        tiles.variants.push_back(distributedVariant(dims(d.tiles), d.tiles == defaults.tiles, d));
    }
    knobs.push_back(std::move(tiles));
    Knob encoding{"encoding", "subimage transport precision (global ERT)", "distributed", {}};
    for (proto::PixelEncoding e : {proto::PixelEncoding::Float32, proto::PixelEncoding::Half, proto::PixelEncoding::Unorm8}) {
        launcher::Options d = defaults;
        d.subimageEncoding = e;
        encoding.variants.push_back(distributedVariant(std::string(proto::pixelEncodingName(e)), e == defaults.subimageEncoding, d));
    }
    knobs.push_back(std::move(encoding));
}

void run(const AccuracyOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    const Scene scene = loadScene(o.scene);
    const int threads = o.threads > 0 ? o.threads : defaultThreads();
    const fs::path out = o.out;
    fs::create_directories(out);
    std::printf("loading the volume...\n");
    const Volume volume = loadVolume(scene.volume);
    const RenderSpec sceneRender = scene.render;

    RenderSpec referenceRender = sceneRender;
    referenceRender.precision = Precision::Float64;
    referenceRender.step = 0.125;
    referenceRender.ertThreshold = 1.0;
    referenceRender.interpolation = Interpolation::Trilinear;
    const SequentialMaker sequential{scene, volume, threads};

    std::printf("rendering the reference (step 1/8, ERT off, float64, trilinear) and the scene's settings...\n");
    const Image reference = sequential(referenceRender)()->render().image;
    const Image sceneImage = sequential(sceneRender)()->render().image;
    RenderSpec sceneWithoutErtRender = sceneRender;
    sceneWithoutErtRender.ertThreshold = 1.0;
    const Image sceneWithoutErt = o.noDistributed ? Image() : sequential(sceneWithoutErtRender)()->render().image;

    std::vector<Knob> knobs = sequentialKnobs(o, sequential, sceneRender, referenceRender);
    service::Logger log("ertvr-accuracy", service::LogLevel::Warn);
    const launcher::Options defaults;
    if (!o.noDistributed) distributedKnobs(o, scene, volume, log, defaults, knobs);

    const int frames = o.quick ? 1 : o.frames;
    // All settings side by side when their renderers fit in half the free memory (each holds a copy
    // of the volume: a sequential renderer all of it, a distributed pipeline all of it over its
    // renderers); otherwise one knob at a time.
    std::size_t settings = 0;
    for (const Knob& knob : knobs) settings += knob.variants.size();
    const double volumeBytes = 4.0 * static_cast<double>(volume.voxelCount());
    const bool sideBySide = settings * volumeBytes * 1.5 < 0.5 * static_cast<double>(availableMemoryBytes());
    std::vector<std::vector<const Knob*>> groups;
    if (sideBySide) groups.emplace_back();
    for (const Knob& knob : knobs) {
        if (sideBySide) groups.back().push_back(&knob);
        else groups.push_back({&knob});
    }
    std::vector<Row> rows;
    std::vector<DiffImage> diffs;
    for (const auto& group : groups) {
        const std::vector<std::vector<Timed>> timed = timeSettings(group, frames);
        for (std::size_t k = 0; k < group.size(); ++k) {
            Measured m = summarise(*group[k], timed[k], reference, sceneImage, sceneWithoutErt, out);
            rows.insert(rows.end(), m.rows.begin(), m.rows.end());
            if (m.diff) diffs.push_back(*m.diff);
        }
    }

    const auto precisionName = [](Precision p) { return p == Precision::Float64 ? "float64" : "float32"; };
    const auto specJson = [&](const RenderSpec& r) {
        return nlohmann::json{{"step", r.step},
                              {"ert_threshold", r.ertThreshold},
                              {"interpolation", r.interpolation == Interpolation::Nearest ? "nearest" : "trilinear"},
                              {"precision", precisionName(r.precision)},
                              {"macrocell", r.macrocellSize},
                              {"empty_space_skipping", r.emptySpaceSkipping},
                              {"shading", r.shading.enabled}};
    };
    nlohmann::json machine = machineJson();
    machine["date"] = today();
    nlohmann::json meta{{"machine", machine},
                        {"date", today()},
                        {"commit", sourceCommit()},
                        {"scene_file", scene.source.string()},
                        {"scene", scene.echo},
                        {"volume_dims", volume.dims},
                        {"image", {scene.image.width, scene.image.height}},
                        {"view", 0},
                        {"frames", frames},
                        {"threads", threads},
                        {"quick", o.quick},
                        {"timed_together", sideBySide ? "all settings" : "the settings of one knob"},
                        {"reference", specJson(referenceRender)},
                        {"scene_settings", specJson(sceneRender)},
                        {"rows", nlohmann::json::array()},
                        {"diff_images", nlohmann::json::array()}};
    if (!o.noDistributed)
        meta["distributed"] = {{"method", "cyclic"}, {"ert", "global"}, {"renderers", kRenderers},
                               {"compositors", kCompositors}, {"service_threads", defaults.serviceThreads},
                               {"default_blocks", dims(defaults.blocks)}, {"default_tiles", dims(defaults.tiles)},
                               {"default_subimage_encoding", proto::pixelEncodingName(defaults.subimageEncoding)}};
    meta["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    writeResults(out, rows, diffs, meta);
    std::printf("results -> %s/accuracy.{csv,json}, diff-*.png (%.0f s)\n", out.string().c_str(),
                meta["duration_s"].get<double>());

    std::fflush(stdout);  // before the report's own output
    const std::optional<fs::path> script = findReportScript();
    const std::string report = script ? "python3 " + shellQuoted(script->string()) + " " + shellQuoted(out.string()) : "";
    if (!script || std::system(report.c_str()) != 0)
        std::fprintf(stderr, "ertvr accuracy: the report (bench/accuracy_report.py: accuracy.md, pareto.png) %s; "
                             "accuracy.csv and accuracy.json are complete\n",
                     script ? "failed" : "was not found");
}

}  // namespace

void addAccuracyCommand(CLI::App& app) {
    auto options = std::make_shared<AccuracyOptions>();
    CLI::App* cmd = app.add_subcommand(
        "accuracy", "What accuracy costs in time: error against a float64, step-1/8, no-ERT reference per knob setting");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--out", options->out, "Folder for accuracy.{csv,json,md}, pareto.png and diff-<knob>.png")
        ->required();
    cmd->add_option("--frames", options->frames, "Timed frames per setting; the median is reported (default 3)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--threads", options->threads, "Threads of the sequential renderer (default all cores)")
        ->check(service::integerAtLeast(1));
    cmd->add_flag("--quick", options->quick, "Fewer settings and one timed frame each (a smoke run)");
    cmd->add_flag("--no-distributed", options->noDistributed,
                  "Skip the distributed knobs (block count, tile count, transport precision): no services started");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
