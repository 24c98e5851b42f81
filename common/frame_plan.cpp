#include "frame_plan.hpp"

#include <algorithm>

namespace ertvr {

FramePlan FramePlan::make(const CameraSpec& cameraSpec, const ViewSpec& view, const ImageSpec& image,
                          const BlockGrid& blocks, const Box& volume, const std::vector<CellBox>& occupied) {
    FramePlan plan{Camera::fromView(cameraSpec, view, volume, image.width, image.height), {}, {}};
    plan.order = blocks.frontToBack(plan.camera);
    plan.footprints.reserve(static_cast<std::size_t>(blocks.count()));
    for (int b = 0; b < blocks.count(); ++b) {
        const CellBox& cells = occupied.at(static_cast<std::size_t>(b));
        plan.footprints.push_back(cells.cellCount() > 0 ? blocks.footprint(cells, plan.camera) : PixelRect{});
    }
    return plan;
}

std::vector<int> FramePlan::blocksOverlapping(const TileGrid& tiles, int tileId) const {
    const PixelRect tile = tiles.rect(tileId);
    std::vector<int> m;
    for (int b : order)
        if (!intersect(footprints[static_cast<std::size_t>(b)], tile).isEmpty()) m.push_back(b);
    return m;
}

std::vector<int> FramePlan::renderList(const TileGrid& tiles, const std::vector<int>& held) const {
    std::vector<int> l;
    for (int b : order)
        if (std::find(held.begin(), held.end(), b) != held.end() && !tilesOf(tiles, b).empty()) l.push_back(b);
    return l;
}

std::vector<int> FramePlan::tilesOf(const TileGrid& tiles, int blockId) const {
    return tiles.overlapping(footprints[static_cast<std::size_t>(blockId)]);
}

}  // namespace ertvr
