// `ertvr accuracy` as a user runs it, quick, on a small hydrogen atom: the files it promises, and
// error figures that behave as accuracy must (the reference is exact against itself, a coarser step
// errs more than a finer one, ERT only removes samples, empty-space skipping changes nothing).
#include "../common/test_support.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

namespace fs = std::filesystem;

namespace {

// (knob, setting) -> row of accuracy.json
using Rows = std::map<std::pair<std::string, std::string>, nlohmann::json>;

Rows rowsOf(const nlohmann::json& results) {
    Rows rows;
    for (const auto& r : results.at("rows")) rows[{r.at("knob"), r.at("setting")}] = r;
    return rows;
}

}  // namespace

TEST_CASE("ertvr accuracy writes its table, plot and difference images, and the errors order as they must", "[cli]") {
    const fs::path dir = ertvr::test::tempDir("ertvr-accuracy-");
    std::ifstream in(std::string(ERTVR_SOURCE_DIR) + "/deploy/scenes/hydrogen.json");
    nlohmann::json scene = nlohmann::json::parse(in);
    scene["volume"]["size"] = 32;
    scene["camera"].erase("half_height");  // fit the small volume
    scene["image"]["width"] = 64;
    scene["image"]["height"] = 64;
    std::ofstream(dir / "small.json") << scene.dump();

    const fs::path out = dir / "out";
    const std::string command = "cd " + std::string(ERTVR_SOURCE_DIR) + " && " + ERTVR_BINARY_DIR + "/bin/ertvr accuracy " +
                                (dir / "small.json").string() + " --out " + out.string() + " --quick > /dev/null";
    REQUIRE(std::system(command.c_str()) == 0);

    for (const char* file : {"accuracy.csv", "accuracy.json", "accuracy.md", "diff-step.png", "diff-ert.png", "diff-blocks.png"})
        CHECK(fs::exists(out / file));
    if (std::system("python3 -c 'import matplotlib' 2> /dev/null") == 0) CHECK(fs::exists(out / "pareto.png"));

    std::ifstream resultsIn(out / "accuracy.json");
    const nlohmann::json results = nlohmann::json::parse(resultsIn);
    CHECK(results.at("reference").at("step") == 0.125);
    CHECK(results.at("reference").at("precision") == "float64");
    const Rows rows = rowsOf(results);

    const nlohmann::json& reference = rows.at({"reference", "1/8; off; float64"});
    CHECK(reference.at("rmse").get<double>() == 0.0);
    CHECK(reference.at("max_abs").get<double>() == 0.0);

    // The knob alone: a coarser step errs more; the settings that are the reference's own are exact.
    const auto alone = [&](const std::string& knob, const std::string& setting) {
        return rows.at({knob, setting}).at("alone").at("rmse").get<double>();
    };
    CHECK(alone("step", "2") > alone("step", "1"));
    CHECK(alone("step", "1") > alone("step", "1/2"));
    CHECK(alone("step", "1/2") > 0.0);
    CHECK(alone("ert", "off") == 0.0);
    CHECK(alone("ert", "0.9") > alone("ert", "0.99"));
    CHECK(alone("interpolation", "nearest") > 0.0);
    CHECK(alone("interpolation", "trilinear") == 0.0);
    CHECK(alone("precision", "float64") == 0.0);
    CHECK(alone("precision", "float32") < 1e-4);

    // ERT only ever stops rays early: off takes the most samples.
    CHECK(rows.at({"ert", "off"}).at("samples").get<std::uint64_t>() >
          rows.at({"ert", "0.9"}).at("samples").get<std::uint64_t>());

    // Empty-space skipping skips only what adds nothing: the same frame with it on or off, to rounding.
    CHECK(rows.at({"macrocell", "off"}).at("max_abs_to_scene").get<double>() < 1e-5);
    CHECK(rows.at({"macrocell", "off"}).at("alone").at("max_abs").get<double>() < 1e-5);

    for (const auto& [key, row] : rows)
        if (row.at("path") == "distributed") CHECK(row.at("subimage_bytes").get<std::uint64_t>() > 0);
    CHECK(rows.count({"blocks", "2x2x2"}) == 1);
    CHECK(rows.count({"tiles", "4x4"}) == 1);
    // Narrower subimages: fewer bytes, and (ERT none, against the sequential frame) larger errors.
    const auto bytes = [&](const std::string& e) { return rows.at({"encoding", e}).at("subimage_bytes").get<std::uint64_t>(); };
    CHECK(bytes("8bit") < bytes("half"));
    CHECK(bytes("half") < bytes("float"));
    const auto own = [&](const std::string& knob, const std::string& setting) {
        return rows.at({knob, setting}).at("alone").at("max_abs").get<double>();
    };
    CHECK(own("encoding", "float") < 1e-5);
    CHECK(own("encoding", "half") > own("encoding", "float"));
    CHECK(own("encoding", "8bit") > own("encoding", "half"));
    // Without ERT the decomposition changes nothing in the frame.
    CHECK(own("blocks", "2x2x2") < 1e-5);
    CHECK(own("tiles", "4x4") < 1e-5);
    fs::remove_all(dir);
}
