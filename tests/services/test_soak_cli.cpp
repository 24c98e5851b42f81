// `ertvr soak` as a user runs it: a short soak through real processes, and the files it writes.
#include "../common/test_support.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace fs = std::filesystem;

namespace {

const std::string kErtvr = std::string(ERTVR_BINARY_DIR) + "/bin/ertvr";
const std::string kSlab = std::string(ERTVR_SOURCE_DIR) + "/deploy/scenes/slab.json";

int runSoak(const std::string& args, const fs::path& log) {
    return std::system((kErtvr + " soak " + kSlab + " " + args + " > " + log.string() + " 2>&1").c_str());
}

std::string readText(const fs::path& file) {
    std::ifstream in(file);
    return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_CASE("ertvr soak renders every frame and records each process's memory, the frame times and no error", "[cli]") {
    const fs::path dir = ertvr::test::tempDir("ertvr-soak-");
    const int status = runSoak("--frames 20 --warmup 5 --width 32 --height 32 --renderers 2 --compositors 1 "
                               "--blocks 2x2x2 --tiles 2x2 --timeout 20 --out " + (dir / "soak.json").string(),
                               dir / "log.txt");
    INFO(readText(dir / "log.txt"));
    REQUIRE(status == 0);

    std::ifstream in(dir / "soak.json");
    const auto soak = nlohmann::json::parse(in);
    CHECK(soak.at("frames_rendered") == 20);
    CHECK(soak.at("error_count") == 0);
    CHECK(soak.at("errors").empty());
    CHECK(soak.at("image") == nlohmann::json::array({32, 32}));

    // The launcher, 2 renderers and 1 compositor, each with its memory once warm and at the end.
    const auto& processes = soak.at("processes");
    REQUIRE(processes.size() == 4);
    int renderers = 0, compositors = 0;
    for (const auto& p : processes) {
        const std::string role = p.at("role");
        renderers += role == "renderer";
        compositors += role == "compositor";
        for (const char* when : {"start", "end"}) {
            CHECK(p.at(when).at("rss_bytes").get<std::uint64_t>() > 0);
            CHECK(p.at(when).at("hwm_bytes").get<std::uint64_t>() >= p.at(when).at("rss_bytes").get<std::uint64_t>());
        }
        CHECK(p.at("end").at("hwm_bytes").get<std::uint64_t>() >= p.at("start").at("hwm_bytes").get<std::uint64_t>());
        CHECK(p.at("rss_growth_percent").is_number());
    }
    CHECK(processes[0].at("role") == "launcher");
    CHECK(renderers == 2);
    CHECK(compositors == 1);
    CHECK(soak.at("max_rss_growth_percent").is_number());

    // The 15 frames after the warm-up, in order of the percentiles.
    const auto& ms = soak.at("frame_ms");
    CHECK(ms.at("count") == 15);
    CHECK(ms.at("p50").get<double>() > 0);
    CHECK(ms.at("p50").get<double>() <= ms.at("p90").get<double>());
    CHECK(ms.at("p90").get<double>() <= ms.at("p99").get<double>());
    CHECK(ms.at("p99").get<double>() <= ms.at("max").get<double>());
    CHECK(soak.at("rss_timeline").back().at("frame") == 20);
    // The first view again after the last frame: the pipeline still renders it (within the ERT bound).
    CHECK(soak.at("repeat_first_view_max_abs_difference").get<double>() <= 0.01 + 1e-5);

    const std::string report = readText(dir / "soak.md");
    CHECK(report.find("## Resident memory") != std::string::npos);
    CHECK(report.find("| renderer 1 |") != std::string::npos);
    CHECK(report.find("0 errors") != std::string::npos);
    fs::remove_all(dir);
}

TEST_CASE("ertvr soak refuses a warm-up that leaves no frame to measure, and writes nothing", "[cli]") {
    const fs::path dir = ertvr::test::tempDir("ertvr-soak-");
    const int status = runSoak("--frames 5 --warmup 10 --out " + (dir / "out" / "soak.json").string(), dir / "log.txt");
    CHECK(status != 0);
    CHECK(readText(dir / "log.txt").find("--warmup: 10 frames leave none of the 5 to measure") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "out"));
    fs::remove_all(dir);
}
