#include "session.hpp"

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

}  // namespace ertvr::service
