// `ertvr-lab tune` (also `ertvr tune`): the paper's guideline (section 4.2) on this machine for one
// scene (launcher::tune: w1 and w2, r and c, v raised from r and then s from c until the frame time
// stops falling); prints the searches and writes every measurement with the machine and date as JSON.
#include "cli_checks.hpp"
#include "lab_commands.hpp"
#include "machine_info.hpp"
#include "render_stats.hpp"
#include "tuning.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace ertvr::cli {
namespace {

using launcher::GridMeasurement;
using launcher::gridText;

struct TuneOptions {
    std::string scene;
    int processes = 0;
    int views = 4;
    std::string out;
};

nlohmann::json searchJson(const std::vector<GridMeasurement>& measured) {
    nlohmann::json out = nlohmann::json::array();
    for (const GridMeasurement& m : measured)
        out.push_back({{"blocks", m.blocks}, {"tiles", m.tiles}, {"mean_wall_ms", m.meanMs}, {"frame_wall_ms", m.frameMs},
                       {"mean_samples", m.meanSamples}});
    return out;
}

void printTable(const char* title, const std::vector<GridMeasurement>& measured, bool chosenIsBlocks,
                const ProcessPlan& chosen) {
    std::printf("%s\n  %-9s %-6s %10s %12s\n", title, "v", "s", "mean ms", "N");
    for (const GridMeasurement& m : measured) {
        const bool isChosen = chosenIsBlocks ? m.blocks == chosen.blocks : m.tiles == chosen.tiles;
        std::printf("%s %-9s %-6s %10.1f %12.4g\n", isChosen ? "*" : " ", gridText(m.blocks).c_str(),
                    gridText(m.tiles).c_str(), m.meanMs, m.meanSamples);
    }
}

void run(const TuneOptions& o) {
    const Scene scene = loadScene(o.scene);
    const launcher::Tuning report = launcher::tune(scene, o.processes, o.views, true);
    const ProcessPlan& t = report.plan;
    const int r = t.split.renderers, c = t.split.compositors;
    std::printf("\n");
    printTable("v search:", report.vSearch, true, t);
    printTable("s search:", report.sSearch, false, t);
    std::printf("chosen for p = %d: r = %d, c = %d, v = %s, s = %s  (%.0f s)\n", o.processes, r, c,
                gridText(t.blocks).c_str(), gridText(t.tiles).c_str(), report.seconds);

    const std::filesystem::path out = o.out.empty()
                                          ? std::filesystem::path("out") / ("tune-" + scene.source.stem().string() + ".json")
                                          : std::filesystem::path(o.out);
    nlohmann::json json{
        {"scene_file", scene.source.string()},
        {"processes", o.processes},
        {"views", o.views},
        {"date", utcNow()},
        {"machine", machineJson()},
        {"costs", {{"w1_seconds_per_sample", report.costs.w1}, {"w2_seconds_per_pixel", report.costs.w2}}},
        {"guideline",
         {{"volume_n", report.volumeN}, {"screen_n", report.screenN}, {"ratio", t.split.ratio},
          {"renderers", r}, {"compositors", c}}},
        {"tolerance", kGridSearchTolerance},
        {"max_candidates", kGridSearchCandidates},
        {"v_search", searchJson(report.vSearch)},
        {"s_search", searchJson(report.sSearch)},
        {"chosen", {{"renderers", r}, {"compositors", c}, {"blocks", t.blocks}, {"tiles", t.tiles}}},
        {"duration_seconds", report.seconds}};
    if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
    writeJsonFile(out, json);
    std::printf("-> %s\n", out.string().c_str());
}

}  // namespace

void addTuneCommand(CLI::App& app) {
    auto options = std::make_shared<TuneOptions>();
    CLI::App* cmd = app.add_subcommand(
        "tune", "Choose r, c, v and s for a scene by the paper's guideline, timing distributed frames here");
    cmd->add_option("scene", options->scene, "Scene file (JSON; schema in deploy/scenes/README.md)")->required();
    cmd->add_option("--processes", options->processes, "Processes p = r + c to split (at least 2)")->required();
    cmd->add_option("--views", options->views,
                    "Frames timed per candidate, over the scene's views in turn (default 4)")
        ->check(service::integerAtLeast(1));
    cmd->add_option("--out", options->out, "Results file (JSON). Default out/tune-<scene name>.json");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
