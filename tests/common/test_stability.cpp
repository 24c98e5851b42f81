// Numerical stability of the renderer: long runs of nearly transparent samples, opacity correction
// at its extremes, rays that run exactly along block faces and through block corners, compositing in
// any grouping, degenerate image shapes and cameras.
#include "block_grid.hpp"
#include "compositing.hpp"
#include "sequential_renderer.hpp"
#include "tile_compositor.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// Every channel finite, alpha in [0, 1].
bool wellFormed(const Image& image) {
    for (std::size_t i = 0; i < image.rgba.size(); ++i) {
        if (!std::isfinite(image.rgba[i])) return false;
        if (i % 4 == 3 && (image.rgba[i] < 0.0f || image.rgba[i] > 1.0f)) return false;
    }
    return true;
}

Camera cameraOf(const Scene& scene, const Volume& volume) {
    return Camera::fromView(scene.camera, scene.camera.views[0], volumeBox(volume.dims, volume.spacing), scene.image.width,
                            scene.image.height);
}

struct SplitResult {
    Image image;
    std::uint64_t samples = 0;
};

// Renders every block of a BlockGrid separately over the whole image and composites the subimages
// front to back in BlockGrid::frontToBack order.
SplitResult renderSplit(const Scene& scene, const Volume& volume, const SequentialRenderer& whole, std::array<int, 3> counts) {
    const MacrocellGrid& grid = whole.grid();
    TransferFunction function(scene.transfer);
    TransferTable table(function, scene.render.step);
    RayCaster caster(grid, table, scene.render, volume.spacing);
    const Camera camera = cameraOf(scene, volume);
    const PixelRect rect{0, 0, scene.image.width, scene.image.height};
    BlockGrid blocks(grid, volume.spacing, counts);

    SubImage accumulated;
    accumulated.reset(rect);
    SplitResult result;
    for (int id : blocks.frontToBack(camera)) {
        const Block& b = blocks.block(id);
        const Brick brick = Brick::extract(volume, b.voxelLo, b.voxelHi, caster.requiredGhost());
        SubImage part;
        result.samples += caster.render(brick, b.cells, camera, rect, nullptr, part, 1).samples;
        compositeUnder(accumulated.pixels.data(), part.pixels.data(), static_cast<std::size_t>(rect.area()));
    }
    result.image = imageFromSubImage(accumulated, scene.image.width, scene.image.height);
    return result;
}

ViewSpec lookAt(Vec3 eye, Vec3 centre) {
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = eye;
    view.center = centre;
    return view;
}

}  // namespace

TEST_CASE("stability: thousands of nearly transparent samples", "[stability]") {
    // 5000 voxels along z at step 0.25: 20000 samples on the one ray of a 1 x 1 image (its pixel
    // centre maps to the middle of the view), each with opacity about 1e-6.
    const double step = 0.25;
    const double target = 1e-6;
    const double a0 = 1.0 - std::pow(1.0 - target, 1.0 / step);  // one voxel's opacity giving `target` per sample
    Scene scene = makeScene(1, 1, {point(1.0, 1, 1, 1, static_cast<float>(a0))}, orbitView(0, 90));
    scene.render.step = step;
    const Volume volume = constantVolume({4, 4, 5000}, {1, 1, 1}, 1.0f);

    TransferFunction function(scene.transfer);
    TransferTable table(function, step);
    const double a = table.lookup(1.0f).a;  // the per-sample opacity the kernel reads (a float)
    REQUIRE(a == Approx(target).epsilon(1e-3));

    double relative[2] = {0, 0};
    for (Precision precision : {Precision::Float64, Precision::Float32}) {
        scene.render.precision = precision;
        SequentialRenderer renderer(scene, volume, 1);
        const FrameResult f = renderer.render(0);
        REQUIRE(f.counters.samples >= 19990);
        // 1 - prod(1 - a_k) = 1 - exp(sum log(1 - a_k)), in double.
        const double expected = -std::expm1(static_cast<double>(f.counters.samples) * std::log1p(-a));
        const double opacity = f.image.at(0, 0)[3];
        relative[precision == Precision::Float64 ? 0 : 1] = std::abs(opacity - expected) / expected;
        INFO("samples " << f.counters.samples << " expected opacity " << expected << " got " << opacity);
    }
    INFO("relative error float64 " << relative[0] << " float32 " << relative[1]);
    CHECK(relative[0] <= 1e-5);
    // Float32 is worse: T *= 1 - a is done in float. 1 - a rounds to a float just below 1 (spacing
    // 6e-8 there), so the effective a = 1e-6 becomes 1.0133e-6 (+1.3 percent), and the product T is
    // rounded again on each of the 20000 samples, a bias that adds up along the ray (+1 percent
    // more). Float64 is limited only by the float image pixel (T ~ 0.98 to 6e-8). Measured on
    // x86-64: float32 2.34e-2 relative, float64 9.0e-7.
    CHECK(relative[1] <= 0.05);
}

TEST_CASE("stability: opacity correction at alpha 0 and 1 and extreme steps", "[stability]") {
    for (double a0 : {0.0, 1e-12, 0.5, 1.0 - 1e-9, 1.0}) {
        for (double step : {1e-3, 16.0}) {
            INFO("a0 " << a0 << " step " << step);
            const double a = correctOpacity(a0, step);
            CHECK(std::isfinite(a));
            CHECK(a >= 0.0);
            CHECK(a <= 1.0);
            if (a0 == 0.0) CHECK(a == 0.0);
            if (a0 == 1.0) CHECK(a == 1.0);
            if (a0 == 0.5) CHECK(a == Approx(1.0 - std::pow(0.5, step)).epsilon(1e-12));
            if (a0 > 0.0) CHECK(a > 0.0);

            TransferTable table(TransferFunction({{point(0.0, 1, 1, 1, static_cast<float>(a0))}}), step);
            for (float v : {-1.0f, 0.0f, 0.5f, 2.0f}) {
                const Rgba s = table.lookup(v);
                CHECK(std::isfinite(s.a));
                CHECK(s.a >= 0.0f);
                CHECK(s.a <= 1.0f);
                CHECK(s.r <= s.a);
                if (a0 == 0.0) CHECK(s.a == 0.0f);
                if (a0 == 1.0) CHECK(s.a == 1.0f);
            }
        }
    }
    // Rendering with the extreme steps: step 16 (fewer samples than voxels) and 0.01 (400 samples
    // across a 4-voxel volume).
    for (double a0 : {0.0, 1e-12, 0.5, 1.0}) {
        for (double step : {16.0, 0.01}) {
            Scene scene = makeScene(9, 9, {point(1.0, 1, 0.5f, 0.25f, static_cast<float>(a0))}, orbitView(20, 30));
            scene.render.step = step;
            SequentialRenderer renderer(scene, constantVolume({4, 4, 4}, {1, 1, 1}, 1.0f), 1);
            const FrameResult f = renderer.render(0);
            INFO("a0 " << a0 << " step " << step);
            CHECK(wellFormed(f.image));
            if (a0 == 0.0) CHECK(f.image.at(4, 4)[3] == 0.0f);
            if (a0 == 1.0) CHECK(f.image.at(4, 4)[3] == 1.0f);
        }
    }
}

TEST_CASE("stability: rays along block faces grid lines and corners lose and double no sample", "[stability]") {
    // 8^3 voxels, box [-0.5, 7.5]^3, macrocell 1: blocks can be cut on every voxel plane
    // c - 0.5. Views whose pixel-centre rays run exactly along those planes (and the box faces).
    const Volume ball = ballVolume({8, 8, 8}, 0.9);
    struct Case {
        const char* name;
        ViewSpec view;
        int size;
        double halfHeight;
    };
    const double diagonal = std::atan(1.0 / std::sqrt(2.0)) * 180.0 / M_PI;
    const std::vector<Case> cases{
        // Exact axis directions; power-of-two images so pixel centres are exact: offsets x - 7.5
        // from a centre at 4 land on the planes -0.5 .. 7.5.
        {"look-at along -x faces", lookAt({100, 4, 4}, {3.5, 4, 4}), 16, 8.0},
        {"look-at along +y faces", lookAt({4, -100, 4}, {4, 3.5, 4}), 16, 8.0},
        {"look-at along -z faces and voxel centres", lookAt({4.25, 4.25, 100}, {4.25, 4.25, 3.5}), 32, 8.0},
        {"look-at along +x voxel centres", lookAt({-100, 3.5, 3.5}, {3.5, 3.5, 3.5}), 16, 8.0},
        // Orbit views (directions off the axis by rounding), pixel centres every half voxel.
        {"orbit 0 0", orbitView(0, 0), 17, 4.25},
        {"orbit 90 0", orbitView(90, 0), 17, 4.25},
        {"orbit 180 0", orbitView(180, 0), 9, 4.5},
        {"orbit 0 90", orbitView(0, 90), 17, 4.25},
        {"orbit 0 -90", orbitView(0, -90), 33, 4.125},
        // Exactly along the diagonal: the centre ray passes through the corner shared by 8 blocks.
        {"diagonal", orbitView(45, diagonal), 17, 4.25},
        {"diagonal back", orbitView(225, -diagonal), 17, 4.25},
    };
    for (const Case& c : cases) {
        Scene scene = makeScene(c.size, c.size, {point(0.0, 0.2f, 0.4f, 1, 0.05f), point(1.0, 1, 1, 0.3f, 0.4f)}, c.view);
        scene.camera.halfHeight = c.halfHeight;
        scene.render.macrocellSize = 1;
        SequentialRenderer whole(scene, ball, 1);
        const FrameResult reference = whole.render(0);
        REQUIRE(reference.counters.samples > 0);
        for (std::array<int, 3> counts : {std::array<int, 3>{2, 2, 2}, std::array<int, 3>{4, 4, 4}, std::array<int, 3>{3, 2, 5},
                                          std::array<int, 3>{8, 8, 8}}) {
            const SplitResult split = renderSplit(scene, ball, whole, counts);
            INFO(c.name << ": blocks " << counts[0] << "x" << counts[1] << "x" << counts[2]);
            CHECK(split.samples == reference.counters.samples);
            CHECK(maxDifference(split.image, reference.image) <= 1e-5);
        }
    }
}

TEST_CASE("stability: compositing in any grouping agrees", "[stability]") {
    constexpr int kLayers = 1000, kPixels = 16;
    std::mt19937 rng(12345);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    std::vector<std::vector<float>> layers(kLayers, std::vector<float>(4 * kPixels));
    for (auto& layer : layers)
        for (int p = 0; p < kPixels; ++p) {
            // Mostly nearly transparent layers, so that the far ones still show after 1000 of them;
            // now and then a dense one.
            const float T = unit(rng) < 0.01f ? unit(rng) : 1.0f - 0.004f * unit(rng);
            for (int c = 0; c < 3; ++c) layer[4 * p + c] = (1.0f - T) * unit(rng);
            layer[4 * p + 3] = T;
        }

    // Reference in double.
    std::vector<double> exact(4 * kPixels);
    for (int p = 0; p < kPixels; ++p) {
        double C[3] = {0, 0, 0}, T = 1;
        for (const auto& layer : layers) {
            for (int c = 0; c < 3; ++c) C[c] += T * layer[4 * p + c];
            T *= layer[4 * p + 3];
        }
        for (int c = 0; c < 3; ++c) exact[4 * p + c] = C[c];
        exact[4 * p + 3] = T;
    }

    // Sequentially front to back.
    SubImage sequential;
    sequential.reset({0, 0, kPixels, 1});
    for (const auto& layer : layers) compositeUnder(sequential.pixels.data(), layer.data(), kPixels);

    // As a balanced binary tree of adjacent pairs, keeping the order.
    std::vector<std::vector<float>> level = layers;
    while (level.size() > 1) {
        std::vector<std::vector<float>> next;
        for (std::size_t i = 0; i + 1 < level.size(); i += 2) {
            next.push_back(level[i]);
            compositeUnder(next.back().data(), level[i + 1].data(), kPixels);
        }
        if (level.size() % 2) next.push_back(level.back());
        level = std::move(next);
    }

    // Through a tile compositor, arriving in a shuffled order: early arrivals are buffered.
    std::vector<int> order(kLayers);
    for (int i = 0; i < kLayers; ++i) order[i] = i;
    TileCompositor tile(0, {0, 0, kPixels, 1}, order);
    std::vector<int> arrival = order;
    std::shuffle(arrival.begin(), arrival.end(), rng);
    for (int id : arrival) tile.accept(id, {0, 0, kPixels, 1}, layers[id].data());
    REQUIRE(tile.complete());
    CHECK(tile.bufferedEarly() > kLayers / 2);

    double worst = 0, worstTree = 0, worstTile = 0;
    for (int i = 0; i < 4 * kPixels; ++i) {
        worst = std::max(worst, std::abs(sequential.pixels[i] - exact[i]));
        worstTree = std::max(worstTree, std::abs(level[0][i] - exact[i]));
        worstTile = std::max(worstTile, std::abs(tile.pixels()[i] - exact[i]));
        CHECK(std::abs(level[0][i] - sequential.pixels[i]) <= 1e-5);
        CHECK(std::abs(tile.pixels()[i] - sequential.pixels[i]) <= 1e-5);
    }
    INFO("max error against double: sequential " << worst << " tree " << worstTree << " tile " << worstTile);
    CHECK(worst <= 1e-5);
    CHECK(worstTree <= 1e-5);
    CHECK(worstTile <= 1e-5);
    // The layers are not all transparent: the composite shows something from deep in the list.
    CHECK(exact[3] < 0.5);
    CHECK(exact[3] > 1e-6);
}

TEST_CASE("stability: image and block sizes of one and odd image shapes", "[stability]") {
    const Volume ball = ballVolume({16, 16, 16}, 0.9);
    const std::vector<ControlPoint> tf{point(0.0, 0, 0, 0, 0.0f), point(1.0, 1, 0.8f, 0.5f, 0.3f)};

    const Scene tiny = makeScene(1, 1, tf, orbitView(30, 20));
    SequentialRenderer tinyRenderer(tiny, ball, 1);
    const FrameResult one = tinyRenderer.render(0);
    CHECK(wellFormed(one.image));
    CHECK(one.image.at(0, 0)[3] > 0.0f);  // the one ray goes through the middle of the ball

    // 4097 x 3: pixel (2048, 1) has its centre in the middle of the view, like the 1 x 1 image's.
    const Scene wide = makeScene(4097, 3, tf, orbitView(30, 20));
    SequentialRenderer wideRenderer(wide, ball, 2);
    const FrameResult w = wideRenderer.render(0);
    CHECK(wellFormed(w.image));
    for (int c = 0; c < 4; ++c) CHECK(w.image.at(2048, 1)[c] == Approx(one.image.at(0, 0)[c]).margin(1e-6));

    // Macrocells of one voxel, blocks of one macrocell.
    Scene scene = makeScene(21, 19, tf, orbitView(33, 21));
    scene.render.macrocellSize = 1;
    const Volume small = ballVolume({6, 5, 4}, 0.9);
    SequentialRenderer whole(scene, small, 1);
    const FrameResult reference = whole.render(0);
    const SplitResult split = renderSplit(scene, small, whole, {6, 5, 4});
    CHECK(split.samples == reference.counters.samples);
    CHECK(maxDifference(split.image, reference.image) <= 1e-5);
    CHECK(wellFormed(split.image));
}

TEST_CASE("stability: degenerate cameras give finite pixels", "[stability]") {
    const Volume ball = ballVolume({8, 8, 8}, 0.9);
    const std::vector<ControlPoint> tf{point(0.0, 0.2f, 0.4f, 1, 0.05f), point(1.0, 1, 1, 0.3f, 0.4f)};
    struct Case {
        const char* name;
        Projection projection;
        ViewSpec view;
        double fov;
    };
    const std::vector<Case> cases{
        {"eye on a block face", Projection::Perspective, lookAt({3.5, 3.5, 3.5}, {100, 3.5, 3.5}), 60},
        {"eye on a block face looking along a face", Projection::Perspective, lookAt({3.5, 3.5, 1}, {3.5, 3.5, 100}), 60},
        {"eye on the box face", Projection::Perspective, lookAt({7.5, 3.5, 3.5}, {3.5, 3.5, 3.5}), 60},
        {"orthographic eye on the box face", Projection::Orthographic, lookAt({7.5, 3.5, 3.5}, {3.5, 3.5, 3.5}), 30},
        {"eye inside", Projection::Perspective, lookAt({2, 2.5, 3}, {5, 6, 7}), 90},
        {"orbit 0 0 perspective", Projection::Perspective, orbitView(0, 0), 30},
        {"orbit 0 90 perspective", Projection::Perspective, orbitView(0, 90), 30},
        {"orbit 0 0 orthographic", Projection::Orthographic, orbitView(0, 0), 30},
        {"orbit 0 90 orthographic", Projection::Orthographic, orbitView(0, 90), 30},
        {"fov 0.01", Projection::Perspective, orbitView(30, 20), 0.01},
        {"fov 179", Projection::Perspective, orbitView(30, 20), 179},
        {"fov 179 inside", Projection::Perspective, lookAt({3.5, 3.5, 3.5}, {0, 1, 7}), 179},
    };
    for (const Case& c : cases) {
        Scene scene = makeScene(23, 17, tf, c.view);
        scene.camera.projection = c.projection;
        scene.camera.fovDeg = c.fov;
        scene.render.macrocellSize = 2;
        SequentialRenderer whole(scene, ball, 1);
        const FrameResult f = whole.render(0);
        INFO(c.name);
        CHECK(wellFormed(f.image));
        CHECK(f.counters.samples > 0);
        const SplitResult split = renderSplit(scene, ball, whole, {2, 2, 2});
        CHECK(wellFormed(split.image));
        CHECK(split.samples == f.counters.samples);
        CHECK(maxDifference(split.image, f.image) <= 1e-5);
    }
}
