// What the launcher, every renderer and every compositor must agree on for one frame, computed by
// the same code from the same inputs: the camera, the blocks front to back, each block's footprint
// on the screen, per renderer, list L (its blocks front to back) and, per tile, list M (the blocks that overlap it, front to back). A block sends a
// subimage to a tile exactly when the tile's M holds it.
#pragma once

#include "block_grid.hpp"
#include "camera.hpp"
#include "ray_caster.hpp"
#include "scene.hpp"
#include "tile_grid.hpp"

#include <vector>

namespace ertvr {

struct FramePlan {
    Camera camera;
    std::vector<int> order;             // every block id, front to back
    std::vector<PixelRect> footprints;  // by block id: of its occupied cells

    // `occupied`, by block id: the cells of each block that are not empty space
    // (MacrocellGrid::occupiedBox). A block's footprint is theirs, so the pixels, pieces and lists M
    // of a frame leave out what only crosses empty space; a block that is all empty space has none.
    static FramePlan make(const CameraSpec& cameraSpec, const ViewSpec& view, const ImageSpec& image,
                          const BlockGrid& blocks, const Box& volume, const std::vector<CellBox>& occupied);

    // List M of a tile: the blocks whose footprint intersects the tile, front to back.
    std::vector<int> blocksOverlapping(const TileGrid& tiles, int tileId) const;
    // List L of a renderer: the blocks of `held` (its blocks, any order) that send a subimage to some
    // tile, front to back. A block off screen or all empty space is in no tile's list M, so not in L.
    std::vector<int> renderList(const TileGrid& tiles, const std::vector<int>& held) const;
    // The tiles a block's subimage goes to, in id order.
    std::vector<int> tilesOf(const TileGrid& tiles, int blockId) const;
};

}  // namespace ertvr
