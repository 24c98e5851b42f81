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

const Config kScene{2, 1, "3x3x3", "4x4", 40, 25, false, false, kNoise};

struct Launch {
    pid_t pid = -1;
    fs::path out, log;
};

// `ertvr render` of `views` ring views through `cluster`, in the background.
Launch startLauncher(const fs::path& dir, const std::string& name, const fs::path& cluster, int views,
                     const std::string& extra) {
    nlohmann::json scene = sceneJson(kScene, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", views}};
    const fs::path path = dir / (name + ".json");
    std::ofstream(path) << scene.dump();
    Launch l{-1, dir / (name + ".exr"), dir / (name + ".log")};
    const std::string command = kErtvr + " render " + path.string() + " --cluster " + cluster.string() +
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
    nlohmann::json scene = sceneJson(kScene, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", views}};
    std::ofstream(dir / "seq.json") << scene.dump();
    return runSequential(dir / "seq.json").image;
}

// With several views `ertvr render` writes <stem>_00<ext> for the first.
fs::path firstView(const fs::path& out) {
    return out.parent_path() / (out.stem().string() + "_00" + out.extension().string());
}

}  // namespace

TEST_CASE("shared cluster: a second launcher is refused within 2 s while the first completes; a third renders",
          "[distributed][shared]") {
    const fs::path dir = distTempDir();
    RunningServices services(2);
    const fs::path cluster = services.clusterFile(dir);
    const Launch first = startLauncher(dir, "first", cluster, 500, "");
    // Until it has rendered a view (a few seconds of views are left then).
    for (int i = 0; i < 200 && text(first.log).find("view 1:") == std::string::npos; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    REQUIRE_THAT(text(first.log), Catch::Contains("view 1:"));

    const auto asked = std::chrono::steady_clock::now();
    const Launch second = startLauncher(dir, "second", cluster, 1, "");
    const int secondStatus = waitFor(second);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
    CHECK(secondStatus != 0);
    CHECK(seconds < 2.0);
    CHECK_THAT(text(second.log), Catch::Contains("is busy with session") && Catch::Contains("--wait"));
    CHECK_FALSE(fs::exists(second.out));

    REQUIRE(waitFor(first) == 0);  // every one of its views, none abandoned for the newcomer
    CHECK(fs::exists(dir / "first_499.exr"));
    CHECK(maxDifference(readImage(firstView(first.out)), firstViewSequential(dir, 500)) <= 0.01 + 1e-5);

    // The services are still up: a third launcher renders on them, and shuts them down.
    const Launch third = startLauncher(dir, "third", cluster, 1, "--shutdown-services");
    REQUIRE(waitFor(third) == 0);
    CHECK(maxDifference(readImage(third.out), firstViewSequential(dir, 1)) <= 0.01 + 1e-5);
    for (int status : services.close()) CHECK(status == 0);
    fs::remove_all(dir);
}

TEST_CASE("shared cluster: two launchers at once with --wait both render correctly, one after the other",
          "[distributed][shared]") {
    const fs::path dir = distTempDir();
    RunningServices services(2);
    const fs::path cluster = services.clusterFile(dir);
    const Launch a = startLauncher(dir, "a", cluster, 8, "--wait 60");
    const Launch b = startLauncher(dir, "b", cluster, 8, "--wait 60");
    CHECK(waitFor(a) == 0);
    CHECK(waitFor(b) == 0);
    const Image expected = firstViewSequential(dir, 8);
    for (const Launch* l : {&a, &b}) {
        INFO(text(l->log));
        REQUIRE(fs::exists(firstView(l->out)));
        CHECK(maxDifference(readImage(firstView(l->out)), expected) <= 0.01 + 1e-5);
    }
    const Launch last = startLauncher(dir, "last", cluster, 1, "--shutdown-services");
    CHECK(waitFor(last) == 0);
    for (int status : services.close()) CHECK(status == 0);
    fs::remove_all(dir);
}
