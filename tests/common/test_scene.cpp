// Scene parsing: every field read as given, the defaults, view expansion, path resolution, and the
// error messages (each must name the source and the key path, so a user can find the mistake).
#include "scene.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

using ertvr::GeneratorKind;
using ertvr::Interpolation;
using ertvr::Projection;
using ertvr::Scene;
using ertvr::SceneError;
using ertvr::ViewSpec;
using ertvr::VolumeFormat;
using ertvr::VoxelType;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// Every optional part given, every value different from its default.
json fullScene() {
    return json::parse(R"({
      "description": "all fields",
      "volume": {"generator": "hydrogen", "size": [32, 48, 64], "n": 4, "l": 2, "m": -1, "extent": 40.0,
                 "spacing": [1, 2, 3], "range": [0.125, 0.875]},
      "transfer_function": {"points": [
        {"value": 0, "color": [0, 0, 0], "opacity": 0},
        {"value": 0.5, "color": [1, 0.5, 0.25], "opacity": 0.125}]},
      "camera": {"projection": "perspective", "fov": 45, "up": [0, 1, 0],
                 "orbit": {"azimuth": 30, "elevation": -20, "distance": 100}},
      "image": {"width": 320, "height": 200, "background": [0.25, 0.5, 0.75, 0.5]},
      "render": {"step": 0.5, "ert_threshold": 0.95, "interpolation": "nearest", "macrocell": 16,
                 "empty_space_skipping": false,
                 "effects": {"shading": {"ambient": 0.125, "diffuse": 0.625, "specular": 0.375, "shininess": 64}}}
    })");
}

// Only what is required.
json minimalScene() {
    return json::parse(R"({
      "volume": {"generator": "slab"},
      "transfer_function": {"points": [{"value": 1, "color": [1, 1, 1], "opacity": 0.5}]},
      "camera": {"orbit": {}}
    })");
}

json rawVolume() {
    return json::parse(R"({"file": "ct.raw", "raw": {"dims": [4, 5, 6], "type": "int16"}})");
}

Scene parse(const json& scene) { return ertvr::parseScene(scene, "/scenes", "bad.json"); }

// A scene directory of its own per test, removed afterwards.
class TempDir {
public:
    TempDir() {
        static std::atomic<int> counter{0};
        path_ = fs::temp_directory_path() / ("ertvr-test-scene-" + std::to_string(std::random_device{}()) + "-" +
                                             std::to_string(counter++));
        fs::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ignored;
        fs::remove_all(path_, ignored);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;

    fs::path write(const std::string& name, const std::string& text) const {
        const fs::path file = path_ / name;
        std::ofstream(file) << text;
        return file;
    }
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

// A mutation of a valid scene and the text its error must contain (the source and the key path).
struct Malformed {
    const char* what;
    std::function<void(json&)> mutate;
    const char* expected;
};

void checkAll(const std::vector<Malformed>& cases) {
    for (const Malformed& c : cases) {
        INFO(c.what);
        json scene = fullScene();
        c.mutate(scene);
        CHECK_THROWS_WITH(parse(scene), Catch::Contains(c.expected));
    }
}

}  // namespace

TEST_CASE("a full scene parses with every field as given", "[scene]") {
    const Scene scene = parse(fullScene());
    CHECK(scene.source.empty());
    CHECK(scene.echo == fullScene());

    REQUIRE(scene.volume.generator);
    CHECK_FALSE(scene.volume.file);
    const ertvr::GeneratorSpec& g = *scene.volume.generator;
    CHECK(g.kind == GeneratorKind::Hydrogen);
    CHECK(g.dims == std::array<int, 3>{32, 48, 64});
    CHECK(g.n == 4);
    CHECK(g.l == 2);
    CHECK(g.m == -1);
    CHECK(g.extent == 40.0);
    CHECK(g.spacing == std::array<double, 3>{1, 2, 3});
    CHECK_FALSE(scene.volume.spacing);  // a generator's spacing lives in its spec
    REQUIRE(scene.volume.range);
    CHECK(*scene.volume.range == std::array<double, 2>{0.125, 0.875});

    REQUIRE(scene.transfer.points.size() == 2);
    CHECK(scene.transfer.points[0].value == 0);
    CHECK(scene.transfer.points[0].rgba == std::array<float, 4>{0, 0, 0, 0});
    CHECK(scene.transfer.points[1].value == 0.5);
    CHECK(scene.transfer.points[1].rgba == std::array<float, 4>{1, 0.5f, 0.25f, 0.125f});

    CHECK(scene.camera.projection == Projection::Perspective);
    CHECK(scene.camera.fovDeg == 45);
    CHECK_FALSE(scene.camera.halfHeight);
    CHECK(scene.camera.up.x == 0);
    CHECK(scene.camera.up.y == 1);
    CHECK(scene.camera.up.z == 0);
    REQUIRE(scene.camera.views.size() == 1);
    const ViewSpec& view = scene.camera.views[0];
    CHECK(view.kind == ViewSpec::Kind::Orbit);
    CHECK(view.azimuthDeg == 30);
    CHECK(view.elevationDeg == -20);
    CHECK(view.distance == 100.0);

    CHECK(scene.image.width == 320);
    CHECK(scene.image.height == 200);
    CHECK(scene.image.background == std::array<float, 4>{0.25f, 0.5f, 0.75f, 0.5f});

    CHECK(scene.render.step == 0.5);
    CHECK(scene.render.ertThreshold == 0.95);
    CHECK(scene.render.interpolation == Interpolation::Nearest);
    CHECK(scene.render.macrocellSize == 16);
    CHECK_FALSE(scene.render.emptySpaceSkipping);
    CHECK(scene.render.shading.enabled);
    CHECK(scene.render.shading.ambient == 0.125f);
    CHECK(scene.render.shading.diffuse == 0.625f);
    CHECK(scene.render.shading.specular == 0.375f);
    CHECK(scene.render.shading.shininess == 64.0f);
}

TEST_CASE("omitted optional parts take the documented defaults", "[scene]") {
    const Scene scene = parse(minimalScene());
    const ertvr::GeneratorSpec defaults;
    REQUIRE(scene.volume.generator);
    CHECK(scene.volume.generator->kind == GeneratorKind::Slab);
    CHECK(scene.volume.generator->dims == defaults.dims);
    CHECK(scene.volume.generator->spacing == defaults.spacing);
    CHECK(scene.volume.generator->value == defaults.value);
    CHECK(scene.volume.generator->thickness == defaults.thickness);
    CHECK(scene.volume.generator->axis == 2);
    CHECK_FALSE(scene.volume.range);

    CHECK(scene.camera.projection == Projection::Orthographic);
    CHECK_FALSE(scene.camera.halfHeight);
    CHECK(scene.camera.up.z == 1);
    REQUIRE(scene.camera.views.size() == 1);
    CHECK(scene.camera.views[0].azimuthDeg == 0);
    CHECK(scene.camera.views[0].elevationDeg == 0);
    CHECK_FALSE(scene.camera.views[0].distance);

    CHECK(scene.image.width == 512);
    CHECK(scene.image.height == 512);
    CHECK(scene.image.background == std::array<float, 4>{0, 0, 0, 1});

    CHECK(scene.render.step == 1.0);
    CHECK(scene.render.ertThreshold == 0.99);
    CHECK(scene.render.interpolation == Interpolation::Trilinear);
    CHECK(scene.render.macrocellSize == 8);
    CHECK(scene.render.emptySpaceSkipping);
    CHECK_FALSE(scene.render.shading.enabled);
}

TEST_CASE("generator parameters are read for each kind", "[scene]") {
    json scene = minimalScene();
    scene["volume"] = json::parse(R"({"generator": "slab", "size": 20, "value": 2.5, "thickness": 3, "axis": "x"})");
    const ertvr::GeneratorSpec slab = *parse(scene).volume.generator;
    CHECK(slab.dims == std::array<int, 3>{20, 20, 20});
    CHECK(slab.value == 2.5);
    CHECK(slab.thickness == 3);
    CHECK(slab.axis == 0);

    scene["volume"] = json::parse(R"({"generator": "sphere", "radius": 0.5, "value": 3})");
    const ertvr::GeneratorSpec sphere = *parse(scene).volume.generator;
    CHECK(sphere.kind == GeneratorKind::Sphere);
    CHECK(sphere.radius == 0.5);
    CHECK(sphere.value == 3);

    scene["volume"] = json::parse(R"({"generator": "noise", "seed": 18446744073709551615, "feature": 4})");
    const ertvr::GeneratorSpec noise = *parse(scene).volume.generator;
    CHECK(noise.kind == GeneratorKind::Noise);
    CHECK(noise.seed == std::numeric_limits<std::uint64_t>::max());
    CHECK(noise.feature == 4);
}

TEST_CASE("ring expands to count views evenly spaced in azimuth", "[scene]") {
    json scene = minimalScene();
    scene["camera"] = json::parse(R"({"ring": {"count": 8, "elevation": 15, "azimuth_start": 10, "distance": 50}})");
    const Scene parsed = parse(scene);
    REQUIRE(parsed.camera.views.size() == 8);
    for (int i = 0; i < 8; ++i) {
        const ViewSpec& view = parsed.camera.views[i];
        CHECK(view.kind == ViewSpec::Kind::Orbit);
        CHECK(view.azimuthDeg == Approx(10 + 45.0 * i));
        CHECK(view.elevationDeg == 15);
        CHECK(view.distance == 50.0);
    }

    scene["camera"] = json::parse(R"({"ring": {}})");
    CHECK(parse(scene).camera.views.size() == 24);
}

TEST_CASE("views lists orbit and look_at entries in order", "[scene]") {
    json scene = minimalScene();
    scene["camera"] = json::parse(R"({"half_height": 12, "views": [
        {"look_at": {"eye": [1, 2, 3], "center": [4, 5, 6]}},
        {"orbit": {"azimuth": -45, "elevation": 90}}]})");
    const Scene parsed = parse(scene);
    CHECK(parsed.camera.halfHeight == 12.0);
    REQUIRE(parsed.camera.views.size() == 2);
    const ViewSpec& lookAt = parsed.camera.views[0];
    CHECK(lookAt.kind == ViewSpec::Kind::LookAt);
    CHECK(lookAt.eye.x == 1);
    CHECK(lookAt.eye.z == 3);
    CHECK(lookAt.center.y == 5);
    CHECK(parsed.camera.views[1].kind == ViewSpec::Kind::Orbit);
    CHECK(parsed.camera.views[1].azimuthDeg == -45);
    CHECK(parsed.camera.views[1].elevationDeg == 90);
}

TEST_CASE("file volumes resolve relative paths against the scene's folder", "[scene]") {
    json scene = minimalScene();
    scene["volume"] = json::parse(R"({"file": "data/head.nhdr", "format": "nrrd", "spacing": [0.5, 0.5, 2]})");
    const Scene relative = ertvr::parseScene(scene, "/scenes/here", "s.json");
    CHECK(relative.volume.file == fs::path("/scenes/here") / "data/head.nhdr");
    CHECK(relative.volume.format == VolumeFormat::Nrrd);
    CHECK_FALSE(relative.volume.raw);
    CHECK_FALSE(relative.volume.generator);
    CHECK(relative.volume.spacing == std::array<double, 3>{0.5, 0.5, 2});

    scene["volume"] = json::parse(R"({"file": "/abs/chest.nii.gz"})");
    const Scene absolute = ertvr::parseScene(scene, "/scenes/here", "s.json");
    CHECK(absolute.volume.file == fs::path("/abs/chest.nii.gz"));
    CHECK(absolute.volume.format == VolumeFormat::Auto);
}

TEST_CASE("raw layouts are read, with the volume's spacing", "[scene]") {
    json scene = minimalScene();
    scene["volume"] = json::parse(R"({"file": "ct.dat", "spacing": [1, 1, 2.5],
        "raw": {"dims": [256, 256, 108], "type": "uint16", "endian": "big", "header_bytes": 512}})");
    const Scene parsed = parse(scene);
    CHECK(parsed.volume.format == VolumeFormat::Raw);  // .dat with a layout is raw
    REQUIRE(parsed.volume.raw);
    CHECK(parsed.volume.raw->dims == std::array<int, 3>{256, 256, 108});
    CHECK(parsed.volume.raw->type == VoxelType::UInt16);
    CHECK(parsed.volume.raw->bigEndian);
    CHECK(parsed.volume.raw->headerBytes == 512);
    CHECK(parsed.volume.raw->spacing == std::array<double, 3>{1, 1, 2.5});

    scene["volume"] = rawVolume();
    const Scene defaults = parse(scene);
    REQUIRE(defaults.volume.raw);
    CHECK_FALSE(defaults.volume.raw->bigEndian);
    CHECK(defaults.volume.raw->headerBytes == 0);
    CHECK(defaults.volume.raw->spacing == std::array<double, 3>{1, 1, 1});
}

TEST_CASE("messages have the documented shape", "[scene][errors]") {
    json scene = fullScene();
    scene["render"]["step"] = -1;
    CHECK_THROWS_AS(parse(scene), SceneError);
    CHECK_THROWS_WITH(parse(scene), "bad.json: render.step: expected a number in (0, 64], got -1");

    scene = fullScene();
    scene["stepp"] = 1;
    CHECK_THROWS_WITH(parse(scene), "bad.json: (top level): unknown key 'stepp'");

    scene = fullScene();
    scene["camera"].erase("orbit");
    CHECK_THROWS_WITH(parse(scene), "bad.json: camera: missing required key 'orbit', 'look_at', 'views' or 'ring'");

    CHECK_THROWS_WITH(parse(json::array({1, 2})), "bad.json: (top level): expected an object, got [1,2]");
}

TEST_CASE("malformed top level, image and render settings name their key", "[scene][errors]") {
    checkAll({
        {"unknown top-level key", [](json& s) { s["stepp"] = 1; }, "bad.json: (top level): unknown key 'stepp'"},
        {"unknown nested key", [](json& s) { s["render"]["stepp"] = 1; }, "bad.json: render: unknown key 'stepp'"},
        {"missing volume", [](json& s) { s.erase("volume"); }, "bad.json: (top level): missing required key 'volume'"},
        {"description not a string", [](json& s) { s["description"] = 3; }, "bad.json: description: expected a string"},
        {"step negative", [](json& s) { s["render"]["step"] = -1; }, "bad.json: render.step: expected"},
        {"step zero", [](json& s) { s["render"]["step"] = 0; }, "bad.json: render.step: expected"},
        {"step a string", [](json& s) { s["render"]["step"] = "1"; }, "bad.json: render.step: expected"},
        {"step infinite", [](json& s) { s["render"]["step"] = std::numeric_limits<double>::infinity(); },
         "bad.json: render.step: expected a number in (0, 64], got inf"},
        {"step NaN", [](json& s) { s["render"]["step"] = std::numeric_limits<double>::quiet_NaN(); },
         "bad.json: render.step: expected a number in (0, 64], got nan"},
        {"ert_threshold 1.5", [](json& s) { s["render"]["ert_threshold"] = 1.5; }, "bad.json: render.ert_threshold"},
        {"interpolation cubic", [](json& s) { s["render"]["interpolation"] = "cubic"; },
         "bad.json: render.interpolation: expected one of \"trilinear\", \"nearest\", got \"cubic\""},
        {"macrocell 0", [](json& s) { s["render"]["macrocell"] = 0; }, "bad.json: render.macrocell"},
        {"empty_space_skipping 1", [](json& s) { s["render"]["empty_space_skipping"] = 1; },
         "bad.json: render.empty_space_skipping: expected true or false"},
        {"shading ambient 2", [](json& s) { s["render"]["effects"]["shading"]["ambient"] = 2; },
         "bad.json: render.effects.shading.ambient"},
        {"shading a string", [](json& s) { s["render"]["effects"]["shading"] = "on"; },
         "bad.json: render.effects.shading: expected true, false or an object"},
        {"width 0", [](json& s) { s["image"]["width"] = 0; },
         "bad.json: image.width: expected an integer in [1, 16384]"},
        {"width 5.5", [](json& s) { s["image"]["width"] = 5.5; }, "bad.json: image.width"},
        {"width 5.0", [](json& s) { s["image"]["width"] = 5.0; }, "bad.json: image.width"},
        {"height a string", [](json& s) { s["image"]["height"] = "512"; }, "bad.json: image.height"},
        {"background with 5 entries", [](json& s) { s["image"]["background"] = {0, 0, 0, 1, 1}; },
         "bad.json: image.background: expected an array of 3 or 4 numbers in [0, 1]"},
        {"background entry 2", [](json& s) { s["image"]["background"] = {0, 2, 0}; }, "bad.json: image.background[1]"},
    });
}

TEST_CASE("malformed transfer functions name their key", "[scene][errors]") {
    checkAll({
        {"points empty", [](json& s) { s["transfer_function"]["points"] = json::array(); },
         "bad.json: transfer_function.points: expected a non-empty array"},
        {"points missing", [](json& s) { s["transfer_function"].erase("points"); },
         "bad.json: transfer_function: missing required key 'points'"},
        {"values not increasing", [](json& s) { s["transfer_function"]["points"][1]["value"] = 0; },
         "bad.json: transfer_function.points[1].value: expected a number > 0"},
        {"opacity 2", [](json& s) { s["transfer_function"]["points"][1]["opacity"] = 2; },
         "bad.json: transfer_function.points[1].opacity"},
        {"colour with 2 entries", [](json& s) { s["transfer_function"]["points"][0]["color"] = {1, 1}; },
         "bad.json: transfer_function.points[0].color: expected an array of 3 numbers in [0, 1]"},
        {"unknown point key", [](json& s) { s["transfer_function"]["points"][0]["colour"] = {1, 1, 1}; },
         "bad.json: transfer_function.points[0]: unknown key 'colour'"},
    });
}

TEST_CASE("malformed volumes name their key", "[scene][errors]") {
    checkAll({
        {"both file and generator", [](json& s) { s["volume"]["file"] = "x.nrrd"; },
         "bad.json: volume: expected exactly one of 'file' or 'generator', got 'file' and 'generator'"},
        {"neither file nor generator", [](json& s) { s["volume"].erase("generator"); },
         "bad.json: volume: missing required key 'file' or 'generator'"},
        {"unknown generator", [](json& s) { s["volume"]["generator"] = "torus"; }, "bad.json: volume.generator"},
        {"hydrogen l >= n", [](json& s) { s["volume"]["l"] = 4; },
         "bad.json: volume.l: expected an integer in [0, 3] (0 <= l < n), got 4"},
        {"hydrogen |m| > l", [](json& s) { s["volume"]["m"] = -3; }, "bad.json: volume.m"},
        {"hydrogen n 1 with the default l", [](json& s) { s["volume"] = {{"generator", "hydrogen"}, {"n", 1}}; },
         "bad.json: volume: missing required key 'l'"},
        {"hydrogen extent 0", [](json& s) { s["volume"]["extent"] = 0; }, "bad.json: volume.extent"},
        {"key of another generator", [](json& s) { s["volume"]["radius"] = 0.5; },
         "bad.json: volume.radius: only allowed with generator \"sphere\""},
        {"size 0", [](json& s) { s["volume"]["size"] = 0; }, "bad.json: volume.size"},
        {"size entry too large", [](json& s) { s["volume"]["size"] = {8, 8, 5000}; }, "bad.json: volume.size[2]"},
        {"spacing negative", [](json& s) { s["volume"]["spacing"] = {1, -1, 1}; }, "bad.json: volume.spacing[1]"},
        {"range lo >= hi", [](json& s) { s["volume"]["range"] = {1, 1}; }, "bad.json: volume.range"},
        {"raw type int64", [](json& s) { s["volume"] = rawVolume(); s["volume"]["raw"]["type"] = "int64"; },
         "bad.json: volume.raw.type"},
        {"raw dims missing", [](json& s) { s["volume"] = rawVolume(); s["volume"]["raw"].erase("dims"); },
         "bad.json: volume.raw: missing required key 'dims'"},
        {"raw dims with 2 entries", [](json& s) { s["volume"] = rawVolume(); s["volume"]["raw"]["dims"] = {4, 4}; },
         "bad.json: volume.raw.dims"},
        {"raw missing for a .raw file", [](json& s) { s["volume"] = rawVolume(); s["volume"].erase("raw"); },
         "bad.json: volume: missing required key 'raw'"},
        {"raw for an nrrd file", [](json& s) { s["volume"] = rawVolume(); s["volume"]["format"] = "nrrd"; },
         "bad.json: volume.raw: only allowed with"},
        {"generator key for a file", [](json& s) { s["volume"] = rawVolume(); s["volume"]["size"] = 8; },
         "bad.json: volume.size: only allowed with"},
        {"empty file name", [](json& s) { s["volume"] = {{"file", ""}}; }, "bad.json: volume.file"},
    });
}

TEST_CASE("malformed cameras name their key", "[scene][errors]") {
    checkAll({
        {"projection fisheye", [](json& s) { s["camera"]["projection"] = "fisheye"; }, "bad.json: camera.projection"},
        {"fov with orthographic", [](json& s) { s["camera"]["projection"] = "orthographic"; },
         "bad.json: camera.fov: only allowed with \"projection\": \"perspective\""},
        {"fov 180", [](json& s) { s["camera"]["fov"] = 180; }, "bad.json: camera.fov: expected a number in (0, 180)"},
        {"half_height with perspective", [](json& s) { s["camera"]["half_height"] = 3; },
         "bad.json: camera.half_height: only allowed with"},
        {"both orbit and look_at",
         [](json& s) { s["camera"]["look_at"] = {{"eye", {0, 0, 1}}, {"center", {0, 0, 0}}}; },
         "bad.json: camera: expected exactly one of 'orbit', 'look_at', 'views' or 'ring', got 'orbit' and 'look_at'"},
        {"no view", [](json& s) { s["camera"].erase("orbit"); }, "bad.json: camera: missing required key 'orbit'"},
        {"elevation 91", [](json& s) { s["camera"]["orbit"]["elevation"] = 91; }, "bad.json: camera.orbit.elevation"},
        {"distance 0", [](json& s) { s["camera"]["orbit"]["distance"] = 0; }, "bad.json: camera.orbit.distance"},
        {"look_at eye == center",
         [](json& s) {
             s["camera"].erase("orbit");
             s["camera"]["look_at"] = {{"eye", {1, 2, 3}}, {"center", {1, 2, 3}}};
         },
         "bad.json: camera.look_at.center: expected a point different from eye"},
        {"look_at without center",
         [](json& s) {
             s["camera"].erase("orbit");
             s["camera"]["look_at"] = {{"eye", {1, 2, 3}}};
         },
         "bad.json: camera.look_at: missing required key 'center'"},
        {"up zero", [](json& s) { s["camera"]["up"] = {0, 0, 0}; }, "bad.json: camera.up: expected a non-zero vector"},
        {"ring count 0",
         [](json& s) {
             s["camera"].erase("orbit");
             s["camera"]["ring"] = {{"count", 0}};
         },
         "bad.json: camera.ring.count: expected an integer in [1, 3600], got 0"},
        {"views empty",
         [](json& s) {
             s["camera"].erase("orbit");
             s["camera"]["views"] = json::array();
         },
         "bad.json: camera.views: expected a non-empty array of views"},
        {"views entry with both kinds",
         [](json& s) {
             s["camera"].erase("orbit");
             s["camera"]["views"] = json::parse(R"([{"orbit": {}}, {"orbit": {}, "look_at": {}}])");
         },
         "bad.json: camera.views[1]: expected exactly one of 'orbit' or 'look_at'"},
    });
}

TEST_CASE("loadScene reads a file and reports file errors", "[scene][errors]") {
    const TempDir dir;
    const fs::path good = dir.write("good.json", minimalScene().dump());
    const Scene scene = ertvr::loadScene(good);
    CHECK(scene.source == good);
    CHECK(scene.echo == minimalScene());

    json withFile = minimalScene();
    withFile["volume"] = {{"file", "vol.nrrd"}};
    const Scene relative = ertvr::loadScene(dir.write("file.json", withFile.dump()));
    CHECK(relative.volume.file == dir.path() / "vol.nrrd");

    const fs::path missing = dir.path() / "missing.json";
    CHECK_THROWS_WITH(ertvr::loadScene(missing), missing.string() + ": cannot open scene file");
    CHECK_THROWS_WITH(ertvr::loadScene(dir.path()), Catch::Contains("cannot open scene file"));

    const fs::path invalid = dir.write("invalid.json", R"({"volume": )");
    CHECK_THROWS_WITH(ertvr::loadScene(invalid), Catch::StartsWith(invalid.string() + ": invalid JSON: "));

    // nlohmann refuses numbers that overflow a double rather than producing inf.
    json huge = minimalScene();
    huge["render"] = {{"step", 12345}};
    std::string text = huge.dump();
    text.replace(text.find("12345"), 5, "1e400");
    const fs::path overflow = dir.write("overflow.json", text);
    CHECK_THROWS_WITH(ertvr::loadScene(overflow),
                      Catch::StartsWith(overflow.string() + ": invalid JSON: ") && Catch::Contains("1e400"));

    json bad = minimalScene();
    bad["render"] = {{"step", 0}};
    const fs::path badStep = dir.write("bad-step.json", bad.dump());
    CHECK_THROWS_WITH(ertvr::loadScene(badStep), Catch::StartsWith(badStep.string() + ": render.step: "));
}

TEST_CASE("every shipped scene parses", "[scene]") {
    const fs::path folder = fs::path(ERTVR_SOURCE_DIR) / "deploy" / "scenes";
    int count = 0;
    for (const auto& entry : fs::directory_iterator(folder)) {
        if (entry.path().extension() != ".json") continue;
        INFO(entry.path().string());
        CHECK_NOTHROW(ertvr::loadScene(entry.path()));
        ++count;
    }
    CHECK(count >= 6);

    const Scene hydrogen = ertvr::loadScene(folder / "hydrogen.json");
    REQUIRE(hydrogen.volume.generator);
    CHECK(hydrogen.volume.generator->kind == GeneratorKind::Hydrogen);
    CHECK(hydrogen.volume.generator->dims == std::array<int, 3>{256, 256, 256});
    CHECK_FALSE(hydrogen.render.shading.enabled);
    CHECK(ertvr::loadScene(folder / "hydrogen-shaded.json").render.shading.enabled);

    const Scene head = ertvr::loadScene(folder / "ct-head.json");
    REQUIRE(head.volume.file);
    const fs::path expected = fs::path(ERTVR_SOURCE_DIR) / "data" / "ct-head" / "ct-head.nhdr";
    CHECK(head.volume.file->lexically_normal() == expected.lexically_normal());
}

TEST_CASE("render.precision selects the accumulation type", "[scene]") {
    json scene = fullScene();
    scene["render"]["precision"] = "float64";
    CHECK(parse(scene).render.precision == ertvr::Precision::Float64);
    scene["render"].erase("precision");
    CHECK(parse(scene).render.precision == ertvr::Precision::Float32);
    scene["render"]["precision"] = "float16";
    CHECK_THROWS_WITH(parse(scene), Catch::Contains("bad.json: render.precision"));
}
