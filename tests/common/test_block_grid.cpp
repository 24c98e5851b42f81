// The block grid: blocks tile the macrocell grid exactly, the visibility order is valid along real
// rays (the property compositing relies on), and footprints hold every pixel a block can touch.
#include "block_grid.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace ertvr;
using ertvr::test::hitBox;

namespace {

struct GridCase {
    std::array<int, 3> dims;
    int cellSize;
    std::array<double, 3> spacing;
    std::array<int, 3> counts;
};


// Positive length along the ray, well above rounding: a ray grazing an edge does not count.
constexpr double kMinLength = 1e-7;

Camera orbitCamera(Projection projection, double azimuth, double elevation, const Box& box, int w, int h,
                   std::optional<double> distance = std::nullopt) {
    CameraSpec spec;
    spec.projection = projection;
    spec.fovDeg = 40.0;
    ViewSpec view = test::orbitView(azimuth, elevation);
    view.distance = distance;
    return Camera::fromView(spec, view, box, w, h);
}

Camera lookAtCamera(Projection projection, Vec3 eye, Vec3 direction, const Box& box, int w, int h) {
    CameraSpec spec;
    spec.projection = projection;
    spec.fovDeg = 60.0;
    spec.halfHeight = 0.5 * box.diagonal();
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = eye;
    view.center = eye + direction;
    return Camera::fromView(spec, view, box, w, h);
}

Vec3 randomDirection(std::mt19937& rng) {
    std::normal_distribution<double> n(0.0, 1.0);
    for (;;) {
        const Vec3 d{n(rng), n(rng), n(rng)};
        if (length(d) > 1e-3) return normalize(d);
    }
}

// Cameras of every kind the renderer meets: axis-aligned and diagonal orbits, close perspective
// views, eyes inside the volume, eyes outside on some axes only.
std::vector<Camera> cameras(const Box& box, int w, int h, std::mt19937& rng) {
    std::vector<Camera> result;
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (Projection p : {Projection::Orthographic, Projection::Perspective}) {
        for (auto [az, el] : std::vector<std::pair<double, double>>{{0, 0}, {90, 0}, {180, 0}, {270, 0}, {0, 90}, {0, -90},
                                                                    {45, 35.26}, {-135, -35.26}, {30, 10}})
            result.push_back(orbitCamera(p, az, el, box, w, h));
        // A hair off an axis: rays nearly parallel to block faces cross them far away.
        for (auto [az, el] : std::vector<std::pair<double, double>>{{1e-7, 0}, {90, 1e-9}, {-90 + 1e-8, -1e-8}})
            result.push_back(orbitCamera(p, az, el, box, w, h));
        for (int n = 0; n < 4; ++n)
            result.push_back(orbitCamera(p, 360 * unit(rng), 180 * unit(rng) - 90, box, w, h));
        // Close enough that the volume fills more than the view.
        result.push_back(orbitCamera(p, 360 * unit(rng), 120 * unit(rng) - 60, box, w, h, 0.7 * box.diagonal()));
        for (int n = 0; n < 4; ++n) {
            Vec3 eye;
            for (int a = 0; a < 3; ++a) eye[a] = box.lo[a] + (0.05 + 0.9 * unit(rng)) * (box.hi[a] - box.lo[a]);
            result.push_back(lookAtCamera(p, eye, randomDirection(rng), box, w, h));
        }
        // Outside along x only, inside the slabs of y and z.
        const Vec3 side{box.hi.x + 0.3 * (box.hi.x - box.lo.x), box.lo.y + 0.3 * (box.hi.y - box.lo.y),
                        box.lo.z + 0.6 * (box.hi.z - box.lo.z)};
        result.push_back(lookAtCamera(p, side, normalize(box.center() - side), box, w, h));
    }
    return result;
}

const std::vector<GridCase> kOrderGrids = {
    {{37, 20, 9}, 4, {1, 1, 1}, {4, 3, 3}},
    {{64, 48, 40}, 8, {0.7, 1.0, 1.6}, {3, 5, 2}},
    {{16, 16, 16}, 2, {1, 1, 1}, {8, 8, 8}},
    {{30, 23, 17}, 1, {1.2, 0.9, 1.0}, {7, 4, 5}},
};

}  // namespace

TEST_CASE("blocks tile the macrocell grid exactly and share faces bit for bit", "[decomposition]") {
    std::vector<GridCase> cases;
    for (int i = 1; i <= 10; ++i)
        for (int j = 1; j <= 5; ++j)
            for (int k = 1; k <= 3; ++k) cases.push_back({{37, 20, 9}, 4, {1, 1.5, 2}, {i, j, k}});
    cases.push_back({{64, 64, 64}, 8, {1, 1, 1}, {1, 1, 1}});
    cases.push_back({{64, 64, 64}, 8, {1, 1, 1}, {3, 5, 8}});
    cases.push_back({{5, 3, 2}, 1, {0.5, 1, 3}, {5, 3, 2}});  // blocks of one voxel
    cases.push_back({{7, 1, 1}, 16, {1, 1, 1}, {1, 1, 1}});   // one cell, smaller than a macrocell
    cases.push_back({{100, 9, 33}, 8, {1, 1, 1}, {13, 2, 5}});

    for (const GridCase& c : cases) {
        INFO("dims " << c.dims[0] << "x" << c.dims[1] << "x" << c.dims[2] << " cell " << c.cellSize << " counts "
                     << c.counts[0] << "x" << c.counts[1] << "x" << c.counts[2]);
        const CellGeometry geometry(c.dims, c.cellSize);
        const BlockGrid grid(geometry, c.spacing, c.counts);
        REQUIRE(grid.count() == c.counts[0] * c.counts[1] * c.counts[2]);
        CHECK(grid.counts() == c.counts);

        std::vector<int> covered(geometry.cellCount(), 0);
        int problems = 0;
        for (const Block& b : grid.blocks()) {
            problems += b.id != b.index[0] + c.counts[0] * (b.index[1] + c.counts[1] * b.index[2]);
            problems += &grid.block(b.id) != &b;
            for (int a = 0; a < 3; ++a) {
                // Even cut: floor(i*C/v) .. floor((i+1)*C/v), never empty.
                const long long cells = geometry.cells()[a];
                problems += b.cells.lo[a] != b.index[a] * cells / c.counts[a];
                problems += b.cells.hi[a] != (b.index[a] + 1) * cells / c.counts[a];
                problems += b.cells.hi[a] <= b.cells.lo[a];
                problems += b.voxelLo[a] != geometry.firstVoxel(a, b.cells.lo[a]);
                problems += b.voxelHi[a] != geometry.firstVoxel(a, b.cells.hi[a]);
                problems += b.world.lo[a] != geometry.plane(a, b.cells.lo[a]) * c.spacing[a];
                problems += b.world.hi[a] != geometry.plane(a, b.cells.hi[a]) * c.spacing[a];
            }
            for (int z = b.cells.lo[2]; z < b.cells.hi[2]; ++z)
                for (int y = b.cells.lo[1]; y < b.cells.hi[1]; ++y)
                    for (int x = b.cells.lo[0]; x < b.cells.hi[0]; ++x) ++covered[geometry.cellIndex(x, y, z)];
            // The neighbour along each axis starts exactly where this block ends.
            for (int a = 0; a < 3; ++a) {
                if (b.index[a] + 1 >= c.counts[a]) continue;
                std::array<int, 3> next = b.index;
                ++next[a];
                const Block& n = grid.block(next[0] + c.counts[0] * (next[1] + c.counts[1] * next[2]));
                problems += n.world.lo[a] != b.world.hi[a];
                problems += n.cells.lo[a] != b.cells.hi[a];
                problems += n.voxelLo[a] != b.voxelHi[a];
            }
        }
        CHECK(problems == 0);
        CHECK(std::all_of(covered.begin(), covered.end(), [](int n) { return n == 1; }));
        // Together the blocks span the volume's box.
        const Box volume = volumeBox(c.dims, c.spacing);
        const Block& first = grid.blocks().front();
        const Block& last = grid.blocks().back();
        for (int a = 0; a < 3; ++a) {
            CHECK(first.world.lo[a] == volume.lo[a]);
            CHECK(last.world.hi[a] == volume.hi[a]);
            CHECK(first.voxelLo[a] == 0);
            CHECK(last.voxelHi[a] == c.dims[a]);
        }
    }
}

TEST_CASE("too many or too few blocks along an axis name the axis and the limit", "[decomposition]") {
    const CellGeometry geometry({64, 64, 64}, 8);
    CHECK_THROWS_WITH(BlockGrid(geometry, {1, 1, 1}, {9, 1, 1}),
                      "--blocks: 9 blocks along x but the volume has only 8 macrocells there (64 voxels / macrocell 8)");
    CHECK_THROWS_AS(BlockGrid(geometry, {1, 1, 1}, {1, 0, 1}), std::invalid_argument);
    CHECK_THROWS_WITH(BlockGrid(geometry, {1, 1, 1}, {1, 0, 1}), Catch::Contains("along y"));
    CHECK_THROWS_WITH(BlockGrid(geometry, {1, 1, 1}, {1, 1, -2}), Catch::Contains("along z"));
    const CellGeometry thin({37, 20, 9}, 4);
    CHECK_THROWS_WITH(BlockGrid(thin, {1, 1, 1}, {1, 1, 4}),
                      "--blocks: 4 blocks along z but the volume has only 3 macrocells there (9 voxels / macrocell 4)");
    CHECK_NOTHROW(BlockGrid(thin, {1, 1, 1}, {10, 5, 3}));
}

TEST_CASE("frontToBack: along every ray the blocks it crosses come in the order it enters them", "[decomposition]") {
    std::mt19937 rng(20240611);
    constexpr int kSize = 15;
    long long raysChecked = 0, raysWithSeveral = 0, failures = 0;
    std::string firstFailure;
    for (const GridCase& c : kOrderGrids) {
        const CellGeometry geometry(c.dims, c.cellSize);
        const BlockGrid grid(geometry, c.spacing, c.counts);
        const Box volume = volumeBox(c.dims, c.spacing);
        std::vector<Camera> views = cameras(volume, kSize, kSize, rng);
        // Eyes exactly on an interior block corner, where three faces meet.
        const Vec3 corner = grid.block(grid.count() / 2).world.lo;
        for (int n = 0; n < 3; ++n)
            for (Projection p : {Projection::Orthographic, Projection::Perspective})
                views.push_back(lookAtCamera(p, corner, randomDirection(rng), volume, kSize, kSize));
        for (const Camera& camera : views) {
            const std::vector<int> order = grid.frontToBack(camera);
            REQUIRE(order.size() == static_cast<std::size_t>(grid.count()));
            std::vector<int> position(order.size(), -1);
            for (std::size_t n = 0; n < order.size(); ++n) position[static_cast<std::size_t>(order[n])] = static_cast<int>(n);
            REQUIRE(std::none_of(position.begin(), position.end(), [](int p) { return p < 0; }));
            CHECK(grid.frontToBack(camera) == order);

            for (int y = 0; y < kSize; ++y)
                for (int x = 0; x < kSize; ++x) {
                    const Ray ray = camera.ray(x + 0.5, y + 0.5);
                    std::vector<std::pair<double, int>> crossed;
                    for (const Block& b : grid.blocks()) {
                        double tIn = 0, tOut = 0;
                        if (hitBox(ray, b.world, tIn, tOut) && tOut - tIn > kMinLength) crossed.emplace_back(tIn, b.id);
                    }
                    std::sort(crossed.begin(), crossed.end());
                    ++raysChecked;
                    raysWithSeveral += crossed.size() >= 2;
                    for (std::size_t n = 1; n < crossed.size(); ++n) {
                        const int front = crossed[n - 1].second, back = crossed[n].second;
                        if (position[static_cast<std::size_t>(front)] < position[static_cast<std::size_t>(back)]) continue;
                        if (failures++ == 0) {
                            std::ostringstream s;
                            s << (camera.projection() == Projection::Perspective ? "perspective" : "orthographic")
                              << " eye (" << camera.eye().x << ", " << camera.eye().y << ", " << camera.eye().z
                              << ") pixel " << x << "," << y << ": block " << front << " entered at "
                              << crossed[n - 1].first << " is ordered after block " << back << " entered at "
                              << crossed[n].first;
                            firstFailure = s.str();
                        }
                    }
                }
        }
    }
    INFO(firstFailure);
    CHECK(failures == 0);
    CHECK(raysWithSeveral >= 2000);
    CHECK(raysChecked >= raysWithSeveral);
}

TEST_CASE("frontToBack under perspective: Manhattan distance from the block of the clamped eye", "[decomposition]") {
    const CellGeometry geometry({40, 40, 40}, 4);
    const BlockGrid grid(geometry, {1, 1, 1}, {4, 4, 4});
    const Box volume = volumeBox({40, 40, 40}, {1, 1, 1});
    // Eye inside block (1, 2, 3): that block first, its six face neighbours next.
    const Vec3 eye{15.0, 25.0, 35.0};
    const Camera inside = lookAtCamera(Projection::Perspective, eye, {1, 0, 0}, volume, 8, 8);
    const std::vector<int> order = grid.frontToBack(inside);
    const auto id = [&](int i, int j, int k) { return i + 4 * (j + 4 * k); };
    REQUIRE(order.size() == 64);
    CHECK(order[0] == id(1, 2, 3));
    std::vector<int> next(order.begin() + 1, order.begin() + 6);
    std::sort(next.begin(), next.end());
    std::vector<int> faceNeighbours{id(0, 2, 3), id(2, 2, 3), id(1, 1, 3), id(1, 3, 3), id(1, 2, 2)};
    std::sort(faceNeighbours.begin(), faceNeighbours.end());
    CHECK(next == faceNeighbours);  // (1, 2, 4) does not exist: z has 4 blocks
    // Far outside beyond the (+x, -y) edge at height 20: clamped into block (3, 0, 2), which comes
    // first; the block farthest from it in index steps comes last.
    const Camera outside = lookAtCamera(Projection::Perspective, {200, -100, 20}, {-1, 0.5, 0}, volume, 8, 8);
    const std::vector<int> far = grid.frontToBack(outside);
    CHECK(far.front() == id(3, 0, 2));
    CHECK(far.back() == id(0, 3, 0));
}

TEST_CASE("footprint holds every pixel whose centre ray crosses the block", "[decomposition]") {
    std::mt19937 rng(7);
    constexpr int kWidth = 29, kHeight = 21;
    long long hits = 0, missing = 0, outOfImage = 0;
    std::string firstMissing;
    for (const GridCase& c : kOrderGrids) {
        const CellGeometry geometry(c.dims, c.cellSize);
        const BlockGrid grid(geometry, c.spacing, c.counts);
        const Box volume = volumeBox(c.dims, c.spacing);
        for (const Camera& camera : cameras(volume, kWidth, kHeight, rng)) {
            std::vector<Ray> rays;
            for (int y = 0; y < kHeight; ++y)
                for (int x = 0; x < kWidth; ++x) rays.push_back(camera.ray(x + 0.5, y + 0.5));
            for (const Block& b : grid.blocks()) {
                const PixelRect f = grid.footprint(b.id, camera);
                if (!f.isEmpty()) outOfImage += f.x0 < 0 || f.y0 < 0 || f.x1 > kWidth || f.y1 > kHeight;
                for (int y = 0; y < kHeight; ++y)
                    for (int x = 0; x < kWidth; ++x) {
                        double tIn = 0, tOut = 0;
                        if (!hitBox(rays[static_cast<std::size_t>(y * kWidth + x)], b.world, tIn, tOut) || tOut - tIn <= 0)
                            continue;
                        ++hits;
                        if (x >= f.x0 && x < f.x1 && y >= f.y0 && y < f.y1) continue;
                        if (missing++ == 0)
                            firstMissing = "block " + std::to_string(b.id) + " pixel " + std::to_string(x) + "," +
                                           std::to_string(y) + " outside its footprint";
                    }
            }
        }
    }
    INFO(firstMissing);
    CHECK(missing == 0);
    CHECK(outOfImage == 0);
    CHECK(hits > 10000);
}

TEST_CASE("footprint: tight for an axis-aligned view and empty behind the eye and whole image around it", "[decomposition]") {
    const CellGeometry geometry({32, 32, 32}, 4);
    const BlockGrid grid(geometry, {1, 1, 1}, {4, 4, 4});
    const Box volume = volumeBox({32, 32, 32}, {1, 1, 1});
    constexpr int kSize = 64;

    // Looking down -x: each block's silhouette is a rectangle, so the footprint can exceed the
    // pixels really hit by the margin only.
    const Camera front = orbitCamera(Projection::Orthographic, 0, 0, volume, kSize, kSize);
    for (const Block& b : grid.blocks()) {
        PixelRect hit{kSize, kSize, 0, 0};
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                double tIn = 0, tOut = 0;
                if (!hitBox(front.ray(x + 0.5, y + 0.5), b.world, tIn, tOut)) continue;
                hit = {std::min(hit.x0, x), std::min(hit.y0, y), std::max(hit.x1, x + 1), std::max(hit.y1, y + 1)};
            }
        const PixelRect f = grid.footprint(b.id, front);
        REQUIRE_FALSE(hit.isEmpty());
        CHECK(f.x0 >= hit.x0 - 2);
        CHECK(f.y0 >= hit.y0 - 2);
        CHECK(f.x1 <= hit.x1 + 2);
        CHECK(f.y1 <= hit.y1 + 2);
    }

    // The eye inside block (1, 1, 1) looking along +x: blocks wholly behind the eye plane take no
    // sample, and under perspective the eye's own block covers the whole image.
    const Vec3 eye{12.0, 12.0, 12.0};
    for (Projection p : {Projection::Orthographic, Projection::Perspective}) {
        const Camera camera = lookAtCamera(p, eye, {1, 0, 0}, volume, kSize, kSize);
        for (const Block& b : grid.blocks()) {
            if (b.world.hi.x <= eye.x) CHECK(grid.footprint(b.id, camera).isEmpty());
        }
        if (p == Projection::Perspective) {
            const PixelRect own = grid.footprint(1 + 4 * (1 + 4 * 1), camera);
            CHECK(own.x0 == 0);
            CHECK(own.y0 == 0);
            CHECK(own.x1 == kSize);
            CHECK(own.y1 == kSize);
        }
    }

    // A block that projects entirely off screen has an empty footprint.
    CameraSpec zoomed;
    zoomed.projection = Projection::Orthographic;
    zoomed.halfHeight = 2.0;
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = {15.5, 15.5, 100};
    view.center = {15.5, 15.5, 0};
    const Camera tight = Camera::fromView(zoomed, view, volume, kSize, kSize);
    CHECK(grid.footprint(0, tight).isEmpty());
    CHECK_FALSE(grid.footprint(1 + 4 * (1 + 4 * 3), tight).isEmpty());
}
