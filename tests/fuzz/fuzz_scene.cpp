// libFuzzer harness for the scene parser: the input is a scene file's bytes, parsed as loadScene
// does (JSON syntax errors are nlohmann::json exceptions there too, turned into SceneError) and
// validated by parseScene. Anything else thrown, or any sanitizer report, is a finding.
//
// A scene the parser accepts must be renderable as far as the scene alone decides: its transfer
// function builds the renderer's table for the scene's step, and every lookup gives premultiplied
// RGBA in [0, 1].
#include "scene.hpp"
#include "transfer_function.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace {

void require(bool ok, const char* what) {
    if (ok) return;
    std::fprintf(stderr, "fuzz_scene: %s\n", what);
    std::abort();
}

bool unitRgba(const ertvr::Rgba& c) {
    for (const float v : {c.r, c.g, c.b, c.a})
        if (!(v >= 0.0f && v <= 1.0f)) return false;
    return c.r <= c.a + 1e-6f && c.g <= c.a + 1e-6f && c.b <= c.a + 1e-6f;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(data, data + size);
    } catch (const nlohmann::json::exception&) {
        return 0;
    }
    ertvr::Scene scene;
    try {
        scene = ertvr::parseScene(json, "/fuzz", "fuzz.json");
    } catch (const ertvr::SceneError&) {
        return 0;
    }
    require(!scene.camera.views.empty(), "a scene without views was accepted");
    require(!scene.transfer.points.empty(), "a scene without transfer function points was accepted");

    const ertvr::TransferFunction function(scene.transfer);
    const ertvr::TransferTable table(function, scene.render.step);
    const double lo = function.domainMin(), hi = function.domainMax();
    for (const double value : {lo, hi, lo + (hi - lo) / 3, lo - 1, hi + 1})
        require(unitRgba(table.lookup(static_cast<float>(value))), "a transfer table lookup left [0, 1]");
    require(unitRgba(table.lookup(std::numeric_limits<float>::quiet_NaN())), "the lookup of NaN left [0, 1]");
    return 0;
}
