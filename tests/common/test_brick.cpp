// Brick: the voxels of a box plus a ghost layer, the edge repeated outside the volume, stored in the
// file's type when every value still is one of it; from the whole volume or from a region read for it.
#include "brick.hpp"

#include <catch2/catch.hpp>

#include <algorithm>

using namespace ertvr;

namespace {

// Every voxel a distinct integer (exact in float, in uint16 and in int16): i + 7j + 61k.
Volume numbered(std::array<int, 3> dims, VoxelType source, int offset = 0) {
    Volume v(dims, {1, 1, 1});
    v.sourceType = source;
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j)
            for (int i = 0; i < dims[0]; ++i) v.at(i, j, k) = static_cast<float>(i + 7 * j + 61 * k + offset);
    return v;
}

int clampTo(int i, int n) { return std::clamp(i, 0, n - 1); }

// Every stored voxel of `b` (ghost included) is the volume's voxel at that index, clamped to the volume.
void checkAgainst(const Brick& b, const Volume& v, std::array<int, 3> lo, std::array<int, 3> hi, int ghost) {
    for (int a = 0; a < 3; ++a) {
        CHECK(b.origin()[a] == lo[a] - ghost);
        CHECK(b.dims()[a] == hi[a] - lo[a] + 2 * ghost);
    }
    int wrong = 0;
    for (int k = lo[2] - ghost; k < hi[2] + ghost; ++k)
        for (int j = lo[1] - ghost; j < hi[1] + ghost; ++j)
            for (int i = lo[0] - ghost; i < hi[0] + ghost; ++i)
                if (b.atGlobal(i, j, k) != v.at(clampTo(i, v.dims[0]), clampTo(j, v.dims[1]), clampTo(k, v.dims[2])))
                    ++wrong;
    CHECK(wrong == 0);
}

}  // namespace

TEST_CASE("a brick holds its box and the ghost layer, the volume's edge repeated beyond it", "[brick]") {
    const Volume v = numbered({9, 7, 5}, VoxelType::Float32);
    for (int ghost : {0, 1, 2}) {
        INFO("ghost " << ghost);
        checkAgainst(Brick::extract(v, {3, 2, 1}, {6, 5, 4}, ghost), v, {3, 2, 1}, {6, 5, 4}, ghost);  // inside
        checkAgainst(Brick::extract(v, {0, 0, 0}, {4, 3, 5}, ghost), v, {0, 0, 0}, {4, 3, 5}, ghost);  // a corner
        checkAgainst(Brick::extract(v, {0, 0, 0}, {9, 7, 5}, ghost), v, {0, 0, 0}, {9, 7, 5}, ghost);  // the whole
    }
}

TEST_CASE("a brick's source box is its box widened by the ghost and clamped to the volume", "[brick]") {
    const VoxelBox inside = Brick::sourceBox({9, 7, 5}, {3, 2, 1}, {6, 5, 4}, 2);
    CHECK(inside.lo == std::array<int, 3>{1, 0, 0});
    CHECK(inside.hi == std::array<int, 3>{8, 7, 5});
    const VoxelBox whole = Brick::sourceBox({9, 7, 5}, {0, 0, 0}, {9, 7, 5}, 1);
    CHECK(whole.lo == std::array<int, 3>{0, 0, 0});
    CHECK(whole.hi == std::array<int, 3>{9, 7, 5});
}

TEST_CASE("a brick keeps the file's type when every value is one of it, float otherwise", "[brick]") {
    const std::array<int, 3> dims{6, 5, 4}, lo{1, 1, 1}, hi{5, 4, 3};
    const std::size_t stored = static_cast<std::size_t>(hi[0] - lo[0] + 2) * (hi[1] - lo[1] + 2) * (hi[2] - lo[2] + 2);
    SECTION("uint8 values of a uint8 file: one byte each") {
        Volume v = numbered(dims, VoxelType::UInt8);  // at most 5 + 28 + 183 = 216
        const Brick b = Brick::extract(v, lo, hi, 1);
        CHECK(b.type() == VoxelType::UInt8);
        CHECK(b.bytes() == stored);
        checkAgainst(b, v, lo, hi, 1);
    }
    SECTION("negative values of an int16 file: two bytes each") {
        Volume v = numbered(dims, VoxelType::Int16, -100);
        const Brick b = Brick::extract(v, lo, hi, 1);
        CHECK(b.type() == VoxelType::Int16);
        CHECK(b.bytes() == 2 * stored);
        checkAgainst(b, v, lo, hi, 1);
    }
    SECTION("a fraction (a rescaled uint8 file) keeps floats") {
        Volume v = numbered(dims, VoxelType::UInt8);
        v.at(2, 2, 2) = 0.5f;
        const Brick b = Brick::extract(v, lo, hi, 1);
        CHECK(b.type() == VoxelType::Float32);
        CHECK(b.bytes() == 4 * stored);
        checkAgainst(b, v, lo, hi, 1);
    }
    SECTION("a value outside the type (300 in a uint8 file) keeps floats") {
        Volume v = numbered(dims, VoxelType::UInt8);
        v.at(3, 2, 1) = 300.0f;
        const Brick b = Brick::extract(v, lo, hi, 1);
        CHECK(b.type() == VoxelType::Float32);
        checkAgainst(b, v, lo, hi, 1);
    }
}

TEST_CASE("a brick from the region read for it equals the brick cut from the whole volume", "[brick]") {
    const std::array<int, 3> dims{10, 8, 6}, lo{4, 0, 2}, hi{8, 3, 6};
    const int ghost = 2;
    const Volume v = numbered(dims, VoxelType::UInt16);
    const VoxelBox box = Brick::sourceBox(dims, lo, hi, ghost);
    const std::array<int, 3> rd = box.dims();
    Volume region(rd, v.spacing);
    region.sourceType = v.sourceType;
    VoxelRegion typed(rd, v.spacing, VoxelType::UInt16, VoxelType::UInt16);
    auto& narrow = std::get<std::vector<std::uint16_t>>(typed.values);
    for (int k = 0; k < rd[2]; ++k)
        for (int j = 0; j < rd[1]; ++j)
            for (int i = 0; i < rd[0]; ++i) {
                const float value = v.at(box.lo[0] + i, box.lo[1] + j, box.lo[2] + k);
                region.at(i, j, k) = value;
                narrow[typed.index(i, j, k)] = static_cast<std::uint16_t>(value);
            }
    const Brick fromFloats = Brick::fromRegion(region, box.lo, dims, lo, hi, ghost);
    const Brick fromTyped = Brick::fromRegion(typed, box.lo, dims, lo, hi, ghost);
    checkAgainst(fromFloats, v, lo, hi, ghost);
    checkAgainst(fromTyped, v, lo, hi, ghost);
    CHECK(fromFloats.type() == VoxelType::UInt16);  // narrowed back to the file's type
    CHECK(fromTyped.type() == VoxelType::UInt16);
    CHECK(fromTyped.bytes() == Brick::extract(v, lo, hi, ghost).bytes());

    // A region one voxel short of the source box along x is refused.
    Volume shortRegion({rd[0] - 1, rd[1], rd[2]}, v.spacing);
    CHECK_THROWS_AS(Brick::fromRegion(shortRegion, box.lo, dims, lo, hi, ghost), std::invalid_argument);
}
