// Voxels kept in the type the file held: a brick stores uint8, uint16 and int16 as they are, and
// the ray caster reads each type to the same floats, so the image does not depend on the type.
#include "brick.hpp"
#include "sequential_renderer.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace ertvr;
using namespace ertvr::test;

namespace {

// A field of whole numbers in [0, 255] (so every type holds it exactly) with structure at every
// scale: a soft ball plus ripples, and empty space around it.
Volume integerField(std::array<int, 3> dims, VoxelType type) {
    Volume v(dims, {1.0, 0.9, 1.2});
    v.sourceType = type;
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j)
            for (int i = 0; i < dims[0]; ++i) {
                const double x = i - 0.5 * dims[0], y = j - 0.5 * dims[1], z = k - 0.5 * dims[2];
                const double r = std::sqrt(x * x + y * y + z * z);
                const double f = std::clamp(14.0 - r, 0.0, 1.0) * (180.0 + 70.0 * std::sin(0.7 * i) * std::cos(0.5 * j + 0.3 * k));
                v.at(i, j, k) = static_cast<float>(std::round(f));
            }
    return v;
}

Scene fieldScene(bool shading, Interpolation interpolation) {
    Scene scene = makeScene(48, 40,
                            {point(0, 0, 0, 0, 0), point(60, 0.2f, 0.4f, 1.0f, 0.0f), point(120, 0.1f, 0.8f, 0.9f, 0.05f),
                             point(200, 1.0f, 0.9f, 0.2f, 0.3f), point(255, 1.0f, 0.4f, 0.3f, 0.6f)},
                            orbitView(35, 25));
    scene.render.ertThreshold = 0.99;
    scene.render.step = 0.5;
    scene.render.shading.enabled = shading;
    scene.render.interpolation = interpolation;
    return scene;
}

float largestDifference(const Image& a, const Image& b) {
    float worst = 0;
    for (std::size_t i = 0; i < a.rgba.size(); ++i) worst = std::max(worst, std::abs(a.rgba[i] - b.rgba[i]));
    return worst;
}

}  // namespace

TEST_CASE("uint8, uint16, int16 and float32 volumes of the same field give the same image", "[voxel_types][ray_caster]") {
    const std::array<int, 3> dims{34, 30, 27};
    for (const bool shading : {false, true})
        for (const Interpolation interpolation : {Interpolation::Trilinear, Interpolation::Nearest}) {
            const Scene scene = fieldScene(shading, interpolation);
            SequentialRenderer reference(scene, integerField(dims, VoxelType::Float32), 1);
            const FrameResult expected = reference.render(0);
            REQUIRE(expected.counters.samples > 1000);
            for (const VoxelType type : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Int16}) {
                INFO("type " << toString(type) << ", shading " << shading << ", nearest "
                             << (interpolation == Interpolation::Nearest));
                SequentialRenderer renderer(scene, integerField(dims, type), 1);
                CHECK(renderer.brick().type() == type);
                CHECK(renderer.brick().bytes() == reference.brick().bytes() / 4 * voxelSize(type));
                const FrameResult frame = renderer.render(0);
                CHECK(frame.counters.samples == expected.counters.samples);
                CHECK(largestDifference(frame.image, expected.image) <= 1e-5f);
            }
        }
}

TEST_CASE("a brick keeps float when a value is not one of the file's type", "[voxel_types]") {
    Volume v = integerField({12, 12, 12}, VoxelType::UInt8);
    CHECK(Brick::extract(v, {0, 0, 0}, v.dims, 1).type() == VoxelType::UInt8);
    v.at(3, 4, 5) = 2.5f;  // a rescale or a range mapping makes fractions
    CHECK(Brick::extract(v, {0, 0, 0}, v.dims, 1).type() == VoxelType::Float32);
    v.at(3, 4, 5) = 300.0f;  // out of uint8's range
    CHECK(Brick::extract(v, {0, 0, 0}, v.dims, 1).type() == VoxelType::Float32);
    v.at(3, 4, 5) = -1.0f;
    const Brick wide = Brick::fromRegion(v, {0, 0, 0}, v.dims, {0, 0, 0}, v.dims, 1);
    CHECK(wide.type() == VoxelType::Float32);
    CHECK(wide.atGlobal(3, 4, 5) == -1.0f);
    v.sourceType = VoxelType::Int16;
    const Brick signedBrick = Brick::extract(v, {0, 0, 0}, v.dims, 2);
    CHECK(signedBrick.type() == VoxelType::Int16);
    CHECK(signedBrick.atGlobal(3, 4, 5) == -1.0f);
    CHECK(signedBrick.atGlobal(-2, -2, -2) == v.at(0, 0, 0));  // the ghost repeats the edge
}
