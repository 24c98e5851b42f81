// Faults with real processes over TCP: a renderer or a compositor killed with SIGKILL in the middle
// of a frame (ERTVR_FAULT makes the chosen service kill itself at a chosen block or subimage, so the
// death is real and reproducible), and the launcher killed under services it did not start. The
// image after a recovery must still equal the sequential one, and every wait must end in bounded time.
#include "../distributed_fixtures.hpp"

#include <sys/wait.h>

#include <chrono>
#include <csignal>
#include <thread>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// The tests' scene: 3x3x3 blocks on the noise volume, global ERT at 0.99.
const Config kScene{3, 2, "3x3x3", "4x4", 35, 20, false, false, kNoise};

struct FaultRun {
    int status = -1;
    nlohmann::json stats;
    std::string log;
    double seconds = 0;
};

FaultRun renderWithFault(const fs::path& dir, const std::string& fault, int renderers, int compositors,
                         const std::string& extra = "") {
    std::ofstream(dir / "scene.json") << sceneJson(kScene, 0.99).dump();
    const std::string command = "ERTVR_FAULT=" + fault + " " + kErtvr + " render " + (dir / "scene.json").string() +
                                " --renderers " + std::to_string(renderers) + " --compositors " +
                                std::to_string(compositors) + " --blocks " + kScene.blocks + " --tiles " + kScene.tiles +
                                " --timeout 20 --peer-timeout 2 --out " + (dir / "f.exr").string() + " --stats " +
                                (dir / "f.json").string() + " " + extra + " > " + (dir / "log.txt").string() + " 2>&1";
    const auto begin = std::chrono::steady_clock::now();
    FaultRun run;
    run.status = std::system(command.c_str());
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    std::ifstream log(dir / "log.txt");
    run.log.assign(std::istreambuf_iterator<char>(log), {});
    if (run.status == 0) run.stats = nlohmann::json::parse(std::ifstream(dir / "f.json"));
    return run;
}

}  // namespace

TEST_CASE("fault: a renderer killed mid-frame: its blocks go to the others and the frame still equals the sequential one",
          "[fault]") {
    const fs::path dir = distTempDir();
    const FaultRun run = renderWithFault(dir, "renderer:1:3", 3, 2);
    INFO(run.log);
    REQUIRE(run.status == 0);
    CHECK(run.log.find("renderer 1 kills itself") != std::string::npos);
    const nlohmann::json& frame = run.stats.at("frames")[0];
    REQUIRE(frame.contains("recoveries"));
    const nlohmann::json& recovery = frame["recoveries"][0];
    CHECK(recovery["lost"] == "renderer");
    CHECK(recovery["rank"] == 1);
    CHECK(recovery["survivors"] == 2);
    CHECK(recovery["moved"].get<int>() == 9);  // renderer 1's share of the 27 blocks
    // The survivors read those 9 and keep the 18 they had.
    CHECK(recovery["blocks_loaded"].get<int>() == 9);
    CHECK(frame["renderers"].size() == 2);     // the frame that counts was rendered by the survivors
    const Run seq = runSequential(dir / "scene.json");
    CHECK(maxDifference(readImage(dir / "f.exr"), seq.image) <= 0.01 + 1e-5);
    CHECK(run.seconds < 20);  // detected by the connection's loss, not by the 20 s timeout
    fs::remove_all(dir);
}

TEST_CASE("fault: a compositor killed mid-frame: its tiles go to the survivor and the image is still right", "[fault]") {
    const fs::path dir = distTempDir();
    const FaultRun run = renderWithFault(dir, "compositor:0:12", 3, 2);
    INFO(run.log);
    REQUIRE(run.status == 0);
    const nlohmann::json& frame = run.stats.at("frames")[0];
    REQUIRE(frame.contains("recoveries"));
    CHECK(frame["recoveries"][0]["lost"] == "compositor");
    CHECK(frame["recoveries"][0]["moved"].get<int>() == 8);  // half of the 16 tiles
    CHECK(frame["compositors"].size() == 1);
    const Run seq = runSequential(dir / "scene.json");
    CHECK(maxDifference(readImage(dir / "f.exr"), seq.image) <= 0.01 + 1e-5);
    fs::remove_all(dir);
}

TEST_CASE("fault: the last compositor killed: the run stops with a clear error and writes no image", "[fault]") {
    const fs::path dir = distTempDir();
    const FaultRun run = renderWithFault(dir, "compositor:0:5", 2, 1);
    INFO(run.log);
    CHECK(run.status != 0);
    CHECK(run.log.find("no compositor is left") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "f.exr"));
    CHECK(run.seconds < 20);
    fs::remove_all(dir);
}

TEST_CASE("fault: one of two renderers killed: the survivor renders every block", "[fault]") {
    const fs::path dir = distTempDir();
    const FaultRun run = renderWithFault(dir, "renderer:0:2", 2, 1);
    INFO(run.log);
    REQUIRE(run.status == 0);
    const nlohmann::json& frame = run.stats.at("frames")[0];
    REQUIRE(frame.contains("recoveries"));
    CHECK(frame["renderers"].size() == 1);
    CHECK(frame["renderers"][0]["blocks_rendered"].get<int>() + frame["renderers"][0]["blocks_culled"].get<int>() > 0);
    const Run seq = runSequential(dir / "scene.json");
    CHECK(maxDifference(readImage(dir / "f.exr"), seq.image) <= 0.01 + 1e-5);
    fs::remove_all(dir);
}

TEST_CASE("fault: the launcher killed: services it did not start notice the missing heartbeat, end its session in "
          "time and serve the next launcher",
          "[fault]") {
    const fs::path dir = distTempDir();
    RunningServices services(2, "--launcher-timeout 2");
    nlohmann::json scene = sceneJson(kScene, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", 3600}};  // far more frames than the test waits for
    std::ofstream(dir / "long.json") << scene.dump();
    const pid_t launcher = fork();
    REQUIRE(launcher >= 0);
    if (launcher == 0) {
        const std::string cluster = services.clusterFile(dir).string(), out = (dir / "x.png").string(),
                          json = (dir / "long.json").string();
        std::freopen("/dev/null", "w", stdout);
        std::freopen("/dev/null", "w", stderr);
        execl(kErtvr.c_str(), kErtvr.c_str(), "render", json.c_str(), "--cluster", cluster.c_str(), "--blocks", "3x3x3",
              "--tiles", "4x4", "--out", out.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));  // set up, some frames rendered
    kill(launcher, SIGKILL);
    int launcherStatus = 0;
    waitpid(launcher, &launcherStatus, 0);
    CHECK(WIFSIGNALED(launcherStatus));
    const auto killed = std::chrono::steady_clock::now();
    // The next launcher is refused as busy until the dead one's session ends (--wait retries), then
    // renders one view on the same services and shuts them down.
    std::ofstream(dir / "one.json") << sceneJson(kScene, 0.99).dump();
    const std::string next = kErtvr + " render " + (dir / "one.json").string() + " --cluster " +
                             services.clusterFile(dir).string() + " --blocks 3x3x3 --tiles 4x4 --wait 20" +
                             " --shutdown-services --out " + (dir / "next.exr").string() + " > /dev/null 2>&1";
    CHECK(std::system(next.c_str()) == 0);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    CHECK(seconds < 2 + 4);  // the launcher timeout, one receive slice, a retry pause and the frame
    CHECK(maxDifference(readImage(dir / "next.exr"), runSequential(dir / "one.json").image) <= 0.01 + 1e-5);
    for (int s : services.close()) CHECK(WEXITSTATUS(s) == 0);  // the next launcher's Shutdown
    fs::remove_all(dir);
}

TEST_CASE("fault: a renderer killed and restarted on its endpoint takes its blocks back at a frame boundary and "
          "every image still equals the sequential one",
          "[fault][rejoin]") {
    const fs::path dir = distTempDir();
    const std::string bin = std::string(ERTVR_BINARY_DIR) + "/bin/";
    const std::string serviceOptions = " --idle-timeout 60 --log-level error";
    // Renderer 1 kills itself at its 40th block (in the fourth of 13 or so blocks a frame).
    FILE* compositor = popen((bin + "ertvr-composite --bind 'tcp://127.0.0.1:*'" + serviceOptions).c_str(), "r");
    FILE* r0 = popen((bin + "ertvr-render --bind 'tcp://127.0.0.1:*'" + serviceOptions).c_str(), "r");
    FILE* r1 = popen(("ERTVR_FAULT=renderer:1:40 " + bin + "ertvr-render --bind 'tcp://127.0.0.1:*'" + serviceOptions).c_str(), "r");
    const auto endpointOf = [](FILE* p) {
        char line[256] = {};
        REQUIRE(std::fgets(line, sizeof line, p));
        const std::string text(line);
        REQUIRE(text.rfind("ENDPOINT ", 0) == 0);
        return text.substr(9, text.find('\n') - 9);
    };
    const std::string cEndpoint = endpointOf(compositor), r0Endpoint = endpointOf(r0), r1Endpoint = endpointOf(r1);
    std::ofstream(dir / "cluster.json") << nlohmann::json{{"compositors", {cEndpoint}}, {"renderers", {r0Endpoint, r1Endpoint}}}.dump();
    nlohmann::json scene = sceneJson(kScene, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", 40}};
    // Frames long enough (about 40 ms here) that a restart shows within a few: at 192x160 the packet
    // kernel renders one in 10 ms, less than a restarted process takes to be found again.
    scene["image"] = {{"width", 384}, {"height", 320}};
    std::ofstream(dir / "ring.json") << scene.dump();
    const std::string launch = kErtvr + " render " + (dir / "ring.json").string() + " --cluster " +
                               (dir / "cluster.json").string() + " --blocks 3x3x3 --tiles 4x4 --peer-timeout 2" +
                               " --shutdown-services --out " + (dir / "v.exr").string() + " --stats " +
                               (dir / "v.json").string() + " > " + (dir / "log.txt").string() + " 2>&1";
    FILE* launcher = popen(launch.c_str(), "r");
    REQUIRE(launcher);
    pclose(r1);  // returns once renderer 1 has killed itself
    FILE* again = popen((bin + "ertvr-render --bind '" + r1Endpoint + "'" + serviceOptions).c_str(), "r");
    CHECK(endpointOf(again) == r1Endpoint);
    const int status = pclose(launcher);
    std::ifstream logFile(dir / "log.txt");
    INFO(std::string(std::istreambuf_iterator<char>(logFile), {}));
    REQUIRE(status == 0);
    const nlohmann::json frames = nlohmann::json::parse(std::ifstream(dir / "v.json")).at("frames");
    REQUIRE(frames.size() == 40);
    int lostAt = -1, backAt = -1;
    for (int i = 0; i < 40; ++i) {
        if (lostAt < 0 && frames[i].contains("recoveries")) lostAt = i;
        if (backAt < 0 && frames[i].contains("rejoined")) backAt = i;
    }
    REQUIRE(lostAt >= 0);
    REQUIRE(backAt > lostAt);
    WARN("renderer 1 lost in frame " << lostAt << ", back in frame " << backAt);
    CHECK(backAt - lostAt <= 2);  // restarted at once: found again within ~10 ms, taken in at the next boundary
    const auto share = [](const nlohmann::json& frame, int rank) {
        for (const auto& r : frame.at("renderers"))
            if (r.at("rank") == rank) return r.at("blocks_rendered").get<int>() + r.at("blocks_culled").get<int>();
        return -1;
    };
    const nlohmann::json& rejoined = frames[backAt]["rejoined"];
    CHECK(rejoined["services"][0]["rank"] == 1);
    // The one that came back reads its first share; the survivor keeps its own and reads nothing.
    CHECK(rejoined["blocks_loaded"]["0"] == 0);
    CHECK(rejoined["blocks_loaded"]["1"].get<int>() == share(frames[0], 1));
    // From the rejoin on, both renderers render, renderer 1 its first share again.
    for (int i = backAt; i < 40; ++i) {
        CHECK(frames[i].at("renderers").size() == 2);
        CHECK(share(frames[i], 1) == share(frames[0], 1));
    }
    for (int i = lostAt + 1; i < backAt; ++i) CHECK(frames[i].at("renderers").size() == 1);
    const Scene s = loadScene(dir / "ring.json");
    SequentialRenderer sequential(s, loadVolume(s.volume), 2);
    for (int view : {0, lostAt, backAt, 39}) {
        INFO("view " << view);
        char name[32];
        std::snprintf(name, sizeof name, "v_%02d.exr", view);
        CHECK(maxDifference(readImage(dir / name), sequential.render(view).image) <= 0.01 + 1e-5);
    }
    for (FILE* p : {compositor, r0, again}) CHECK(pclose(p) == 0);
    fs::remove_all(dir);
}
