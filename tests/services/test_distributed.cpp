// The distributed pipeline as users run it: `ertvr render` starting real renderer and compositor
// processes that talk ZeroMQ over TCP on 127.0.0.1. Its image must equal the sequential renderer's
// (NOTES.md 1 bounds) over a grid of decompositions, views and effects; global ERT must render no
// more than local ERT and no less than the sequential floor.
#include "image_reader.hpp"
#include "curve_keys.hpp"
#include "messages.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "volume_io.hpp"
#include "volume_source.hpp"

#include "distributed_fixtures.hpp"

#include <catch2/catch.hpp>
#include <zmq.hpp>

#include <dirent.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

using namespace ertvr;
using namespace ertvr::test;
namespace fs = std::filesystem;

TEST_CASE("the distributed image equals the sequential one and global ERT renders between N_s and N_local",
          "[distributed]") {
    for (const Config& k : kGrid) {
        INFO(describe(k));
        const fs::path dir = distTempDir();
        // Without ERT both sides accumulate exactly the same samples: equal to rounding.
        std::ofstream(dir / "off.json") << sceneJson(k, 1.0).dump();
        const Run seqOff = runSequential(dir / "off.json");
        const Run none = runDistributed(dir, dir / "off.json", k, "none");
        CHECK(maxDifference(none.image, seqOff.image) <= 1e-4);
        CHECK(none.samples == seqOff.samples);

        // With ERT, what a terminated ray leaves out is at most its remaining transparency (0.01)
        // times the brightest radiance a sample can emit per unit opacity: 1 for colours in [0, 1],
        // ambient + diffuse + specular (1.2 by default) with shading.
        std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
        const double bound = 0.01 * (k.shading ? 1.2 : 1.0) + 1e-5;
        const Run seqOn = runSequential(dir / "on.json");
        const Run global = runDistributed(dir, dir / "on.json", k, "global");
        const Run local = runDistributed(dir, dir / "on.json", k, "local");
        CHECK(maxDifference(global.image, seqOn.image) <= bound);
        CHECK(maxDifference(local.image, seqOn.image) <= bound);
        CHECK(global.samples <= local.samples);
        // The sequential count is the floor, up to rounding in where a ray crosses the threshold.
        CHECK(static_cast<double>(global.samples) >= 0.999 * static_cast<double>(seqOn.samples));
        fs::remove_all(dir);
    }
}

TEST_CASE("global ERT renders strictly fewer samples than local ERT on the hydrogen scene", "[distributed]") {
    const fs::path dir = distTempDir();
    const Config k{3, 1, "4x4x4", "8x8", 30, 20, false, false,
                   R"({"generator": "hydrogen", "size": 48, "extent": 20})"};
    std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
    const Run global = runDistributed(dir, dir / "on.json", k, "global");
    const Run local = runDistributed(dir, dir / "on.json", k, "local");
    CHECK(global.samples < local.samples);
    fs::remove_all(dir);
}

TEST_CASE("killing the launcher takes its renderers and compositors with it: no orphans", "[distributed]") {
    const fs::path dir = distTempDir();
    const Config k{3, 2, "4x4x4", "8x8", 30, 20, false, true, R"({"generator": "hydrogen", "size": 96})"};
    nlohmann::json scene = sceneJson(k, 0.99);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", 200}};
    std::ofstream(dir / "long.json") << scene.dump();
    const std::string tag = "ERTVR_TEST_TAG=orphans" + std::to_string(std::random_device{}());
    const std::string command = "bash -c '" + tag + " " + kErtvr + " render " + (dir / "long.json").string() +
                                " --renderers 3 --compositors 2 --out " + (dir / "x.png").string() +
                                " > /dev/null 2>&1 & pid=$!; sleep 3; kill -9 $pid; wait $pid'";
    (void)std::system(command.c_str());
    // Children get SIGTERM when the launcher dies; give them a moment to exit.
    int left = 0;
    for (int i = 0; i < 50; ++i) {
        left = processesTagged(tag);
        if (left == 0) break;
        usleep(100000);
    }
    CHECK(left == 0);
    CHECK_FALSE(fs::exists(dir / "x.png"));
    fs::remove_all(dir);
}

namespace {

bool renderThroughCluster(const fs::path& dir, const fs::path& cluster, const Config& k, const std::string& extra = "") {
    std::ofstream(dir / "on.json") << sceneJson(k, 0.99).dump();
    const std::string command = kErtvr + " render " + (dir / "on.json").string() + " --cluster " + cluster.string() +
                                " --blocks " + k.blocks + " --tiles " + k.tiles + " --out " + (dir / "c.exr").string() +
                                " " + extra + " > /dev/null 2>&1";
    return std::system(command.c_str()) == 0;
}

}  // namespace

TEST_CASE("with a cluster file the launcher uses services that are already running and they stay for the next "
          "launcher until one is given --shutdown-services",
          "[distributed]") {
    const fs::path dir = distTempDir();
    RunningServices services(2);
    const Config k{2, 1, "3x3x3", "4x4", 40, 25, true, false, kNoise};
    REQUIRE(renderThroughCluster(dir, services.clusterFile(dir), k));
    const Run seq = runSequential(dir / "on.json");
    CHECK(maxDifference(readImage(dir / "c.exr"), seq.image) <= 0.01 + 1e-5);
    fs::remove(dir / "c.exr");
    // Released, not shut down: the same services serve the next launcher.
    REQUIRE(renderThroughCluster(dir, services.clusterFile(dir), k, "--shutdown-services"));
    CHECK(maxDifference(readImage(dir / "c.exr"), seq.image) <= 0.01 + 1e-5);
    for (int status : services.close()) CHECK(status == 0);  // each exited cleanly on the launcher's Shutdown
    fs::remove_all(dir);
}

TEST_CASE("malformed messages on a service's socket are dropped: the service lives on and renders correctly",
          "[distributed]") {
    const fs::path dir = distTempDir();
    RunningServices services(2);
    {
        zmq::context_t context;
        std::mt19937 rng(11);
        for (const std::string& endpoint : services.endpoints) {
            zmq::socket_t attacker(context, zmq::socket_type::dealer);
            attacker.set(zmq::sockopt::linger, 1000);
            attacker.connect(endpoint);
            for (int i = 0; i < 50; ++i) {  // random bytes, some with a valid header in front
                std::vector<std::uint8_t> junk(rng() % 300);
                for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
                if (i % 2 == 0 && junk.size() > 8) {  // longer than a Shutdown: never a valid one
                    const auto header = proto::encode(proto::Shutdown{});
                    std::copy(header.begin(), header.end(), junk.begin());
                    junk[6] = static_cast<std::uint8_t>(1 + rng() % 11);  // a real message type, garbage fields
                }
                attacker.send(zmq::buffer(junk), zmq::send_flags::none);
            }
            auto wrongVersion = proto::encode(proto::Shutdown{});
            wrongVersion[4] = 1;  // protocol version 1: must not shut the service down
            attacker.send(zmq::buffer(wrongVersion), zmq::send_flags::none);
            attacker.send(zmq::str_buffer("two"), zmq::send_flags::sndmore);  // an unexpected multi-frame message
            attacker.send(zmq::str_buffer("frames"), zmq::send_flags::none);
        }
    }
    const Config k{2, 1, "3x3x3", "4x4", 40, 25, false, false, kNoise};
    REQUIRE(renderThroughCluster(dir, services.clusterFile(dir), k, "--shutdown-services"));
    const Run seq = runSequential(dir / "on.json");
    CHECK(maxDifference(readImage(dir / "c.exr"), seq.image) <= 0.01 + 1e-5);
    for (int status : services.close()) CHECK(status == 0);
    fs::remove_all(dir);
}

namespace {

// Renders every view of `scene` with the given ertvr options and checks each against the sequential
// renderer: to 1e-4 (and the same N) without ERT, within the ERT bound with it.
void checkEveryView(const fs::path& dir, const nlohmann::json& scene, const std::string& options, bool ert) {
    std::ofstream(dir / "scene.json") << scene.dump();
    const std::string command = kErtvr + " render " + (dir / "scene.json").string() + " " + options +
                                " --timeout 30 --out " + (dir / "v.exr").string() + " --stats " +
                                (dir / "v.json").string() + " > " + (dir / "log.txt").string() + " 2>&1";
    if (std::system(command.c_str()) != 0) {
        std::ifstream log(dir / "log.txt");
        FAIL("ertvr render failed: " << std::string(std::istreambuf_iterator<char>(log), {}));
    }
    const Scene s = loadScene(dir / "scene.json");
    SequentialRenderer sequential(s, loadVolume(s.volume), 2);
    std::ifstream in(dir / "v.json");
    const auto stats = nlohmann::json::parse(in);
    const std::size_t views = s.camera.views.size();
    REQUIRE(stats.at("frames").size() == views);
    for (std::size_t v = 0; v < views; ++v) {
        INFO("view " << v);
        const FrameResult expected = sequential.render(static_cast<int>(v));
        const fs::path image = views == 1 ? dir / "v.exr" : dir / ("v_0" + std::to_string(v) + ".exr");
        const double diff = maxDifference(readImage(image), expected.image);
        if (ert) {
            CHECK(diff <= 0.01 + 1e-5);
        } else {
            CHECK(diff <= 1e-4);
            CHECK(stats["frames"][v]["samples"].get<std::uint64_t>() == expected.counters.samples);
        }
    }
}

nlohmann::json ringScene(const Config& k, double threshold, int views) {
    nlohmann::json scene = sceneJson(k, threshold);
    scene["camera"].erase("orbit");
    scene["camera"]["ring"] = {{"count", views}, {"elevation", k.elevation}, {"azimuth_start", k.azimuth}};
    return scene;
}

}  // namespace

TEST_CASE("SRC with binary swap over ZeroMQ gives the sequential image for p = 1 2 3 5 8", "[distributed][src]") {
    for (int p : {1, 2, 3, 5, 8}) {
        for (bool perspective : {false, true}) {
            INFO("p = " << p << (perspective ? " perspective" : " orthographic"));
            const fs::path dir = distTempDir();
            const Config k{p, 0, "", "", 35, 25, perspective, p == 3, kNoise};
            checkEveryView(dir, ringScene(k, 1.0, 2), "--method src --processes " + std::to_string(p) + " --ert none", false);
            checkEveryView(dir, ringScene(k, 0.99, 1), "--method src --processes " + std::to_string(p), true);
            fs::remove_all(dir);
        }
    }
}

TEST_CASE("SRCLB moves its boxes between viewpoints and still gives the sequential image", "[distributed][src]") {
    for (int p : {2, 5}) {
        INFO("p = " << p);
        const fs::path dir = distTempDir();
        const Config k{p, 0, "", "", 10, 30, false, false, kHydrogen};
        checkEveryView(dir, ringScene(k, 1.0, 4), "--method srclb --margin 8 --processes " + std::to_string(p) + " --ert none",
                       false);
        std::ifstream in(dir / "v.json");
        const auto stats = nlohmann::json::parse(in);
        // The launcher rebalanced after every frame, within the margin.
        CHECK(stats["frames"][0].contains("next_splits"));
        fs::remove_all(dir);
    }
}

namespace {
// Sends `message` on a DEALER to `endpoint` and reports whether anything comes back within 1.5 s.
bool answers(zmq::context_t& context, const std::string& endpoint, const proto::Message& message,
             const service::KeyPair* clientKey = nullptr, const std::string& serverKey = "") {
    zmq::socket_t socket(context, zmq::socket_type::dealer);
    socket.set(zmq::sockopt::linger, 0);
    if (clientKey) {
        socket.set(zmq::sockopt::curve_serverkey, serverKey);
        socket.set(zmq::sockopt::curve_publickey, clientKey->publicKey);
        socket.set(zmq::sockopt::curve_secretkey, clientKey->secretKey);
    }
    socket.connect(endpoint);
    const auto bytes = proto::encode(message);
    (void)socket.send(zmq::buffer(bytes), zmq::send_flags::dontwait);
    zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
    const bool answered = zmq::poll(&item, 1, std::chrono::milliseconds(1500)) > 0;
    // A setup that was answered began a session: end it, as a launcher does, for the next one.
    if (answered && std::holds_alternative<proto::Setup>(message)) {
        const auto release = proto::encode(proto::Release{std::get<proto::Setup>(message).session});
        (void)socket.send(zmq::buffer(release), zmq::send_flags::dontwait);
        std::this_thread::sleep_for(std::chrono::milliseconds(200));  // linger 0: let it leave first
    }
    return answered;
}
}  // namespace

TEST_CASE("curve: services with CURVE admit only allowed keys and serve the allowed launcher", "[distributed][curve]") {
    const fs::path dir = distTempDir();
    for (const char* name : {"service", "launcher", "intruder"})
        REQUIRE(std::system((kErtvr + " keygen " + (dir / "keys").string() + " --name " + name + " > /dev/null").c_str()) == 0);
    {
        std::ofstream allowed(dir / "keys" / "allowed");
        std::ifstream service(dir / "keys" / "service.pub"), launcher(dir / "keys" / "launcher.pub");
        allowed << service.rdbuf() << launcher.rdbuf();
    }
    RunningServices services(2, "--curve-key " + (dir / "keys" / "service.key").string() + " --curve-allowed " +
                                    (dir / "keys" / "allowed").string());
    const fs::path cluster = services.clusterFile(dir);
    const Config k{2, 1, "3x3x3", "4x4", 40, 25, false, false, kNoise};
    const std::string serverKey = service::readPublicKey(dir / "keys" / "service.pub");

    // A compositor answers a valid setup with "ready": it does for the allowed launcher key, and a peer
    // without CURVE or with a key that is not allowed gets nothing back.
    proto::Setup setup;
    setup.session = "curve-test@localhost";
    setup.role = proto::Role::Compositor;
    setup.sceneJson = sceneJson(k, 0.99).dump();
    setup.sceneDir = dir.string();
    setup.volumeDims = {24, 20, 18};
    setup.spacing = {1, 1, 1};
    setup.cellSize = 4;
    setup.blockCounts = {1, 1, 1};
    setup.tileCounts = {1, 1};
    setup.imageWidth = 48;
    setup.imageHeight = 40;
    setup.renderers = 1;
    setup.compositors = 1;
    setup.blockOwner = {0};
    setup.tileOwner = {0};
    zmq::context_t context;
    const service::KeyPair intruder = service::readKeyPair(dir / "keys" / "intruder.key");
    const service::KeyPair launcher = service::readKeyPair(dir / "keys" / "launcher.key");
    CHECK_FALSE(answers(context, services.endpoints[0], setup));
    CHECK_FALSE(answers(context, services.endpoints[0], setup, &intruder, serverKey));
    CHECK(answers(context, services.endpoints[0], setup, &launcher, serverKey));
    // The launcher with the intruder's key is refused too: its setup times out, no image is written.
    CHECK_FALSE(renderThroughCluster(dir, cluster, k,
                                     "--timeout 3 --curve-key " + (dir / "keys" / "intruder.key").string() +
                                         " --curve-server " + (dir / "keys" / "service.pub").string()));
    CHECK_FALSE(fs::exists(dir / "c.exr"));

    // The allowed launcher renders through the encrypted connections.
    REQUIRE(renderThroughCluster(dir, cluster, k,
                                 "--shutdown-services --curve-key " + (dir / "keys" / "launcher.key").string() +
                                     " --curve-server " + (dir / "keys" / "service.pub").string()));
    CHECK(maxDifference(readImage(dir / "c.exr"), runSequential(dir / "on.json").image) <= 0.01 + 1e-5);
    for (int status : services.close()) CHECK(status == 0);
    fs::remove_all(dir);
}

TEST_CASE("with --ship-blocks renderers that cannot see the data still render it", "[distributed][ship]") {
    if (geteuid() != 0 || std::system("unshare -m true 2> /dev/null") != 0) {
        WARN("skipped: hiding the data from the renderers needs root and mount namespaces (unshare -m)");
        return;
    }
    const fs::path dir = distTempDir();
    fs::create_directories(dir / "data");
    Volume volume = loadVolume(loadScene(ERTVR_SOURCE_DIR "/deploy/scenes/slab.json").volume);
    for (std::size_t i = 0; i < volume.values.size(); ++i) volume.values[i] = static_cast<float>(i % 97) / 96.0f;
    writeNrrd(volume, dir / "data" / "v.nrrd");
    nlohmann::json scene = sceneJson({2, 1, "2x2x2", "4x4", 30, 20, false, false, kNoise}, 0.99);
    scene["volume"] = {{"file", "data/v.nrrd"}};
    std::ofstream(dir / "on.json") << scene.dump();
    // Each renderer runs in its own mount namespace in which the data folder is an empty tmpfs. A
    // launcher whose setup fails shuts its services down, so each run gets fresh ones.
    const auto hiddenRenderers = [&] {
        RunningServices services(0);
        for (int i = 0; i < 2; ++i) {
            const std::string command = "unshare -m bash -c 'mount -t tmpfs tmpfs " + (dir / "data").string() +
                                        " && exec " + ERTVR_BINARY_DIR +
                                        "/bin/ertvr-render --bind tcp://127.0.0.1:* --idle-timeout 60 --log-level error'";
            FILE* p = popen(command.c_str(), "r");
            REQUIRE(p);
            char line[256] = {};
            REQUIRE(std::fgets(line, sizeof line, p));
            const std::string text(line);
            REQUIRE(text.rfind("ENDPOINT ", 0) == 0);
            services.endpoints.push_back(text.substr(9, text.find('\n') - 9));
            services.pipes.push_back(p);
        }
        return services;
    };
    const auto render = [&](RunningServices& services) {
        return kErtvr + " render " + (dir / "on.json").string() + " --cluster " + services.clusterFile(dir).string() +
               " --blocks 2x2x2 --tiles 4x4 --timeout 10 --shutdown-services --out " + (dir / "c.exr").string();
    };
    {
        // Reading the data themselves, the renderers fail and say which file they could not open.
        RunningServices services = hiddenRenderers();
        CHECK(std::system((render(services) + " > /dev/null 2> " + (dir / "err.txt").string()).c_str()) != 0);
        std::ifstream err(dir / "err.txt");
        CHECK_THAT(std::string(std::istreambuf_iterator<char>(err), {}), Catch::Contains("v.nrrd"));
        for (int status : services.close()) CHECK(status == 0);  // told to shut down by the failed launcher
        CHECK_FALSE(fs::exists(dir / "c.exr"));
    }
    // Shipped by the launcher, the blocks arrive and the image is right.
    RunningServices services = hiddenRenderers();
    REQUIRE(std::system((render(services) + " --ship-blocks > /dev/null 2>&1").c_str()) == 0);
    CHECK(maxDifference(readImage(dir / "c.exr"), runSequential(dir / "on.json").image) <= 0.01 + 1e-5);
    for (int status : services.close()) CHECK(status == 0);
    fs::remove_all(dir);
}
