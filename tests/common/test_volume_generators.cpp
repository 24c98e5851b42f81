#include "volume_generators.hpp"
#include "volume_resample.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

using namespace ertvr;

namespace {

GeneratorSpec hydrogen(int n, int l, int m, int size) {
    GeneratorSpec spec;
    spec.kind = GeneratorKind::Hydrogen;
    spec.dims = {size, size, size};
    spec.n = n;
    spec.l = l;
    spec.m = m;
    return spec;
}

}  // namespace

TEST_CASE("volume generators: hydrogen density peaks at exactly 1", "[generators]") {
    for (const auto& [n, l, m] : {std::array{3, 2, 0}, std::array{2, 1, 1}, std::array{1, 0, 0}, std::array{4, 3, -2}}) {
        INFO("n=" << n << " l=" << l << " m=" << m);
        const Volume v = generateVolume(hydrogen(n, l, m, 24));
        CHECK(*std::max_element(v.values.begin(), v.values.end()) == 1.0f);
        CHECK(*std::min_element(v.values.begin(), v.values.end()) >= 0.0f);
        CHECK(v.sourceType == VoxelType::Float32);
    }
}

TEST_CASE("volume generators: hydrogen 3,2,0 is symmetric under z -> -z and about the z axis", "[generators]") {
    constexpr int s = 33, e = s - 1;
    const Volume v = generateVolume(hydrogen(3, 2, 0, s));
    for (int k = 0; k < s; ++k)
        for (int j = 0; j < s; ++j)
            for (int i = 0; i < s; ++i) {
                const float value = v.at(i, j, k);
                REQUIRE(v.at(i, j, e - k) == Approx(value).margin(1e-6));      // z -> -z
                REQUIRE(v.at(e - j, i, k) == Approx(value).margin(1e-6));      // 90 degrees about z
                REQUIRE(v.at(e - i, e - j, k) == Approx(value).margin(1e-6));  // 180 degrees about z
                REQUIRE(v.at(e - i, j, k) == Approx(value).margin(1e-6));      // x -> -x
            }
}

TEST_CASE("volume generators: hydrogen 2p0 has its nodal plane at z = 0", "[generators]") {
    constexpr int s = 33;
    const Volume v = generateVolume(hydrogen(2, 1, 0, s));
    float planeMax = 0, offPlaneMax = 0;
    for (int j = 0; j < s; ++j)
        for (int i = 0; i < s; ++i) {
            planeMax = std::max(planeMax, v.at(i, j, s / 2));
            offPlaneMax = std::max(offPlaneMax, v.at(i, j, s / 2 + 3));
        }
    CHECK(planeMax < 1e-6f);
    CHECK(offPlaneMax > 0.1f);
}

TEST_CASE("volume generators: hydrogen keeps the aspect of a non-cubic box", "[generators]") {
    GeneratorSpec spec = hydrogen(1, 0, 0, 0);
    spec.dims = {41, 21, 21};
    const Volume v = generateVolume(spec);
    // 1s is spherical: equal physical distances from the centre give equal density along x and y.
    CHECK(v.at(20 + 7, 10, 10) == Approx(v.at(20, 10 + 7, 10)).margin(1e-6));
    CHECK(v.at(20, 10, 10) == 1.0f);
}

TEST_CASE("volume generators: slab", "[generators]") {
    GeneratorSpec spec;
    spec.kind = GeneratorKind::Slab;
    spec.dims = {16, 8, 6};
    spec.value = 0.75;

    SECTION("thickness 0 fills the box") {
        const Volume v = generateVolume(spec);
        CHECK(std::all_of(v.values.begin(), v.values.end(), [](float x) { return x == 0.75f; }));
    }
    SECTION("a slab of 4 voxels normal to x") {
        spec.thickness = 4;
        spec.axis = 0;
        const Volume v = generateVolume(spec);
        for (int k = 0; k < 6; ++k)
            for (int j = 0; j < 8; ++j)
                for (int i = 0; i < 16; ++i) CHECK(v.at(i, j, k) == (i >= 6 && i <= 9 ? 0.75f : 0.0f));
    }
}

TEST_CASE("volume generators: sphere", "[generators]") {
    GeneratorSpec spec;
    spec.kind = GeneratorKind::Sphere;
    spec.dims = {21, 21, 11};
    spec.spacing = {1, 1, 2};  // half extents 10.5, 10.5 and 11 units
    spec.radius = 0.5;         // of the smallest: 5.25 units
    spec.value = 2.0;
    const Volume v = generateVolume(spec);
    CHECK(v.at(10, 10, 5) == 2.0f);
    CHECK(v.at(15, 10, 5) == 2.0f);  // 5 units out
    CHECK(v.at(16, 10, 5) == 0.0f);  // 6 units out
    CHECK(v.at(10, 10, 7) == 2.0f);  // 4 units out along z
    CHECK(v.at(10, 10, 8) == 0.0f);  // 6 units out along z
    CHECK(v.at(0, 0, 0) == 0.0f);
}

TEST_CASE("volume generators: noise is smooth, in [0, 1] and deterministic per seed", "[generators]") {
    GeneratorSpec spec;
    spec.kind = GeneratorKind::Noise;
    spec.dims = {24, 20, 16};
    spec.seed = 7;
    const Volume a = generateVolume(spec);
    const Volume b = generateVolume(spec);
    spec.seed = 8;
    const Volume c = generateVolume(spec);
    CHECK(a.values == b.values);
    CHECK(a.values != c.values);
    const auto [lo, hi] = std::minmax_element(a.values.begin(), a.values.end());
    CHECK(*lo >= 0.0f);
    CHECK(*hi <= 1.0f);
    CHECK(*hi - *lo > 0.2f);
    // Neighbouring voxels differ far less than the full range: the noise is smooth, not white.
    double step = 0;
    for (int i = 0; i + 1 < 24; ++i) step = std::max(step, std::abs(static_cast<double>(a.at(i + 1, 5, 5)) - a.at(i, 5, 5)));
    CHECK(step < 0.35);
}

TEST_CASE("volume resample: trilinear resampling reproduces a linear ramp and keeps the box", "[resample]") {
    Volume ramp({5, 3, 4}, {0.5, 1.0, 2.5});
    ramp.sourceType = VoxelType::Int16;
    auto f = [](double x, double y, double z) { return 2.0 * x + 3.0 * y - z + 5.0; };  // in source voxel units
    for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 5; ++i) ramp.at(i, j, k) = static_cast<float>(f(i, j, k));

    SECTION("half-voxel steps are exact") {
        const Volume out = resampleTrilinear(ramp, {9, 5, 7});
        CHECK(out.spacing == std::array<double, 3>{0.25, 0.5, 1.25});
        CHECK(out.sourceType == VoxelType::Int16);
        for (int k = 0; k < 7; ++k)
            for (int j = 0; j < 5; ++j)
                for (int i = 0; i < 9; ++i) REQUIRE(out.at(i, j, k) == static_cast<float>(f(i / 2.0, j / 2.0, k / 2.0)));
    }
    SECTION("arbitrary sizes, up and down") {
        const std::array<int, 3> dims{7, 8, 2};
        const Volume out = resampleTrilinear(ramp, dims);
        for (int a = 0; a < 3; ++a)
            CHECK((out.dims[a] - 1) * out.spacing[a] == Approx((ramp.dims[a] - 1) * ramp.spacing[a]));
        for (int k = 0; k < dims[2]; ++k)
            for (int j = 0; j < dims[1]; ++j)
                for (int i = 0; i < dims[0]; ++i) {
                    const double x = i * out.spacing[0] / ramp.spacing[0], y = j * out.spacing[1] / ramp.spacing[1],
                                 z = k * out.spacing[2] / ramp.spacing[2];
                    REQUIRE(out.at(i, j, k) == Approx(f(x, y, z)).margin(1e-4));
                }
        CHECK(out.at(6, 7, 1) == ramp.at(4, 2, 3));  // the far corner lands on the far corner
    }
    SECTION("an axis of one voxel keeps its spacing") {
        Volume plane({5, 1, 4}, {0.5, 3.0, 2.5});
        for (int k = 0; k < 4; ++k)
            for (int i = 0; i < 5; ++i) plane.at(i, 0, k) = static_cast<float>(f(i, 0, k));
        const Volume out = resampleTrilinear(plane, {9, 1, 7});
        CHECK(out.spacing[1] == 3.0);
        CHECK(out.at(3, 0, 5) == static_cast<float>(f(1.5, 0, 2.5)));
    }
}
