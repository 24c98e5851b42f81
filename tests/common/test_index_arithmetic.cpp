// Index arithmetic past 2^31: a 2048 x 1024 x 1040 volume (2 181 038 080 voxels) of which only the
// far corner is ever generated, so the tests stay under 20 MiB. Every index that counts voxels or
// cells across the whole volume must be 64-bit; the kernel itself works in brick-local coordinates.
#include "block_grid.hpp"
#include "brick.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"
#include "volume_generators.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

using namespace ertvr;
using namespace ertvr::test;

namespace {

constexpr std::array<int, 3> kHuge{2048, 1024, 1040};
constexpr std::uint64_t kHugeVoxels = 2048ull * 1024ull * 1040ull;
constexpr std::uint64_t k2To31 = 1ull << 31;

// Row-major index with x fastest, in 64 bits.
std::uint64_t expectedIndex(std::array<int, 3> dims, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
    return i + static_cast<std::uint64_t>(dims[0]) * (j + static_cast<std::uint64_t>(dims[1]) * k);
}

}  // namespace

TEST_CASE("stability: voxel and macrocell indices and block ids past 2^31 voxels", "[stability]") {
    REQUIRE(kHugeVoxels > k2To31);

    // Volume::index is pure arithmetic: dims alone, no voxels allocated.
    Volume huge;
    huge.dims = kHuge;
    CHECK(huge.voxelCount() == kHugeVoxels);
    CHECK(huge.index(0, 0, 1024) == k2To31);  // 2048 * 1024 * 1024
    CHECK(huge.index(2047, 1023, 1023) == k2To31 - 1);
    CHECK(huge.index(2047, 1023, 1039) == kHugeVoxels - 1);
    CHECK(huge.index(1234, 567, 1030) == expectedIndex(kHuge, 1234, 567, 1030));

    // Macrocells of one voxel: as many cells as voxels, the same indices.
    const CellGeometry unit(kHuge, 1);
    CHECK(unit.cellCount() == kHugeVoxels);
    CHECK(static_cast<std::uint64_t>(unit.all().cellCount()) == kHugeVoxels);
    CHECK(unit.cellIndex(2047, 1023, 1039) == kHugeVoxels - 1);
    CHECK(unit.cellIndex(0, 0, 1024) == k2To31);
    CHECK(unit.plane(2, 1040) == 1039.5);
    // Macrocells of 8: 256 x 128 x 130 cells.
    const CellGeometry eight(kHuge, 8);
    CHECK(eight.cells() == std::array<int, 3>{256, 128, 130});
    CHECK(eight.cellIndex(255, 127, 129) == 256ull * 128 * 130 - 1);
    CHECK(eight.voxels(eight.all()).hi == kHuge);

    // Blocks: the last block of a 32 x 16 x 13 grid of 16-voxel macrocells (128 x 64 x 65 cells).
    const CellGeometry cells16(kHuge, 16);
    const BlockGrid blocks(cells16, {1, 1, 1}, {32, 16, 13});
    REQUIRE(blocks.count() == 32 * 16 * 13);
    const Block& far = blocks.block(blocks.count() - 1);
    CHECK(far.id == 31 + 32 * (15 + 16 * 12));
    CHECK(far.index == std::array<int, 3>{31, 15, 12});
    CHECK(far.cells.lo == std::array<int, 3>{124, 60, 60});
    CHECK(far.cells.hi == std::array<int, 3>{128, 64, 65});
    CHECK(far.voxelLo == std::array<int, 3>{1984, 960, 960});
    CHECK(far.voxelHi == kHuge);
    CHECK(far.world.hi.z == 1039.5);
    // The block's last voxel lies past 2^31 in the volume's numbering; its source box clamps to the volume.
    CHECK(huge.index(far.voxelHi[0] - 1, far.voxelHi[1] - 1, far.voxelHi[2] - 1) == kHugeVoxels - 1);
    const VoxelBox source = Brick::sourceBox(kHuge, far.voxelLo, far.voxelHi, 2);
    CHECK(source.lo == std::array<int, 3>{1982, 958, 958});
    CHECK(source.hi == kHuge);
}

TEST_CASE("stability: the far corner block of a volume past 2^31 voxels renders like the same voxels on their own",
          "[stability]") {
    // Smooth noise with features of 24 voxels; opacity only above 0.6, so some macrocells are empty.
    GeneratorSpec spec;
    spec.kind = GeneratorKind::Noise;
    spec.dims = kHuge;
    spec.feature = 24;
    spec.seed = 7;
    const std::vector<ControlPoint> points{point(0.0, 0, 0, 0, 0.0f), point(0.6, 0.2f, 0.4f, 1.0f, 0.0f),
                                           point(1.0, 1.0f, 0.9f, 0.5f, 0.6f)};
    constexpr int kCell = 16;

    for (bool shading : {false, true}) {
        Scene scene = makeScene(48, 40, points);
        scene.render.ertThreshold = 0.99;
        scene.render.macrocellSize = kCell;
        scene.render.shading.enabled = shading;
        const TransferTable table(TransferFunction(scene.transfer), scene.render.step);
        const int ghost = shading ? 2 : 1;

        const BlockGrid blocks(CellGeometry(kHuge, kCell), {1, 1, 1}, {32, 16, 13});
        const Block& far = blocks.block(blocks.count() - 1);
        // The stand-alone volume starts one macrocell before the block, so that its macrocell
        // planes are the huge volume's translated by a whole number of cells, and the voxels the
        // block's ghost layer reads are real data in both.
        std::array<int, 3> shift{};
        for (int a = 0; a < 3; ++a) shift[a] = far.voxelLo[a] - kCell;
        const VoxelBox source = Brick::sourceBox(kHuge, far.voxelLo, far.voxelHi, ghost);
        const std::vector<Volume> regions = generateVolumeRegions(spec, {source, VoxelBox{shift, kHuge}});

        // The huge volume: its global grid, the far block's brick cut from its region.
        MacrocellGrid hugeGrid(kHuge, kCell);
        const Brick hugeBrick = Brick::fromRegion(regions[0], source.lo, kHuge, far.voxelLo, far.voxelHi, ghost);
        hugeGrid.computeRanges(hugeBrick, far.cells);
        hugeGrid.classify(table, true);

        // The same voxels as a volume of their own; the block is its cells [1, cells).
        const Volume& small = regions[1];
        MacrocellGrid smallGrid(small.dims, kCell);
        const CellBox smallBlock{{1, 1, 1}, smallGrid.cells()};
        const Brick smallBrick = Brick::extract(small, {kCell, kCell, kCell}, small.dims, ghost);
        smallGrid.computeRanges(smallBrick, smallBlock);
        smallGrid.classify(table, true);
        REQUIRE(smallBlock.cellCount() == far.cells.cellCount());

        // A perspective eye beyond the far corner looking back at the block: rays enter both volumes
        // through the same far faces, so t0 agrees. Eye, target and every plane are integers or
        // halves, and translating them by `shift` is exact, so every t and every sample position
        // the kernel computes is the same double in both: counts and pixels must agree exactly.
        // (An orthographic camera offsets ray origins by irrational multiples of its axes, so a
        // translated copy rounds differently; perspective rays all start at the eye.)
        scene.camera.projection = Projection::Perspective;
        scene.camera.fovDeg = 26;
        const Vec3 eye{2110, 1090, 1105}, target{2012, 990, 998};
        const Vec3 offset{static_cast<double>(shift[0]), static_cast<double>(shift[1]), static_cast<double>(shift[2])};
        ViewSpec hugeView, smallView;
        hugeView.kind = smallView.kind = ViewSpec::Kind::LookAt;
        hugeView.eye = eye;
        hugeView.center = target;
        smallView.eye = eye - offset;
        smallView.center = target - offset;
        const Camera hugeCamera = Camera::fromView(scene.camera, hugeView, volumeBox(kHuge, {1, 1, 1}), 48, 40);
        const Camera smallCamera = Camera::fromView(scene.camera, smallView, volumeBox(small.dims, {1, 1, 1}), 48, 40);
        const PixelRect rect{0, 0, 48, 40};

        SubImage hugeImage, smallImage;
        const RenderCounters hugeN =
            RayCaster(hugeGrid, table, scene.render, {1, 1, 1}).render(hugeBrick, far.cells, hugeCamera, rect, nullptr, hugeImage, 2);
        const RenderCounters smallN =
            RayCaster(smallGrid, table, scene.render, {1, 1, 1}).render(smallBrick, smallBlock, smallCamera, rect, nullptr, smallImage, 2);

        INFO("shading " << shading << ": samples " << hugeN.samples << " skipped " << hugeN.samplesSkippedEmpty
                        << " rays " << hugeN.raysCast << " terminated " << hugeN.raysTerminatedEarly);
        // The case exercises what it claims: most rays hit the block, some cells are skipped, some
        // rays terminate early, and shading reads gradients through the ghost layer.
        CHECK(hugeN.raysCast * 2 > static_cast<std::uint64_t>(rect.area()));
        CHECK(hugeN.samples > 50000);
        CHECK(hugeN.samplesSkippedEmpty > 0);
        CHECK(hugeN.raysTerminatedEarly > 0);
        CHECK((hugeN.gradientEvaluations > 0) == shading);

        CHECK(hugeN.samples == smallN.samples);
        CHECK(hugeN.samplesSkippedEmpty == smallN.samplesSkippedEmpty);
        CHECK(hugeN.raysCast == smallN.raysCast);
        CHECK(hugeN.raysTerminatedEarly == smallN.raysTerminatedEarly);
        CHECK(hugeN.gradientEvaluations == smallN.gradientEvaluations);
        CHECK(hugeGrid.emptyCellCount() == smallGrid.emptyCellCount());
        // Sample positions are global coordinates (so that every decomposition samples alike):
        // near voxel 2100 a float resolves 2.4e-4 of a voxel, near 100 one 8e-6, so the two
        // interpolate at positions that differ in the last bits, nothing more.
        REQUIRE(hugeImage.pixels.size() == smallImage.pixels.size());
        float largest = 0;
        for (std::size_t i = 0; i < hugeImage.pixels.size(); ++i)
            largest = std::max(largest, std::abs(hugeImage.pixels[i] - smallImage.pixels[i]));
        INFO("largest pixel difference " << largest);
        CHECK(largest <= 1e-4f);  // measured 2.3e-5 unshaded, 3.5e-5 shaded
    }
}
