#include "session.hpp"

#include "brick.hpp"

#include <stdexcept>

namespace ertvr::service {

namespace {
Scene sceneOf(const proto::Setup& s) {
    Scene scene = parseScene(nlohmann::json::parse(s.sceneJson), s.sceneDir, "setup scene");
    if (scene.image.width != s.imageWidth || scene.image.height != s.imageHeight)
        throw std::invalid_argument("setup: image size differs from the scene's");
    if (scene.render.macrocellSize != s.cellSize) throw std::invalid_argument("setup: macrocell size differs from the scene's");
    return scene;
}
}  // namespace

Session::Session(const proto::Setup& s)
    : setup(s),
      scene(sceneOf(s)),
      geometry(s.volumeDims, s.cellSize),
      blocks(geometry, s.spacing, s.blockCounts),
      tiles(s.imageWidth, s.imageHeight, s.tileCounts),
      volume(volumeBox(s.volumeDims, s.spacing)) {
    for (const Block& b : blocks.blocks()) occupied.push_back(b.cells);
}

void Session::setOccupancy(const proto::Occupancy& o) {
    if (o.cells.size() != occupied.size())
        throw std::invalid_argument("occupancy: " + std::to_string(o.cells.size()) + " boxes for " +
                                    std::to_string(occupied.size()) + " blocks");
    for (std::size_t b = 0; b < o.cells.size(); ++b) {
        const CellBox& box = o.cells[b];
        const CellBox& cells = blocks.blocks()[b].cells;
        if (box.cellCount() == 0) continue;
        for (int a = 0; a < 3; ++a)
            if (box.lo[a] < cells.lo[a] || box.hi[a] > cells.hi[a])
                throw std::invalid_argument("occupancy: block " + std::to_string(b) + "'s box leaves the block");
    }
    occupied = o.cells;
}

std::vector<Session::Holding> Session::holdings(int rank) const {
    std::vector<Holding> out;
    const auto add = [&](int id, const CellBox& cells) {
        const VoxelBox voxels = geometry.voxels(cells);
        out.push_back({id, cells, Brick::sourceBox(setup.volumeDims, voxels.lo, voxels.hi, ghost())});
    };
    if (setup.frame.method == proto::Method::Cyclic) {
        for (const Block& b : blocks.blocks())
            if (blockOwner(b.id) == rank) add(b.id, b.cells);
    } else {
        const KdDecomposition tree(geometry, static_cast<int>(setup.renderers));
        add(rank, tree.holdings(rank, setup.frame.method == proto::Method::Srclb ? setup.marginCells : 0));
    }
    return out;
}

}  // namespace ertvr::service
