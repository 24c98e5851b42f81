// `ertvr simulate` as a user runs it, on a small hydrogen atom: the simulated frame is the
// sequential one, the same inputs give the same run, a renderer sending past the DEALER's
// high-water mark waits there as a real one does, and at p = 2 its prediction agrees with a real
// ZeroMQ run of the same configuration on this machine.
#include "../common/test_support.hpp"
#include "image.hpp"
#include "image_reader.hpp"
#include "transport.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace {

const std::string kErtvr = std::string(ERTVR_BINARY_DIR) + "/bin/ertvr";

// Hydrogen at 48^3 on 96x96 pixels: a few hundred thousand samples.
// Hydrogen at 48^3 rendered to 96x96; macrocell: voxels per side of a cell (the scene's default if 0).
fs::path smallScene(const fs::path& dir, int macrocell = 0) {
    std::ifstream in(std::string(ERTVR_SOURCE_DIR) + "/deploy/scenes/hydrogen.json");
    nlohmann::json scene = nlohmann::json::parse(in);
    scene["volume"]["size"] = 48;
    scene["camera"].erase("half_height");
    scene["image"]["width"] = 96;
    scene["image"]["height"] = 96;
    if (macrocell > 0) scene["render"]["macrocell"] = macrocell;
    std::ofstream(dir / "small.json") << scene.dump();
    return dir / "small.json";
}

nlohmann::json run(const std::string& arguments, const fs::path& stats) {
    const std::string command = kErtvr + " " + arguments + " --stats " + stats.string() + " > /dev/null";
    REQUIRE(std::system(command.c_str()) == 0);
    std::ifstream in(stats);
    return nlohmann::json::parse(in);
}

}  // namespace

TEST_CASE("a simulated frame equals the sequential one, for the cyclic method and for SRC", "[cli][simulation]") {
    const fs::path dir = ertvr::test::tempDir("ertvr-simulate-");
    const fs::path scene = smallScene(dir);
    const std::string common = "simulate " + scene.string() + " --cost 10,50,2 --out " + (dir / "a.png").string();
    SECTION("ERT off: the same samples and pixels") {
        const nlohmann::json s = run(common + " --renderers 5 --compositors 2 --blocks 3x3x3 --tiles 4x4 --ert none", dir / "a.json");
        const nlohmann::json& f = s.at("frames").at(0);
        CHECK(f.at("samples").get<std::uint64_t>() == f.at("samples_sequential").get<std::uint64_t>());
        CHECK(f.at("max_abs_diff_sequential").get<double>() <= 1e-5);
    }
    SECTION("global ERT, ready schedule: every block exact, so the sequential samples and pixels") {
        const nlohmann::json s = run(common + " --renderers 5 --compositors 2 --blocks 3x3x3 --tiles 4x4", dir / "b.json");
        const nlohmann::json& f = s.at("frames").at(0);
        CHECK(f.at("blocks_stale").get<std::uint64_t>() == 0);
        CHECK(f.at("n_over_ns").get<double>() == Approx(1.0).margin(0.002));
        CHECK(f.at("max_abs_diff_sequential").get<double>() <= 1e-5);
        // The simulation's accounting: every process is listed, and the compositors received messages.
        const nlohmann::json& processes = f.at("simulation").at("processes");
        CHECK(processes.size() == 7);
        for (const auto& p : processes)
            if (p.at("role") == "compositor") CHECK(p.at("messages_in").get<std::uint64_t>() > 0);
        CHECK(f.at("simulation").at("predicted_frame_ms").get<double>() > 0);
    }
    SECTION("SRC at p = 8: local ERT, binary swap") {
        const nlohmann::json s = run(common + " --method src --processes 8", dir / "c.json");
        const nlohmann::json& f = s.at("frames").at(0);
        CHECK(f.at("samples").get<std::uint64_t>() >= f.at("samples_sequential").get<std::uint64_t>());
        CHECK(f.at("max_abs_diff_sequential").get<double>() <= 0.01 + 1e-5);  // local ERT: within the threshold
    }
}

TEST_CASE("the same simulation run twice gives the same N, times and traffic", "[cli][simulation]") {
    const fs::path dir = ertvr::test::tempDir("ertvr-simulate-");
    const fs::path scene = smallScene(dir);
    for (const char* schedule : {"paper", "ready"}) {
        const std::string arguments = "simulate " + scene.string() + " --cost 10,50,2 --processes 16 --schedule " +
                                      schedule + " --no-reference --out " + (dir / "d.png").string();
        const nlohmann::json a = run(arguments, dir / "1.json"), b = run(arguments, dir / "2.json");
        const nlohmann::json &fa = a.at("frames").at(0), &fb = b.at("frames").at(0);
        CHECK(fa.at("samples") == fb.at("samples"));
        CHECK(fa.at("simulation").at("predicted_frame_ms") == fb.at("simulation").at("predicted_frame_ms"));
        CHECK(fa.at("simulation").at("processes") == fb.at("simulation").at("processes"));
        CHECK(fa.at("blocks_stale") == fb.at("blocks_stale"));
    }
}

TEST_CASE("at p = 2 the simulated renderer time agrees with a real run's within 50 %", "[cli][simulation]") {
    // One renderer and one compositor on this machine: the real renderer's CPU time (robust to a
    // loaded machine, unlike its wall time) against the simulated renderer's busy time, with the cost
    // model calibrated here by the command itself. The bound is the model's stated tolerance.
    // The default hydrogen scene: a few hundred ms of rendering, so that the CPU clock's granularity
    // (a scheduler tick, 4 ms here) does not matter.
    const fs::path dir = ertvr::test::tempDir("ertvr-simulate-");
    const fs::path scene = fs::path(ERTVR_SOURCE_DIR) / "deploy/scenes/hydrogen.json";
    const std::string grid = " --renderers 1 --compositors 1 --blocks 2x2x2 --tiles 4x4 --views 1";
    const nlohmann::json simulated =
        run("simulate " + scene.string() + grid + " --cores 2 --no-reference --out " + (dir / "s.png").string(), dir / "s.json");
    const nlohmann::json real = run("render " + scene.string() + grid + " --out " + (dir / "r.png").string(), dir / "r.json");
    const nlohmann::json& sf = simulated.at("frames").at(0);
    const nlohmann::json& rf = real.at("frames").at(0);
    CHECK(sf.at("samples") == rf.at("samples"));
    const double simulatedMs = sf.at("simulation").at("renderer_busy_ms_max").get<double>();
    const double realMs = rf.at("renderers").at(0).at("cpu_ms").get<double>();
    INFO("simulated " << simulatedMs << " ms, real " << realMs << " ms");
    CHECK(simulatedMs == Approx(realMs).epsilon(0.5));
}

TEST_CASE("past the DEALER high-water mark a simulated renderer waits for its compositor: same messages and image",
          "[cli][simulation]") {
    // The ready schedule asks for every block's transparency at the frame's start, one request per
    // block and compositor: 24^3 blocks (cells of 2 voxels) give each of the 2 renderers over two
    // thousand requests to the one compositor at once, past the mark of 1000. A ready wait longer than
    // the frame keeps every reply exact, so what is sent cannot depend on when: the two runs must send
    // the same messages and render the same image.
    const fs::path dir = ertvr::test::tempDir("ertvr-simulate-");
    const fs::path scene = smallScene(dir, 2);
    const std::string common = "simulate " + scene.string() +
                               " --cost 10,50,2 --renderers 2 --compositors 1 --blocks 24x24x24 --tiles 8x8"
                               " --ready-wait 600000 --no-reference";
    const nlohmann::json limited = run(common + " --out " + (dir / "limited.exr").string(), dir / "limited.json");
    const nlohmann::json lifted = run(common + " --dealer-hwm 0 --out " + (dir / "lifted.exr").string(), dir / "lifted.json");
    const nlohmann::json &fl = limited.at("frames").at(0), &fu = lifted.at("frames").at(0);
    const int mark = ertvr::service::kDealerHighWaterMark;
    for (const auto& r : fl.at("renderers")) REQUIRE(r.at("sent").at("transparency_request").at("messages").get<int>() > mark);

    CHECK(fl.at("simulation").at("hwm_waits").get<std::uint64_t>() > 0);
    CHECK(fu.at("simulation").at("hwm_waits").get<std::uint64_t>() == 0);
    const auto processes = [](const nlohmann::json& f, const char* role) {
        std::vector<nlohmann::json> list;
        for (const auto& p : f.at("simulation").at("processes"))
            if (p.at("role") == role) list.push_back(p);
        return list;
    };
    // Each renderer waited in virtual time; the compositor never held more than the mark of one
    // renderer's messages, where without the mark it held more.
    for (const auto& r : processes(fl, "renderer")) CHECK(r.at("hwm_wait_ms").get<double>() > 0);
    CHECK(processes(fl, "compositor").at(0).at("peer_queue_max").get<int>() <= mark);
    CHECK(processes(fu, "compositor").at(0).at("peer_queue_max").get<int>() > mark);
    CHECK(fl.at("blocks_stale") == 0);
    CHECK(fu.at("blocks_stale") == 0);
    CHECK(fl.at("samples") == fu.at("samples"));
    CHECK(fl.at("simulation").at("messages") == fu.at("simulation").at("messages"));
    for (std::size_t r = 0; r < 2; ++r) CHECK(fl.at("renderers").at(r).at("sent") == fu.at("renderers").at(r).at("sent"));
    CHECK(ertvr::maxDifference(ertvr::readImage(dir / "limited.exr"), ertvr::readImage(dir / "lifted.exr")) == 0);
}
