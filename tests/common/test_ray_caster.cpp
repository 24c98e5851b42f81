// The ray caster against analytic integrals and against itself under changes that must not change
// the image (empty-space skipping, step size, splitting the volume into regions).
#include "compositing.hpp"
#include "sequential_renderer.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace ertvr;
using namespace ertvr::test;

namespace {

constexpr float kA0 = 0.05f;  // opacity of one voxel of the slab
const std::array<float, 3> kColour{1.0f, 0.5f, 0.25f};

Scene slabScene(int size, ViewSpec view = orbitView(0, 0)) {
    return makeScene(size, size, {point(1.0, kColour[0], kColour[1], kColour[2], kA0)}, view);
}

// Centre pixel of an odd-sized image: its ray passes through the middle of the box.
const float* centre(const FrameResult& f) { return f.image.at(f.image.width / 2, f.image.height / 2); }

// Expected pixel for a ray that takes `samples` samples of a constant medium with step `step`.
void checkConstantMedium(const float* p, int samples, double step) {
    const double aStep = 1.0 - std::pow(1.0 - kA0, step);
    const double T = std::pow(1.0 - aStep, samples);
    CHECK(p[3] == Approx(1.0 - T).margin(1e-4));
    for (int c = 0; c < 3; ++c) CHECK(p[c] == Approx(kColour[c] * (1.0 - T)).margin(1e-4));
}

}  // namespace

TEST_CASE("a constant slab of thickness L has transparency exp(-sigma L) and colour c (1 - T)", "[ray_caster]") {
    const Scene scene = slabScene(33);
    SequentialRenderer renderer(scene, constantVolume({16, 8, 8}, {1, 1, 1}, 1.0f), 1);
    const FrameResult f = renderer.render(0);
    const float* p = centre(f);
    const double sigma = -std::log(1.0 - kA0);
    CHECK(p[3] == Approx(1.0 - std::exp(-sigma * 16.0)).margin(1e-4));
    checkConstantMedium(p, 16, 1.0);
}

TEST_CASE("anisotropic spacing: opacity is per voxel of the smallest spacing", "[ray_caster]") {
    // 16 voxels of spacing 2 along x: the ray crosses 32 units of the smallest spacing.
    const Scene scene = slabScene(33);
    SequentialRenderer renderer(scene, constantVolume({16, 8, 8}, {2, 1, 1}, 1.0f), 1);
    checkConstantMedium(centre(renderer.render(0)), 32, 1.0);
}

TEST_CASE("opacity correction: halving the step keeps the slab's opacity", "[ray_caster]") {
    for (double step : {1.0, 0.5, 0.25, 2.0}) {
        Scene scene = slabScene(33);
        scene.render.step = step;
        SequentialRenderer renderer(scene, constantVolume({16, 8, 8}, {1, 1, 1}, 1.0f), 1);
        const FrameResult frame = renderer.render(0);  // the image must outlive the pointer into it
        const float* p = centre(frame);
        INFO("step " << step);
        CHECK(p[3] == Approx(1.0 - std::pow(1.0 - kA0, 16.0)).margin(1e-4));
    }
}

TEST_CASE("views along every axis see the same slab", "[ray_caster]") {
    const std::array<std::pair<double, double>, 6> views{{{0, 0}, {90, 0}, {180, 0}, {270, 0}, {0, 90}, {0, -90}}};
    for (auto [az, el] : views) {
        const Scene scene = slabScene(33, orbitView(az, el));
        SequentialRenderer renderer(scene, constantVolume({12, 12, 12}, {1, 1, 1}, 1.0f), 1);
        INFO("azimuth " << az << " elevation " << el);
        checkConstantMedium(centre(renderer.render(0)), 12, 1.0);
    }
}

TEST_CASE("a view exactly along the diagonal takes ceil(L / dt) samples on the centre ray", "[ray_caster]") {
    const double elevation = std::atan(1.0 / std::sqrt(2.0)) * 180.0 / M_PI;  // direction (1, 1, 1)
    const Scene scene = slabScene(33, orbitView(45, elevation));
    SequentialRenderer renderer(scene, constantVolume({16, 16, 16}, {1, 1, 1}, 1.0f), 1);
    const FrameResult f = renderer.render(0);
    checkConstantMedium(centre(f), static_cast<int>(std::ceil(16.0 * std::sqrt(3.0))), 1.0);
    for (float v : f.image.rgba) REQUIRE(std::isfinite(v));
}

TEST_CASE("a camera inside the volume sees only what is in front of it", "[ray_caster]") {
    Scene scene = slabScene(33);
    scene.camera.projection = Projection::Perspective;
    ViewSpec inside;
    inside.kind = ViewSpec::Kind::LookAt;
    inside.eye = {7.5, 3.5, 3.5};  // the centre of the 16 x 8 x 8 box [-0.5, 15.5] x [-0.5, 7.5]^2
    inside.center = {100, 3.5, 3.5};
    scene.camera.views = {inside};
    SequentialRenderer renderer(scene, constantVolume({16, 8, 8}, {1, 1, 1}, 1.0f), 1);
    checkConstantMedium(centre(renderer.render(0)), 8, 1.0);
}

TEST_CASE("a one-voxel volume is a unit cube of medium", "[ray_caster]") {
    const Scene scene = slabScene(9);
    SequentialRenderer renderer(scene, constantVolume({1, 1, 1}, {1, 1, 1}, 1.0f), 1);
    checkConstantMedium(centre(renderer.render(0)), 1, 1.0);
}

TEST_CASE("nearest and trilinear interpolation agree on a constant volume", "[ray_caster]") {
    Scene scene = slabScene(33, orbitView(30, 20));
    SequentialRenderer trilinear(scene, constantVolume({10, 7, 5}, {1, 1.5, 0.7}, 1.0f), 1);
    scene.render.interpolation = Interpolation::Nearest;
    SequentialRenderer nearest(scene, constantVolume({10, 7, 5}, {1, 1.5, 0.7}, 1.0f), 1);
    CHECK(maxDifference(trilinear.render(0).image, nearest.render(0).image) < 1e-6);
}

TEST_CASE("ERT on and off differ by at most the threshold per channel, and ERT saves samples", "[ray_caster]") {
    Scene scene = makeScene(41, 41, {point(0.0, 0, 0, 1, 0.0f), point(1.0, 1, 1, 1, 0.6f)}, orbitView(25, 15));
    SequentialRenderer off(scene, ballVolume({24, 20, 28}, 0.9), 2);
    scene.render.ertThreshold = 0.99;
    SequentialRenderer on(scene, ballVolume({24, 20, 28}, 0.9), 2);
    const FrameResult a = off.render(0), b = on.render(0);
    CHECK(maxDifference(a.image, b.image) <= 0.01 + 1e-6);
    CHECK(b.counters.samples < a.counters.samples);
    CHECK(b.counters.raysTerminatedEarly > 0);
    CHECK(a.counters.raysTerminatedEarly == 0);
}

TEST_CASE("empty-space skipping keeps the image and takes fewer samples", "[ray_caster]") {
    // Opacity 0 below 0.2: the ball's surroundings (value 0) are empty space.
    Scene scene = makeScene(37, 29, {point(0.2, 0, 0, 0, 0.0f), point(1.0, 1, 0.8f, 0.5f, 0.3f)}, orbitView(35, 25));
    for (double macrocell : {1, 4, 8}) {
        scene.render.macrocellSize = static_cast<int>(macrocell);
        scene.render.emptySpaceSkipping = false;
        SequentialRenderer full(scene, ballVolume({30, 26, 22}, 0.6), 1);
        scene.render.emptySpaceSkipping = true;
        SequentialRenderer skipping(scene, ballVolume({30, 26, 22}, 0.6), 1);
        const FrameResult a = full.render(0), b = skipping.render(0);
        INFO("macrocell " << macrocell);
        // The same samples, but the kernel without skipping steps to them from the ray's entry and the
        // skipping one from each cell's entry: positions differ by float rounding (about 1e-6 of a
        // voxel per step), colours by about that much.
        CHECK(maxDifference(a.image, b.image) <= 1e-5);
        CHECK(b.counters.samples < a.counters.samples);
        CHECK(b.counters.samples + b.counters.samplesSkippedEmpty == a.counters.samples);
    }
}

TEST_CASE("gradients are computed only when shading is on", "[ray_caster][effects]") {
    Scene scene = makeScene(31, 31, {point(0.0, 0, 0, 0, 0.0f), point(1.0, 1, 1, 1, 0.4f)}, orbitView(20, 30));
    SequentialRenderer unshaded(scene, ballVolume({20, 20, 20}, 0.8), 1);
    scene.render.shading.enabled = true;
    SequentialRenderer shaded(scene, ballVolume({20, 20, 20}, 0.8), 1);
    const FrameResult a = unshaded.render(0), b = shaded.render(0);
    CHECK(a.counters.gradientEvaluations == 0);
    CHECK(b.counters.gradientEvaluations > 0);
    CHECK(b.counters.gradientEvaluations <= b.counters.samples);
    CHECK(a.counters.samples == b.counters.samples);
    CHECK(maxDifference(a.image, b.image) > 0.01);  // lighting changes what the ball looks like
}

TEST_CASE("a flat neighbourhood is left unlit: shading a constant volume changes nothing", "[ray_caster][effects]") {
    Scene scene = slabScene(17, orbitView(10, 10));
    SequentialRenderer unshaded(scene, constantVolume({8, 8, 8}, {1, 1, 1}, 1.0f), 1);
    scene.render.shading.enabled = true;
    SequentialRenderer shaded(scene, constantVolume({8, 8, 8}, {1, 1, 1}, 1.0f), 1);
    CHECK(maxDifference(unshaded.render(0).image, shaded.render(0).image) < 1e-6);
}

TEST_CASE("rendering the volume as separate regions composited front to back gives the same image and N",
          "[ray_caster]") {
    // Global sample positions: each region takes exactly the samples inside it, no seams.
    Scene scene = makeScene(45, 39, {point(0.0, 0, 0, 0, 0.0f), point(0.5, 0.2f, 0.4f, 1, 0.1f), point(1.0, 1, 1, 0.3f, 0.5f)},
                            orbitView(33, 21));
    scene.render.macrocellSize = 4;
    const Volume ball = ballVolume({24, 20, 16}, 0.9);
    SequentialRenderer whole(scene, ball, 1);
    const FrameResult reference = whole.render(0);

    const MacrocellGrid& grid = whole.grid();
    TransferFunction function(scene.transfer);
    TransferTable table(function, scene.render.step);
    RayCaster caster(grid, table, scene.render, ball.spacing);
    const Camera camera = Camera::fromView(scene.camera, scene.camera.views[0], volumeBox(ball.dims, ball.spacing),
                                           scene.image.width, scene.image.height);
    const PixelRect rect{0, 0, scene.image.width, scene.image.height};

    // Split every axis in two: 8 regions, visited front to back along the view direction.
    std::vector<CellBox> regions;
    const auto cells = grid.cells();
    for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 2; ++y)
            for (int x = 0; x < 2; ++x) {
                CellBox b;
                const std::array<int, 3> idx{x, y, z};
                for (int a = 0; a < 3; ++a) {
                    const int mid = cells[a] / 2;
                    b.lo[a] = idx[a] == 0 ? 0 : mid;
                    b.hi[a] = idx[a] == 0 ? mid : cells[a];
                }
                regions.push_back(b);
            }
    const Vec3 forward = camera.forward();
    const auto depth = [&](const CellBox& b) {
        Vec3 c;
        for (int a = 0; a < 3; ++a) c[a] = 0.5 * (grid.plane(a, b.lo[a]) + grid.plane(a, b.hi[a])) * ball.spacing[a];
        return dot(c, forward);
    };
    std::sort(regions.begin(), regions.end(), [&](const CellBox& a, const CellBox& b) { return depth(a) < depth(b); });

    SubImage accumulated;
    accumulated.reset(rect);
    std::uint64_t samples = 0;
    for (const CellBox& region : regions) {
        std::array<int, 3> lo{}, hi{};
        for (int a = 0; a < 3; ++a) {
            lo[a] = grid.firstVoxel(a, region.lo[a]);
            hi[a] = grid.firstVoxel(a, region.hi[a]);
        }
        const Brick brick = Brick::extract(ball, lo, hi, caster.requiredGhost());
        SubImage part;
        samples += caster.render(brick, region, camera, rect, nullptr, part, 1).samples;
        compositeUnder(accumulated.pixels.data(), part.pixels.data(), static_cast<std::size_t>(rect.area()));
    }
    const Image composited = imageFromSubImage(accumulated, scene.image.width, scene.image.height);
    CHECK(maxDifference(composited, reference.image) <= 1e-5);
    CHECK(samples == reference.counters.samples);
}

TEST_CASE("float64 accumulation agrees with float32 on a whole frame, and is what the scene asks for",
          "[ray_caster][stability]") {
    Scene scene = makeScene(41, 37, {point(0.0, 0, 0, 0, 0.0f), point(0.5, 0.2f, 0.4f, 1, 0.05f), point(1.0, 1, 1, 0.3f, 0.4f)},
                            orbitView(33, 21));
    const Volume ball = ballVolume({30, 26, 22}, 0.9);
    SequentialRenderer single(scene, ball, 1);
    scene.render.precision = Precision::Float64;
    SequentialRenderer twice(scene, ball, 1);
    const FrameResult a = single.render(0), b = twice.render(0);
    CHECK(maxDifference(a.image, b.image) <= 1e-4);
    CHECK(a.counters.samples == b.counters.samples);
}
