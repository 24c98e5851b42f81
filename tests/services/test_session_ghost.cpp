// The distributed path loads gradient ghosts only for shading: what a renderer reads (or is shipped)
// is Session::holdings' source boxes, grown by Session::ghost() = 2 with shading and 1 without, and
// the ray caster it builds needs exactly that ghost.
#include "block_assignment.hpp"
#include "session.hpp"
#include "tile_grid.hpp"
#include "transfer_function.hpp"
#include "volume_source.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <stdexcept>

using namespace ertvr;

namespace {

constexpr std::array<int, 3> kDims{40, 36, 30};
constexpr int kCell = 4;

nlohmann::json sceneJson(bool shading) {
    return {{"volume", {{"generator", "noise"}, {"size", {kDims[0], kDims[1], kDims[2]}}, {"feature", 6}}},
            {"transfer_function",
             {{"points",
               {{{"value", 0.4}, {"color", {0, 0, 0}}, {"opacity", 0.0}},
                {{"value", 1.0}, {"color", {1, 0.8, 0.5}}, {"opacity", 0.3}}}}}},
            {"camera", {{"orbit", {{"azimuth", 30}, {"elevation", 20}}}}},
            {"image", {{"width", 32}, {"height", 24}}},
            {"render", {{"macrocell", kCell}, {"effects", {{"shading", shading}}}}}};
}

proto::Setup setupFor(bool shading, proto::Method method, int renderers, int rank) {
    proto::Setup s;
    s.role = proto::Role::Renderer;
    s.rank = static_cast<std::uint32_t>(rank);
    s.sceneJson = sceneJson(shading).dump();
    s.volumeDims = kDims;
    s.spacing = {1, 1, 1};
    s.cellSize = kCell;
    s.imageWidth = 32;
    s.imageHeight = 24;
    s.renderers = static_cast<std::uint32_t>(renderers);
    s.frame.method = method;
    if (method == proto::Method::Cyclic) {
        s.blockCounts = {3, 3, 2};
        s.tileCounts = {2, 2};
        s.compositors = 1;
        s.blockOwner = BlockAssignment(s.blockCounts, renderers).owners();
        s.tileOwner = TileAssignment(TileGrid(32, 24, s.tileCounts), 1).owners();
    } else {
        s.blockCounts = {1, 1, 1};
        s.tileCounts = {1, 1};
    }
    return s;
}

std::uint64_t voxels(const VoxelBox& box) {
    const auto d = box.dims();
    return static_cast<std::uint64_t>(d[0]) * d[1] * d[2];
}

}  // namespace

TEST_CASE("distributed renderers hold gradient ghosts only with shading", "[session][effects]") {
    constexpr int kRenderers = 3;
    for (proto::Method method : {proto::Method::Cyclic, proto::Method::Src}) {
        std::uint64_t held[2] = {0, 0};  // source voxels over every renderer, shading off and on
        for (bool shading : {false, true}) {
            const int ghost = shading ? 2 : 1;
            for (int rank = 0; rank < kRenderers; ++rank) {
                const service::Session session(setupFor(shading, method, kRenderers, rank));
                INFO("method " << static_cast<int>(method) << " shading " << shading << " rank " << rank);
                CHECK(session.ghost() == ghost);
                // The ray caster the renderer builds for this scene needs exactly the ghost it loads.
                const TransferFunction function(session.scene.transfer);
                const TransferTable table(function, session.scene.render.step);
                const MacrocellGrid grid(kDims, kCell);
                CHECK(RayCaster(grid, table, session.scene.render, {1, 1, 1}).requiredGhost() == ghost);

                const auto holdings = session.holdings(rank);
                REQUIRE(!holdings.empty());
                std::vector<VoxelBox> boxes;
                for (const auto& h : holdings) {
                    // The cells' voxels grown by the ghost on every side, clamped to the volume.
                    const VoxelBox cells = session.geometry.voxels(h.cells);
                    for (int a = 0; a < 3; ++a) {
                        CHECK(h.source.lo[a] == std::max(cells.lo[a] - ghost, 0));
                        CHECK(h.source.hi[a] == std::min(cells.hi[a] + ghost, kDims[a]));
                    }
                    held[shading ? 1 : 0] += voxels(h.source);
                    boxes.push_back(h.source);
                }
                // What the renderer reads makes its bricks with that ghost; without shading the box is
                // too small for a ghost of 2 wherever it does not reach the volume's faces.
                const std::vector<Volume> regions = loadVolumeRegions(session.scene.volume, boxes);
                for (std::size_t i = 0; i < holdings.size(); ++i) {
                    const VoxelBox cells = session.geometry.voxels(holdings[i].cells);
                    const Brick brick = Brick::fromRegion(regions[i], boxes[i].lo, kDims, cells.lo, cells.hi, ghost);
                    CHECK(brick.ghost() == ghost);
                    const bool interior = std::any_of(cells.lo.begin(), cells.lo.end(), [](int lo) { return lo > 0; });
                    if (!shading && interior)
                        CHECK_THROWS_AS(Brick::fromRegion(regions[i], boxes[i].lo, kDims, cells.lo, cells.hi, 2),
                                        std::invalid_argument);
                }
            }
        }
        INFO("method " << static_cast<int>(method) << ": voxels held without shading " << held[0] << ", with "
                       << held[1]);
        CHECK(held[0] < held[1]);
        CHECK(held[0] >= static_cast<std::uint64_t>(kDims[0]) * kDims[1] * kDims[2]);
    }
}
