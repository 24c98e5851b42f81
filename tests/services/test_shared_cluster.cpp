// One cluster of services started by hand, several launchers on it: a service serves one launcher's
// session at a time and refuses another's setup as busy (naming the session), never abandoning a
// frame for the newcomer; a launcher given --wait retries until the cluster is free; the services
// outlive every launcher that does not ask them to shut down.
#include "distributed_fixtures.hpp"

#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// Two renderers and a compositor started by hand, and the cluster file naming them.
struct SharedCluster {
    fs::path dir = distTempDir();
    RunningServices services{2};
    fs::path file = services.clusterFile(dir);
};

// The distributed tests' noise scene on 3x3x3 blocks and 4x4 tiles, as a ring of `views` views.
const Config kScene{2, 1, "3x3x3", "4x4", 40, 25, false, false, kNoise};
nlohmann::json ringScene(int views) {
    nlohmann::json scene = sceneJson(kScene, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", views}};
    return scene;
}

struct Launch {
    pid_t pid = -1;
    fs::path out, log;
};

// `ertvr render` of `views` ring views through the cluster, in the background.
Launch startLauncher(const SharedCluster& cluster, const std::string& name, int views, const std::string& extra) {
    const fs::path path = cluster.dir / (name + ".json");
    std::ofstream(path) << ringScene(views).dump();
    Launch l{-1, cluster.dir / (name + ".exr"), cluster.dir / (name + ".log")};
    const std::string command = kErtvr + " render " + path.string() + " --cluster " + cluster.file.string() +
                                " --blocks " + kScene.blocks + " --tiles " + kScene.tiles + " --timeout 30 " + extra +
                                " --out " + l.out.string() + " > " + l.log.string() + " 2>&1";
    l.pid = fork();
    REQUIRE(l.pid >= 0);
    if (l.pid == 0) {
        execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    return l;
}

int waitFor(const Launch& l) {
    int status = 0;
    waitpid(l.pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string text(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

// The first view of a ring of `views`, rendered sequentially.
Image firstViewSequential(const fs::path& dir, int views) {
    std::ofstream(dir / "seq.json") << ringScene(views).dump();
    return runSequential(dir / "seq.json").image;
}

// With several views `ertvr render` writes <stem>_00<ext> for the first.
fs::path firstView(const fs::path& out) {
    return out.parent_path() / (out.stem().string() + "_00" + out.extension().string());
}

}  // namespace

TEST_CASE("shared cluster: a second launcher is refused within 2 s while the first completes, then a third renders",
          "[distributed][shared]") {
    SharedCluster cluster;
    const Launch first = startLauncher(cluster, "first", 500, "");
    // Until it has rendered a view (a few seconds of views are left then).
    for (int i = 0; i < 200 && text(first.log).find("view 1:") == std::string::npos; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    REQUIRE_THAT(text(first.log), Catch::Contains("view 1:"));

    const auto asked = std::chrono::steady_clock::now();
    const Launch second = startLauncher(cluster, "second", 1, "");
    const int secondStatus = waitFor(second);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
    CHECK(secondStatus != 0);
    CHECK(seconds < 2.0);
    CHECK_THAT(text(second.log), Catch::Contains("is busy with session") && Catch::Contains("--wait"));
    CHECK_FALSE(fs::exists(second.out));

    REQUIRE(waitFor(first) == 0);  // every one of its views, none abandoned for the newcomer
    CHECK(fs::exists(cluster.dir / "first_499.exr"));
    CHECK(maxDifference(readImage(firstView(first.out)), firstViewSequential(cluster.dir, 500)) <= 0.01 + 1e-5);

    // The services are still up: a third launcher renders on them, and shuts them down.
    const Launch third = startLauncher(cluster, "third", 1, "--shutdown-services");
    REQUIRE(waitFor(third) == 0);
    CHECK(maxDifference(readImage(third.out), firstViewSequential(cluster.dir, 1)) <= 0.01 + 1e-5);
    for (int status : cluster.services.close()) CHECK(status == 0);
    fs::remove_all(cluster.dir);
}

TEST_CASE("shared cluster: two launchers at once with --wait both render correctly, one after the other",
          "[distributed][shared]") {
    SharedCluster cluster;
    const Launch a = startLauncher(cluster, "a", 8, "--wait 60");
    const Launch b = startLauncher(cluster, "b", 8, "--wait 60");
    CHECK(waitFor(a) == 0);
    CHECK(waitFor(b) == 0);
    const Image expected = firstViewSequential(cluster.dir, 8);
    for (const Launch* l : {&a, &b}) {
        INFO(text(l->log));
        REQUIRE(fs::exists(firstView(l->out)));
        CHECK(maxDifference(readImage(firstView(l->out)), expected) <= 0.01 + 1e-5);
    }
    const Launch last = startLauncher(cluster, "last", 1, "--shutdown-services");
    CHECK(waitFor(last) == 0);
    for (int status : cluster.services.close()) CHECK(status == 0);
    fs::remove_all(cluster.dir);
}
