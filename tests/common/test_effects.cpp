// Effects only when asked for: an effect that is off does no work, which the kernel's counters show
// (test_ray_caster.cpp covers gradients with shading off; this file the other effects).
#include "sequential_renderer.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <bit>
#include <cstdint>
#include <vector>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// Transparent below 0.2, so a ball of value 1 in a zero volume leaves plenty of empty macrocells.
const std::vector<ControlPoint> kBallPoints{point(0.2, 0, 0, 0, 0.0f), point(1.0, 1, 0.8f, 0.5f, 0.5f)};

}  // namespace

TEST_CASE("effects off: without empty-space skipping no macrocell is empty and no sample is skipped", "[effects]") {
    Scene scene = makeScene(37, 29, kBallPoints, orbitView(35, 25));
    scene.render.macrocellSize = 4;
    const Volume ball = ballVolume({30, 26, 22}, 0.6);
    scene.render.emptySpaceSkipping = true;
    SequentialRenderer skipping(scene, ball, 1);
    scene.render.emptySpaceSkipping = false;
    SequentialRenderer full(scene, ball, 1);
    const FrameResult on = skipping.render(0), off = full.render(0);
    // The scene has empty space to skip: with skipping on, cells are empty and samples skipped.
    REQUIRE(skipping.grid().emptyCellCount() > 0);
    REQUIRE(on.counters.samplesSkippedEmpty > 0);
    CHECK(full.grid().emptyCellCount() == 0);
    CHECK(off.counters.samplesSkippedEmpty == 0);
    CHECK(off.counters.samples == on.counters.samples + on.counters.samplesSkippedEmpty);
}

TEST_CASE("effects off: with ERT off no ray stops early and no pixel is skipped, even behind opaque blocks",
          "[effects]") {
    // Dense enough that ERT at 0.99 stops rays inside the ball.
    Scene scene = makeScene(33, 33, {point(0.0, 0, 0, 0, 0.0f), point(1.0, 1, 1, 1, 0.6f)}, orbitView(25, 15));
    const Volume ball = ballVolume({24, 20, 28}, 0.9);
    // A distributed renderer passes the transparency in front of its block: here every other pixel
    // is already opaque (T_in = 0) and the rest half transparent.
    const PixelRect rect{0, 0, 33, 33};
    std::vector<float> transparencyIn(static_cast<std::size_t>(rect.area()));
    for (std::size_t i = 0; i < transparencyIn.size(); ++i) transparencyIn[i] = i % 2 ? 0.0f : 0.5f;

    RenderCounters counters[2];
    for (bool ert : {true, false}) {
        scene.render.ertThreshold = ert ? 0.99 : 1.0;
        SequentialRenderer renderer(scene, ball, 1);
        TransferTable table(TransferFunction(scene.transfer), scene.render.step);
        RayCaster caster(renderer.grid(), table, scene.render, ball.spacing);
        CHECK((caster.epsilon() == 0.0f) == !ert);
        const Camera camera = Camera::fromView(scene.camera, scene.camera.views[0], volumeBox(ball.dims, ball.spacing),
                                               rect.width(), rect.height());
        SubImage out;
        RenderCounters& n = counters[ert ? 1 : 0];
        n = caster.render(renderer.brick(), renderer.grid().all(), camera, rect, transparencyIn.data(), out, 1);
        n += renderer.render(0).counters;  // and the whole frame with T_in = 1
    }
    const RenderCounters& off = counters[0];
    const RenderCounters& on = counters[1];
    REQUIRE(on.raysTerminatedEarly > 0);
    REQUIRE(on.pixelsSkippedOpaque == static_cast<std::uint64_t>(rect.area() / 2));
    CHECK(off.raysTerminatedEarly == 0);
    CHECK(off.pixelsSkippedOpaque == 0);
    CHECK(off.samples > on.samples);
}

TEST_CASE("effects off: at step 1 the transfer table applies no opacity correction", "[effects]") {
    // correctOpacity(a, 1) = 1 - exp(log(1 - a)) in double returns, once rounded to float, the float
    // it was given: checked here on every 1024th float in [0, 1] (about a million values; all of
    // them were checked once, with the same result).
    std::uint64_t checked = 0, changed = 0;
    for (std::uint32_t bits = 0; bits <= std::bit_cast<std::uint32_t>(1.0f); bits += 1024) {
        const float a = std::bit_cast<float>(bits);
        ++checked;
        if (static_cast<float>(correctOpacity(a, 1.0)) != a) ++changed;
    }
    CHECK(checked > 1000000);
    CHECK(changed == 0);
    // A step other than 1 does correct: the check above could fail.
    CHECK(static_cast<float>(correctOpacity(0.3f, 0.5)) != 0.3f);

    // The table's nodes at step 1 hold the function's opacity and premultiplied colour unchanged.
    // 5 nodes over [0, 1]: values 0, 0.25, ... sit exactly on nodes, where lookup() interpolates nothing.
    const TransferFunction function({{point(0.0, 0.1f, 0.2f, 0.3f, 0.0f), point(0.5, 1, 0.5f, 0.25f, 0.37f),
                                      point(1.0, 0.3f, 0.9f, 1, 0.999f)}});
    const TransferTable table(function, 1.0, 5);
    for (float value : {0.0f, 0.25f, 0.5f, 0.75f, 1.0f}) {
        const auto expected = function.evaluate(value);
        const Rgba s = table.lookup(value);
        INFO("value " << value);
        CHECK(s.a == expected[3]);
        CHECK(s.r == expected[0] * expected[3]);
        CHECK(s.g == expected[1] * expected[3]);
        CHECK(s.b == expected[2] * expected[3]);
    }
}

TEST_CASE("effects off: without shading the brick has one ghost voxel and the shading parameters change nothing",
          "[effects]") {
    Scene scene = makeScene(31, 31, {point(0.0, 0, 0, 0, 0.0f), point(1.0, 1, 1, 1, 0.4f)}, orbitView(20, 30));
    const Volume ball = ballVolume({20, 18, 16}, 0.8);
    SequentialRenderer unshaded(scene, ball, 1);
    CHECK(unshaded.brick().ghost() == 1);
    CHECK(unshaded.brick().dims() == std::array<int, 3>{22, 20, 18});
    const FrameResult reference = unshaded.render(0);

    // Shading parameters set but shading off: bit-identical image, no gradient.
    scene.render.shading.ambient = 0.05f;
    scene.render.shading.diffuse = 0.3f;
    scene.render.shading.specular = 0.9f;
    scene.render.shading.shininess = 3;
    SequentialRenderer parametrised(scene, ball, 1);
    const FrameResult f = parametrised.render(0);
    CHECK(f.counters.gradientEvaluations == 0);
    CHECK(maxDifference(f.image, reference.image) == 0.0);

    // The unshaded kernel reads nothing beyond that one ghost voxel: given a brick with two it
    // renders the same samples and pixels (to float rounding: sample positions are brick-local, so
    // they round differently when the brick starts one voxel further out).
    TransferTable table(TransferFunction(scene.transfer), scene.render.step);
    RayCaster caster(unshaded.grid(), table, scene.render, ball.spacing);
    CHECK(caster.requiredGhost() == 1);
    const Brick wide = Brick::extract(ball, {0, 0, 0}, ball.dims, 2);
    const Camera camera =
        Camera::fromView(scene.camera, scene.camera.views[0], volumeBox(ball.dims, ball.spacing), 31, 31);
    SubImage out;
    const RenderCounters n = caster.render(wide, unshaded.grid().all(), camera, {0, 0, 31, 31}, nullptr, out, 1);
    CHECK(n.samples == reference.counters.samples);
    CHECK(maxDifference(imageFromSubImage(out, 31, 31), reference.image) <= 1e-6);

    // With shading on, two ghost voxels for the central differences.
    scene.render.shading.enabled = true;
    SequentialRenderer shaded(scene, ball, 1);
    CHECK(shaded.brick().ghost() == 2);
    CHECK(RayCaster(shaded.grid(), table, scene.render, ball.spacing).requiredGhost() == 2);
    CHECK(shaded.render(0).counters.gradientEvaluations > 0);
}
