// The SRC decomposition: recursive bisection tiles the macrocell grid evenly, the front-to-back order
// of every split agrees with real rays, the binary-swap schedules of all processes fit together, and
// compositing the processes' renders by those schedules gives the sequential image, also with the
// planes SRCLB moves.
#include "kd_decomposition.hpp"
#include "sequential_renderer.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <vector>

using namespace ertvr;
using namespace ertvr::test;

namespace {

int floorLog2(int n) {
    int k = 0;
    while ((2 << k) <= n) ++k;
    return k;
}

bool sameRect(const PixelRect& a, const PixelRect& b) {
    return a.x0 == b.x0 && a.y0 == b.y0 && a.x1 == b.x1 && a.y1 == b.y1;
}

bool contains(const CellBox& outer, const CellBox& inner) {
    for (int a = 0; a < 3; ++a)
        if (inner.lo[a] < outer.lo[a] || inner.hi[a] > outer.hi[a]) return false;
    return true;
}

Box worldBox(const CellGeometry& geometry, const CellBox& cells, const std::array<double, 3>& spacing) {
    Box box;
    for (int a = 0; a < 3; ++a) {
        box.lo[a] = geometry.plane(a, cells.lo[a]) * spacing[a];
        box.hi[a] = geometry.plane(a, cells.hi[a]) * spacing[a];
    }
    return box;
}

// The ray crosses the box over a length well above rounding: a ray grazing an edge does not count.
bool crossesBox(const Ray& ray, const Box& box, double& tIn, double& tOut) {
    return test::hitBox(ray, box, tIn, tOut) && tOut - tIn > 1e-7;
}

Camera lookAtCamera(Projection projection, Vec3 eye, Vec3 center, const Box& box, int w, int h) {
    CameraSpec spec;
    spec.projection = projection;
    spec.fovDeg = 50.0;
    spec.halfHeight = 0.5 * box.diagonal();
    ViewSpec view;
    view.kind = ViewSpec::Kind::LookAt;
    view.eye = eye;
    view.center = center;
    return Camera::fromView(spec, view, box, w, h);
}

// Close in, so that the volume fills most of the frame.
Camera orbitCamera(Projection projection, double azimuth, double elevation, const Box& box, int w, int h) {
    CameraSpec spec;
    spec.projection = projection;
    spec.halfHeight = 0.3 * box.diagonal();
    ViewSpec view = orbitView(azimuth, elevation);
    if (projection == Projection::Perspective) view.distance = 1.3 * box.diagonal();
    return Camera::fromView(spec, view, box, w, h);
}

// A smooth noise-like field in [0, 1] with a ball in it: empty space, thin and dense parts.
Volume noiseVolume(std::array<int, 3> dims, std::array<double, 3> spacing) {
    Volume v(dims, spacing);
    const Volume ball = ballVolume(dims, 0.7);
    for (int k = 0; k < dims[2]; ++k)
        for (int j = 0; j < dims[1]; ++j)
            for (int i = 0; i < dims[0]; ++i) {
                const double wave = 0.5 + 0.25 * std::sin(0.9 * i + 0.3 * j) * std::cos(0.7 * k - 0.4 * i) +
                                    0.25 * std::sin(0.5 * j * k * 0.2 + 1.3);
                v.at(i, j, k) = static_cast<float>(std::clamp(0.6 * wave + 0.5 * ball.at(i, j, k), 0.0, 1.0));
            }
    return v;
}

Scene noiseScene(double ert) {
    Scene scene = makeScene(40, 32, {point(0.0, 0, 0, 0, 0.0f), point(0.45, 0, 0, 0, 0.0f),
                                     point(0.6, 0.2f, 0.5f, 0.9f, 0.25f), point(1.0, 0.9f, 0.8f, 0.3f, 0.9f)});
    scene.render.macrocellSize = 2;
    scene.render.ertThreshold = ert;
    return scene;
}

// The part of `sub` inside `rect` (which it covers).
SubImage crop(const SubImage& sub, const PixelRect& rect) {
    SubImage out;
    out.reset(rect);
    for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x) std::copy_n(sub.at(x, y), 4, out.at(x, y));
    return out;
}

// `own` becomes the front-to-back composite of itself and `other` (same rectangle).
void composite(SubImage& own, const SubImage& other, bool otherInFront) {
    for (std::size_t i = 0; i < own.pixels.size(); i += 4) {
        const float* front = otherInFront ? &other.pixels[i] : &own.pixels[i];
        const float* back = otherInFront ? &own.pixels[i] : &other.pixels[i];
        const float r = front[0] + front[3] * back[0], g = front[1] + front[3] * back[1],
                    b = front[2] + front[3] * back[2], t = front[3] * back[3];
        own.pixels[i] = r;
        own.pixels[i + 1] = g;
        own.pixels[i + 2] = b;
        own.pixels[i + 3] = t;
    }
}

struct SrcFrame {
    Image image;
    RenderCounters counters;  // summed over the processes
};

// Simulates the p processes of SRC in one: each renders its box into the whole frame, then all of
// them run their binary-swap schedules round by round, handing pixel rectangles to each other.
SrcFrame compositeSrc(const KdDecomposition& tree, const MacrocellGrid& grid, const RayCaster& caster,
                   const Volume& volume, const Camera& camera) {
    const int p = tree.processes();
    const PixelRect image{0, 0, camera.width(), camera.height()};
    std::vector<SubImage> state(static_cast<std::size_t>(p));
    std::vector<SwapSchedule> schedules;
    SrcFrame frame;
    for (int i = 0; i < p; ++i) {
        const CellBox& box = tree.box(i);
        std::array<int, 3> lo{}, hi{};
        for (int a = 0; a < 3; ++a) {
            lo[a] = grid.firstVoxel(a, box.lo[a]);
            hi[a] = grid.firstVoxel(a, box.hi[a]);
        }
        const Brick brick = Brick::extract(volume, lo, hi, caster.requiredGhost());
        frame.counters += caster.render(brick, box, camera, image, nullptr, state[static_cast<std::size_t>(i)], 1);
        schedules.push_back(binarySwapSchedule(tree, i, camera, volume.spacing, image));
    }

    const int k = floorLog2(p);
    for (int round = -1; round < k; ++round) {
        // All sends of the round first, from the state before it, as real processes would.
        std::map<std::pair<int, int>, SubImage> messages;  // (from, to)
        for (int i = 0; i < p; ++i)
            for (const SwapStep& s : schedules[static_cast<std::size_t>(i)].steps)
                if (s.round == round && s.kind != SwapStep::Kind::ReceiveAll)
                    messages[{i, s.partner}] = crop(state[static_cast<std::size_t>(i)], s.send);
        for (int i = 0; i < p; ++i)
            for (const SwapStep& s : schedules[static_cast<std::size_t>(i)].steps) {
                if (s.round != round) continue;
                SubImage& own = state[static_cast<std::size_t>(i)];
                if (s.kind == SwapStep::Kind::SendAll) {
                    own.reset(PixelRect{});
                    continue;
                }
                const auto found = messages.find({s.partner, i});
                REQUIRE(found != messages.end());
                REQUIRE(sameRect(found->second.rect, s.keep));
                own = crop(own, s.keep);
                composite(own, found->second, s.partnerInFront);
            }
    }

    SubImage assembled;
    assembled.reset(image);
    for (int i = 0; i < p; ++i) {
        const SubImage& piece = state[static_cast<std::size_t>(i)];
        REQUIRE(sameRect(piece.rect, schedules[static_cast<std::size_t>(i)].finalPiece));
        for (int y = piece.rect.y0; y < piece.rect.y1; ++y)
            for (int x = piece.rect.x0; x < piece.rect.x1; ++x) std::copy_n(piece.at(x, y), 4, assembled.at(x, y));
    }
    frame.image = imageFromSubImage(assembled, image.x1, image.y1);
    return frame;
}

// The scene of the compositing tests, its sequential reference (ERT off) and what the simulated
// processes need.
struct SrcFixture {
    std::array<int, 3> dims{24, 20, 18};
    std::array<double, 3> spacing{1.0, 1.2, 0.9};
    Volume volume = noiseVolume(dims, spacing);
    Scene reference = noiseScene(1.0);
    SequentialRenderer sequential{reference, volume, 1};
    TransferFunction function{reference.transfer};
    TransferTable table{function, reference.render.step};

    std::vector<Camera> cameras() const {
        const Box box = volumeBox(dims, spacing);
        const int w = reference.image.width, h = reference.image.height;
        return {orbitCamera(Projection::Orthographic, 33, 21, box, w, h),
                orbitCamera(Projection::Orthographic, 200, -50, box, w, h),
                orbitCamera(Projection::Perspective, 120, 30, box, w, h),
                lookAtCamera(Projection::Perspective, {14.0, 9.0, 5.0}, {2.0, 20.0, 14.0}, box, w, h)};
    }
    // What SequentialRenderer renders, for any camera.
    SrcFrame sequentialFrame(const Camera& camera) const {
        SubImage sub;
        const PixelRect rect{0, 0, camera.width(), camera.height()};
        const RayCaster caster(sequential.grid(), table, reference.render, spacing);
        SrcFrame frame;
        frame.counters = caster.render(sequential.brick(), sequential.grid().all(), camera, rect, nullptr, sub, 1);
        frame.image = imageFromSubImage(sub, rect.x1, rect.y1);
        return frame;
    }
};

}  // namespace

TEST_CASE("leaf boxes partition the macrocell grid evenly for any process count", "[kd]") {
    const std::vector<std::array<int, 3>> grids{{8, 8, 8}, {16, 5, 3}, {3, 3, 20}, {12, 10, 9}};
    for (const auto& cells : grids)
        for (int p : {1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 16}) {
            INFO("cells " << cells[0] << "x" << cells[1] << "x" << cells[2] << " processes " << p);
            const CellGeometry geometry({cells[0] * 4, cells[1] * 4, cells[2] * 4 - 1}, 4);
            const KdDecomposition tree(geometry, p);
            REQUIRE(tree.processes() == p);
            REQUIRE(static_cast<int>(tree.internalNodes().size()) == p - 1);
            REQUIRE(tree.nodes().size() == static_cast<std::size_t>(2 * p - 1));

            std::vector<int> covered(geometry.cellCount(), 0);
            long long smallest = std::numeric_limits<long long>::max(), largest = 0;
            for (int i = 0; i < p; ++i) {
                const CellBox& b = tree.box(i);
                REQUIRE(b.cellCount() > 0);
                smallest = std::min(smallest, b.cellCount());
                largest = std::max(largest, b.cellCount());
                for (int z = b.lo[2]; z < b.hi[2]; ++z)
                    for (int y = b.lo[1]; y < b.hi[1]; ++y)
                        for (int x = b.lo[0]; x < b.hi[0]; ++x) ++covered[geometry.cellIndex(x, y, z)];
            }
            CHECK(std::all_of(covered.begin(), covered.end(), [](int n) { return n == 1; }));
            // Each split rounds to whole slabs of cells, which thin boxes feel most.
            const double average = static_cast<double>(geometry.cellCount()) / p;
            CHECK(largest <= 1.6 * average);
            CHECK(smallest >= 0.5 * average);

            // The shape: leaves at depth k, or k + 1 in fold pairs (e of them), numbered in order.
            const int k = floorLog2(p);
            int folds = 0, nextProcess = 0;
            const auto& nodes = tree.nodes();
            const auto walk = [&](const auto& self, int n, int depth) -> void {
                const KdNode& node = nodes[static_cast<std::size_t>(n)];
                if (node.axis < 0) {
                    CHECK(node.process == nextProcess++);
                    CHECK((depth == k || depth == k + 1));
                    return;
                }
                CHECK(node.plane > node.box.lo[node.axis]);
                CHECK(node.plane < node.box.hi[node.axis]);
                if (depth == k) {
                    ++folds;
                    CHECK(nodes[static_cast<std::size_t>(node.lower)].axis < 0);
                    CHECK(nodes[static_cast<std::size_t>(node.upper)].axis < 0);
                }
                self(self, node.lower, depth + 1);
                self(self, node.upper, depth + 1);
            };
            walk(walk, 0, 0);
            CHECK(folds == p - (1 << k));
        }
}

TEST_CASE("a cube of cells split into a power of two gets equal boxes along the longest axes", "[kd]") {
    const CellGeometry geometry({32, 32, 32}, 4);
    const KdDecomposition tree(geometry, 8);
    for (int i = 0; i < 8; ++i) CHECK(tree.box(i).cellCount() == 64);
    // Ties go to x first: the root splits x.
    CHECK(tree.nodes()[0].axis == 0);
    CHECK(tree.nodes()[0].plane == 4);
}

TEST_CASE("too many processes for the macrocells is an error that says so", "[kd]") {
    const CellGeometry tiny({16, 16, 16}, 8);  // 2 x 2 x 2 cells
    CHECK_NOTHROW(KdDecomposition(tiny, 8));
    CHECK_THROWS_AS(KdDecomposition(tiny, 10), std::invalid_argument);
    CHECK_THROWS_WITH(KdDecomposition(tiny, 10), Catch::Contains("10 processes") && Catch::Contains("only 8"));
    CHECK_THROWS_AS(KdDecomposition(tiny, 0), std::invalid_argument);
    // Enough cells in all, but the proportional split of a 3 x 3 x 1 grid leaves 4 processes 3 cells.
    CHECK_THROWS_AS(KdDecomposition(CellGeometry({3, 3, 1}, 1), 9), std::invalid_argument);
}

TEST_CASE("lowerIsFront agrees with the order rays enter the two sides of every split", "[kd]") {
    std::mt19937 rng(7177);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const std::array<double, 3> spacing{1.0, 1.5, 0.7};
    const CellGeometry geometry({24, 20, 18}, 2);
    const Box box = volumeBox(geometry.volumeDims(), spacing);
    long long compared = 0, wrong = 0;
    for (int p : {2, 5, 7, 12}) {
        const KdDecomposition tree(geometry, p);
        for (int c = 0; c < 24; ++c) {
            const Projection projection = c % 2 ? Projection::Perspective : Projection::Orthographic;
            Vec3 eye, center;
            for (int a = 0; a < 3; ++a) {
                const double size = box.hi[a] - box.lo[a];
                // Half the eyes inside the volume, half well outside it.
                eye[a] = c % 4 < 2 ? box.lo[a] + (0.05 + 0.9 * unit(rng)) * size : box.lo[a] + (3 * unit(rng) - 1) * size * 2;
                center[a] = box.lo[a] + unit(rng) * size;
            }
            const Camera camera = lookAtCamera(projection, eye, center, box, 16, 16);
            for (int n : tree.internalNodes()) {
                const KdNode& node = tree.nodes()[static_cast<std::size_t>(n)];
                const Box lower = worldBox(geometry, tree.nodes()[static_cast<std::size_t>(node.lower)].box, spacing);
                const Box upper = worldBox(geometry, tree.nodes()[static_cast<std::size_t>(node.upper)].box, spacing);
                const bool lowerFront = tree.lowerIsFront(n, camera, spacing);
                for (int y = 0; y < 16; ++y)
                    for (int x = 0; x < 16; ++x) {
                        const Ray ray = camera.ray(x + 0.5, y + 0.5);
                        double inLo = 0, outLo = 0, inHi = 0, outHi = 0;
                        if (!crossesBox(ray, lower, inLo, outLo) || !crossesBox(ray, upper, inHi, outHi)) continue;
                        ++compared;
                        wrong += (inLo < inHi) != lowerFront;
                    }
            }
        }
    }
    CHECK(compared > 1000);
    CHECK(wrong == 0);
}

TEST_CASE("binary-swap schedules match between partners and the final pieces tile the image", "[kd]") {
    const CellGeometry geometry({24, 20, 18}, 2);
    const std::array<double, 3> spacing{1, 1, 1};
    const Box box = volumeBox(geometry.volumeDims(), spacing);
    for (const PixelRect image : {PixelRect{0, 0, 40, 32}, PixelRect{3, 2, 10, 5}, PixelRect{0, 0, 1, 1}})
        for (int p : {1, 2, 3, 5, 6, 7, 8, 12}) {
            INFO("processes " << p << " image " << image.width() << "x" << image.height());
            const KdDecomposition tree(geometry, p);
            const Camera camera = orbitCamera(Projection::Perspective, 40, 25, box, image.x1, image.y1);
            std::vector<SwapSchedule> s;
            for (int i = 0; i < p; ++i) s.push_back(binarySwapSchedule(tree, i, camera, spacing, image));
            const int k = floorLog2(p);

            const auto stepOf = [&](int process, int round) -> const SwapStep* {
                for (const SwapStep& step : s[static_cast<std::size_t>(process)].steps)
                    if (step.round == round) return &step;
                return nullptr;
            };
            int problems = 0, folded = 0;
            for (int i = 0; i < p; ++i) {
                PixelRect held = image;
                int expectedRound = -1;
                for (const SwapStep& step : s[static_cast<std::size_t>(i)].steps) {
                    problems += step.round < expectedRound;
                    expectedRound = step.round + 1;
                    const SwapStep* other = stepOf(step.partner, step.round);
                    if (other == nullptr || other->partner != i) {
                        ++problems;
                        continue;
                    }
                    problems += other->partnerInFront == step.partnerInFront;
                    switch (step.kind) {
                    case SwapStep::Kind::SendAll:
                        ++folded;
                        problems += step.round != -1 || other->kind != SwapStep::Kind::ReceiveAll;
                        problems += !sameRect(step.send, image) || !sameRect(other->keep, step.send);
                        problems += !s[static_cast<std::size_t>(i)].finalPiece.isEmpty();
                        break;
                    case SwapStep::Kind::ReceiveAll:
                        problems += step.round != -1 || other->kind != SwapStep::Kind::SendAll;
                        problems += !sameRect(step.keep, image);
                        break;
                    case SwapStep::Kind::Exchange: {
                        problems += other->kind != SwapStep::Kind::Exchange;
                        problems += !sameRect(step.send, other->keep) || !sameRect(step.keep, other->send);
                        // keep and send split what was held.
                        const bool alongX = step.keep.y0 == held.y0 && step.keep.y1 == held.y1 &&
                                            step.send.y0 == held.y0 && step.send.y1 == held.y1;
                        const bool alongY = step.keep.x0 == held.x0 && step.keep.x1 == held.x1 &&
                                            step.send.x0 == held.x0 && step.send.x1 == held.x1;
                        problems += !alongX && !alongY;
                        problems += step.keep.area() + step.send.area() != held.area();
                        held = step.keep;
                        break;
                    }
                    }
                }
                if (!s[static_cast<std::size_t>(i)].steps.empty() &&
                    s[static_cast<std::size_t>(i)].steps.front().kind != SwapStep::Kind::SendAll) {
                    problems += s[static_cast<std::size_t>(i)].steps.back().round != k - 1;
                    problems += !sameRect(held, s[static_cast<std::size_t>(i)].finalPiece);
                }
            }
            CHECK(problems == 0);
            CHECK(folded == p - (1 << k));

            std::vector<int> covered(static_cast<std::size_t>(image.area()), 0);
            for (int i = 0; i < p; ++i) {
                const PixelRect& piece = s[static_cast<std::size_t>(i)].finalPiece;
                for (int y = piece.y0; y < piece.y1; ++y)
                    for (int x = piece.x0; x < piece.x1; ++x) {
                        const bool inside = x >= image.x0 && x < image.x1 && y >= image.y0 && y < image.y1;
                        REQUIRE(inside);
                        ++covered[static_cast<std::size_t>((y - image.y0) * image.width() + (x - image.x0))];
                    }
            }
            CHECK(std::all_of(covered.begin(), covered.end(), [](int n) { return n == 1; }));
        }
}

TEST_CASE("a single process keeps the whole image without any step", "[kd]") {
    const CellGeometry geometry({8, 8, 8}, 4);
    const KdDecomposition tree(geometry, 1);
    const Camera camera = orbitCamera(Projection::Orthographic, 0, 0, volumeBox({8, 8, 8}, {1, 1, 1}), 9, 7);
    const SwapSchedule s = binarySwapSchedule(tree, 0, camera, {1, 1, 1}, {0, 0, 9, 7});
    CHECK(s.steps.empty());
    CHECK(sameRect(s.finalPiece, {0, 0, 9, 7}));
}

TEST_CASE("binary-swap compositing of SRC renders equals the sequential image", "[kd]") {
    const SrcFixture f;
    const Scene localErt = noiseScene(0.99);
    const RayCaster exact(f.sequential.grid(), f.table, f.reference.render, f.spacing);
    const RayCaster terminating(f.sequential.grid(), f.table, localErt.render, f.spacing);
    for (const Camera& camera : f.cameras()) {
        const SrcFrame reference = f.sequentialFrame(camera);
        // Dense enough that rays terminate: the ERT case is not trivially exact.
        float opaque = 0;
        for (std::size_t i = 3; i < reference.image.rgba.size(); i += 4) opaque = std::max(opaque, reference.image.rgba[i]);
        CHECK(opaque > 0.99f);
        for (int p : {1, 2, 3, 5, 8}) {
            INFO("processes " << p << " perspective " << (camera.projection() == Projection::Perspective));
            const KdDecomposition tree(f.sequential.grid(), p);
            const SrcFrame full = compositeSrc(tree, f.sequential.grid(), exact, f.volume, camera);
            CHECK(maxDifference(full.image, reference.image) <= 1e-5);
            // Every sample in exactly one box.
            CHECK(full.counters.samples == reference.counters.samples);
            // Every process terminates its own rays: what it leaves out is below the threshold.
            const SrcFrame local = compositeSrc(tree, f.sequential.grid(), terminating, f.volume, camera);
            CHECK(maxDifference(local.image, reference.image) <= 0.01);
            CHECK(local.counters.raysTerminatedEarly > 0);
            CHECK(local.counters.samples < full.counters.samples);
        }
    }
}

TEST_CASE("SRCLB: equal render times keep the nominal planes", "[kd]") {
    const CellGeometry geometry({24, 20, 18}, 2);
    for (int p : {2, 3, 4, 5, 7, 8, 12}) {
        INFO("processes " << p);
        const KdDecomposition tree(geometry, p);
        for (int margin : {0, 1, 3}) CHECK(tree.balancedSplits(std::vector<double>(static_cast<std::size_t>(p), 5.0), margin) == tree.splits());
        // Times of zero are no measurement: the planes stay.
        CHECK(tree.balancedSplits(std::vector<double>(static_cast<std::size_t>(p), 0.0), 2) == tree.splits());
    }
}

TEST_CASE("SRCLB: a slow process gets a smaller box but the planes move at most the margin", "[kd]") {
    const CellGeometry geometry({24, 20, 18}, 2);  // 12 x 10 x 9 cells
    for (int p : {2, 3, 4, 5, 8}) {
        const KdDecomposition tree(geometry, p);
        std::vector<double> ms(static_cast<std::size_t>(p), 1.0);
        ms[0] = 10.0;
        for (int margin : {1, 2, 4}) {
            INFO("processes " << p << " margin " << margin);
            const std::vector<int> planes = tree.balancedSplits(ms, margin);
            const std::vector<int> nominal = tree.splits();
            REQUIRE(planes.size() == nominal.size());
            for (std::size_t i = 0; i < planes.size(); ++i) CHECK(std::abs(planes[i] - nominal[i]) <= margin);
            // Process 0 is on the lower side of the root: that plane moves down, by the whole margin
            // when the margin is what holds it back.
            CHECK(planes[0] < nominal[0]);
            if (margin == 1) CHECK(planes[0] == nominal[0] - 1);
            const KdDecomposition moved = tree.withSplits(planes);
            CHECK(moved.box(0).cellCount() < tree.box(0).cellCount());
            CHECK(contains(tree.holdings(0, margin), moved.box(0)));
            // Balancing the moved tree again keeps the bound: the margin is around the nominal planes.
            const std::vector<int> again = moved.balancedSplits(ms, margin);
            for (std::size_t i = 0; i < again.size(); ++i) CHECK(std::abs(again[i] - nominal[i]) <= margin);
        }
    }
}

TEST_CASE("SRCLB: boxes under balanced planes stay inside the holdings for any render times", "[kd]") {
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> ms(0.2, 30.0);
    struct Case {
        CellGeometry geometry;
        int processes;
    };
    std::vector<Case> cases;
    for (int p : {2, 3, 5, 6, 7, 8, 12}) cases.push_back({CellGeometry({24, 20, 18}, 2), p});
    // Hardly more cells than processes: a plane moved by the whole margin would leave a subtree
    // fewer cells than its own splits need.
    cases.push_back({CellGeometry({4, 1, 1}, 1), 4});
    cases.push_back({CellGeometry({6, 2, 1}, 1), 5});
    cases.push_back({CellGeometry({5, 3, 2}, 1), 12});
    cases.push_back({CellGeometry({7, 2, 2}, 1), 13});
    for (const Case& c : cases)
        for (int margin : {0, 1, 2, 5}) {
            const CellGeometry& geometry = c.geometry;
            const int p = c.processes;
            INFO("cells " << geometry.cells()[0] << "x" << geometry.cells()[1] << "x" << geometry.cells()[2]
                          << " processes " << p << " margin " << margin);
            const KdDecomposition nominal(geometry, p);
            KdDecomposition tree = nominal;
            int problems = 0;
            for (int frame = 0; frame < 20; ++frame) {
                std::vector<double> times(static_cast<std::size_t>(p));
                for (double& t : times) t = ms(rng);
                REQUIRE_NOTHROW(tree = tree.withSplits(tree.balancedSplits(times, margin)));
                long long cells = 0;
                for (int i = 0; i < p; ++i) {
                    problems += !contains(nominal.holdings(i, margin), tree.box(i));
                    problems += !contains(tree.holdings(i, margin), tree.box(i));
                    cells += tree.box(i).cellCount();
                }
                problems += cells != geometry.all().cellCount();
            }
            CHECK(problems == 0);
        }
}

TEST_CASE("SRCLB: holdings grow only inner faces and withSplits rejects planes that empty a side", "[kd]") {
    const CellGeometry geometry({24, 20, 18}, 2);
    const KdDecomposition tree(geometry, 4);
    for (int i = 0; i < 4; ++i) {
        const CellBox& b = tree.box(i);
        const CellBox h = tree.holdings(i, 2);
        CHECK(tree.holdings(i, 0).lo == b.lo);
        CHECK(tree.holdings(i, 0).hi == b.hi);
        for (int a = 0; a < 3; ++a) {
            CHECK(h.lo[a] == (b.lo[a] == 0 ? 0 : b.lo[a] - 2));
            CHECK(h.hi[a] == (b.hi[a] == geometry.cells()[a] ? b.hi[a] : b.hi[a] + 2));
        }
    }
    std::vector<int> planes = tree.splits();
    planes[0] = 0;
    CHECK_THROWS_AS(tree.withSplits(planes), std::invalid_argument);
    planes[0] = geometry.cells()[tree.nodes()[0].axis];
    CHECK_THROWS_AS(tree.withSplits(planes), std::invalid_argument);
    CHECK_THROWS_AS(tree.withSplits({1}), std::invalid_argument);
    CHECK_THROWS_AS(tree.balancedSplits({1.0, 2.0}, 1), std::invalid_argument);
}

TEST_CASE("SRCLB: rendering with moved planes still composites to the sequential image", "[kd]") {
    const SrcFixture f;
    const RayCaster caster(f.sequential.grid(), f.table, f.reference.render, f.spacing);
    for (int p : {4, 5}) {
        const KdDecomposition nominal(f.sequential.grid(), p);
        std::vector<double> ms(static_cast<std::size_t>(p), 1.0);
        ms[0] = 8.0;
        ms[static_cast<std::size_t>(p - 1)] = 0.3;
        const KdDecomposition moved = nominal.withSplits(nominal.balancedSplits(ms, 2));
        REQUIRE(moved.splits() != nominal.splits());
        for (const Camera& camera : f.cameras()) {
            INFO("processes " << p << " perspective " << (camera.projection() == Projection::Perspective));
            CHECK(maxDifference(compositeSrc(moved, f.sequential.grid(), caster, f.volume, camera).image,
                                f.sequentialFrame(camera).image) <= 1e-5);
        }
    }
}
