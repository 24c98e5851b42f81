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
      volume(volumeBox(s.volumeDims, s.spacing)) {}

std::vector<Session::Holding> Session::holdings(int rank) const {
    std::vector<Holding> out;
    const auto add = [&](int id, const CellBox& cells) {
        const VoxelBox voxels = geometry.voxels(cells);
        out.push_back({id, cells, Brick::sourceBox(setup.volumeDims, voxels.lo, voxels.hi, ghost())});
    };
    if (setup.method == proto::Method::Cyclic) {
        for (const Block& b : blocks.blocks())
            if (blockOwner(b.id) == rank) add(b.id, b.cells);
    } else {
        const KdDecomposition tree(geometry, static_cast<int>(setup.renderers));
        add(rank, tree.holdings(rank, setup.method == proto::Method::Srclb ? setup.marginCells : 0));
    }
    return out;
}

}  // namespace ertvr::service
