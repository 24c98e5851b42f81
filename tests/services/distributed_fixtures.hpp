// What the tests of the distributed pipeline share: small scenes as JSON, `ertvr render` and the
// sequential reference run on them, services started by hand as an operator would, and a count of
// the processes a test started (by an environment tag their children inherit).
#pragma once

#include "image_reader.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_source.hpp"

#include "../common/test_support.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <dirent.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace ertvr::test {

namespace fs = std::filesystem;

inline fs::path distTempDir() { return tempDir("ertvr-dist-"); }

inline const std::string kErtvr = std::string(ERTVR_BINARY_DIR) + "/bin/ertvr";

struct Config {
    int r, c;
    std::string blocks, tiles;
    double azimuth, elevation;
    bool perspective, shading;
    std::string volume;  // generator JSON
    int macrocell = 4;
};

inline std::string describe(const Config& k) {
    std::ostringstream s;
    s << "r=" << k.r << " c=" << k.c << " blocks=" << k.blocks << " tiles=" << k.tiles << " view=(" << k.azimuth << ","
      << k.elevation << ")" << (k.perspective ? " perspective" : " orthographic") << (k.shading ? " shaded" : "")
      << " macrocell=" << k.macrocell << " volume=" << k.volume;
    return s.str();
}

inline nlohmann::json sceneJson(const Config& k, double threshold) {
    nlohmann::json camera = {{"projection", k.perspective ? "perspective" : "orthographic"},
                             {"orbit", {{"azimuth", k.azimuth}, {"elevation", k.elevation}}}};
    return {{"volume", nlohmann::json::parse(k.volume)},
            {"transfer_function",
             {{"points",
               {{{"value", 0.0}, {"color", {0, 0, 0}}, {"opacity", 0.0}},
                {{"value", 0.15}, {"color", {0.2, 0.4, 1.0}}, {"opacity", 0.0}},
                {{"value", 0.4}, {"color", {0.2, 0.9, 0.6}}, {"opacity", 0.25}},
                {{"value", 1.0}, {"color", {1.0, 0.9, 0.8}}, {"opacity", 0.9}}}}}},
            {"camera", camera},
            {"image", {{"width", 48}, {"height", 40}}},
            {"render", {{"ert_threshold", threshold}, {"macrocell", k.macrocell}, {"effects", {{"shading", k.shading}}}}}};
}

struct Run {
    Image image;
    std::uint64_t samples = 0;
    nlohmann::json frame;  // the frame's stats
};

// `extra`: more options for ertvr render; `environment`: VAR=value assignments for its command line;
// `timeoutSeconds`: the launcher's --timeout, which bounds the silence of a whole frame (the compositors
// answer only when their tiles are done), so frames that are long by design need more than the default.
inline Run runDistributed(const fs::path& dir, const fs::path& scene, const Config& k, const std::string& ert,
                          const std::string& extra = "", const std::string& environment = "", int timeoutSeconds = 30) {
    const fs::path out = dir / ("d-" + ert + ".exr"), stats = dir / ("d-" + ert + ".json");
    const std::string command = environment + " " + kErtvr + " render " + scene.string() + " --renderers " +
                                std::to_string(k.r) + " --compositors " + std::to_string(k.c) + " --blocks " + k.blocks +
                                " --tiles " + k.tiles + " --ert " + ert + " --timeout " + std::to_string(timeoutSeconds) + " " + extra + " --out " +
                                out.string() + " --stats " + stats.string() + " > " + (dir / "log.txt").string() + " 2>&1";
    const int rc = std::system(command.c_str());
    if (rc != 0) {
        std::ifstream log(dir / "log.txt");
        FAIL("ertvr render failed (" << rc << "): " << std::string(std::istreambuf_iterator<char>(log), {}));
    }
    std::ifstream in(stats);
    const auto json = nlohmann::json::parse(in);
    return {readImage(out), json.at("frames")[0].at("samples").get<std::uint64_t>(), json.at("frames")[0]};
}

inline Run runSequential(const fs::path& scene) {
    const Scene s = loadScene(scene);
    SequentialRenderer renderer(s, loadVolume(s.volume), 2);
    FrameResult f = renderer.render(0);
    return {std::move(f.image), f.counters.samples, {}};
}

inline const std::string kBall = R"({"generator": "sphere", "size": [20, 17, 14], "radius": 0.9, "spacing": [1, 1.2, 1.5]})";
inline const std::string kNoise = R"({"generator": "noise", "size": [24, 20, 18], "feature": 5, "seed": 3})";
inline const std::string kHydrogen = R"({"generator": "hydrogen", "size": 28, "extent": 20})";

// The configuration grid of the distributed tests: r = 1..5, c = 1..3, v from 1x1x1 to 8x8x8
// including v = r (v < r is refused), tiles 1x1 to 48x1 (one per pixel column), axis, diagonal and perspective views,
// shading on and off.
inline const std::vector<Config> kGrid{
    {1, 1, "1x1x1", "1x1", 0, 0, false, false, kNoise},
    {2, 1, "2x2x2", "8x8", 90, 0, false, false, kNoise},
    {3, 1, "3x1x1", "2x3", 30, 20, false, false, kHydrogen},  // v = r
    {3, 2, "4x4x4", "8x8", 45, 35.264389682754654, false, false, kNoise},  // exactly along the diagonal
    {5, 3, "3x2x2", "32x32", 200, -40, true, false, kNoise},  // v not a multiple of r
    {2, 3, "5x4x4", "48x1", 0, 90, false, false, kBall},      // one tile per pixel column (more are refused)
    {3, 1, "6x5x4", "16x16", 120, 60, true, true, kHydrogen},
    {5, 2, "5x1x1", "4x4", 270, 0, false, true, kNoise},      // v = r
    {2, 2, "5x4x3", "7x5", 315, -20, true, false, kBall},
    {3, 3, "3x3x3", "3x3", 180, 10, false, true, kBall},
    {1, 2, "4x2x3", "5x8", 60, -70, true, true, kNoise},
    {5, 1, "6x5x4", "12x10", 10, 5, true, false, kHydrogen},
    {3, 2, "8x8x8", "10x10", 75, 30, false, false, R"({"generator": "noise", "size": 33, "feature": 4})"},
    {2, 1, "8x8x8", "6x6", 135, -35.264389682754654, true, true, R"({"generator": "sphere", "size": 32})"},
    // Blocks of one voxel: macrocells of one voxel, as many blocks as voxels.
    {3, 2, "5x4x3", "9x7", 25, 15, false, false, R"({"generator": "noise", "size": [5, 4, 3], "feature": 2})", 1},
};

// Services started by hand, as an operator would, each on a free port; closing waits for each to exit.
struct RunningServices {
    std::vector<FILE*> pipes;
    std::vector<std::string> endpoints;  // compositor first, then the renderers

    explicit RunningServices(int renderers, const std::string& extra = "") {
        const std::string bin = std::string(ERTVR_BINARY_DIR) + "/bin/";
        std::vector<std::string> names{"ertvr-composite"};  // renderers = 0: the caller starts its own
        for (int i = 0; i < renderers; ++i) names.push_back("ertvr-render");
        for (const std::string& name : names) {
            FILE* p = popen((bin + name + " --bind 'tcp://127.0.0.1:*' --idle-timeout 60 --log-level error " + extra).c_str(),
                            "r");
            REQUIRE(p);
            char line[256] = {};
            REQUIRE(std::fgets(line, sizeof line, p));
            const std::string text(line);
            REQUIRE(text.rfind("ENDPOINT ", 0) == 0);
            endpoints.push_back(text.substr(9, text.find('\n') - 9));
            pipes.push_back(p);
        }
    }
    // The compositor is given as dns://ADDRESS:PORT, the form compose files use with service names.
    fs::path clusterFile(const fs::path& dir) const {
        nlohmann::json cluster = {{"compositors", {"dns://" + endpoints[0].substr(6)}},
                                  {"renderers", std::vector<std::string>(endpoints.begin() + 1, endpoints.end())}};
        std::ofstream(dir / "cluster.json") << cluster.dump();
        return dir / "cluster.json";
    }
    // Exit status of each service.
    std::vector<int> close() {
        std::vector<int> status;
        for (FILE* p : pipes) status.push_back(pclose(p));
        pipes.clear();
        return status;
    }
};

// Processes whose environment carries `tag` (children inherit the launcher's environment).
inline int processesTagged(const std::string& tag) {
    int count = 0;
    DIR* proc = opendir("/proc");
    if (!proc) return 0;
    while (dirent* e = readdir(proc)) {
        const std::string name = e->d_name;
        if (name.find_first_not_of("0123456789") != std::string::npos || std::stoi(name) == getpid()) continue;
        std::ifstream env("/proc/" + name + "/environ", std::ios::binary);
        const std::string text((std::istreambuf_iterator<char>(env)), {});
        if (text.find(tag) != std::string::npos) ++count;
    }
    closedir(proc);
    return count;
}


}  // namespace ertvr::test
