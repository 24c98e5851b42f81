// The renderer's side of a live session's restyle (`ertvr serve`): another transfer function, sample
// step, shading, projection or image size over the bricks it already holds. Only what depends on the
// transfer function and the render settings is rebuilt: the transfer table, the macrocell
// classification (the cells' value ranges stay, they depend on the voxels alone) and the ray caster.
#include "renderer_service.hpp"

#include <algorithm>
#include <stdexcept>

namespace ertvr::service {

void RendererService::onRestyle(const proto::Restyle& restyle) {
    if (!caster_) throw std::runtime_error("restyle before setup");
    if (session_->setup.frame.method != proto::Method::Cyclic) throw std::runtime_error("restyle: only the block-cyclic method");
    proto::Setup setup = session_->setup;
    setup.sceneJson = restyle.sceneJson;
    setup.imageWidth = restyle.imageWidth;
    setup.imageHeight = restyle.imageHeight;
    auto session = std::make_unique<Session>(setup);  // parses and checks the scene as a setup's
    if (session->scene.echo.at("volume") != session_->scene.echo.at("volume"))
        throw std::runtime_error("restyle: the volume differs from the setup's; that needs a new setup");
    int heldGhost = 2;
    for (const OwnedBlock& b : owned_) heldGhost = std::min(heldGhost, b.brick.ghost());
    if (session->ghost() > heldGhost)
        throw std::runtime_error("restyle: shading needs a ghost layer of " + std::to_string(session->ghost()) +
                                 " voxels, the bricks hold " + std::to_string(heldGhost) + "; that needs a new setup");

    RenderSpec render = session->scene.render;
    if (setup.frame.ert == proto::ErtMode::None) render.ertThreshold = 1.0;
    auto function = std::make_unique<TransferFunction>(session->scene.transfer);
    auto table = std::make_unique<TransferTable>(*function, render.step);
    grid_->classify(*table, render.emptySpaceSkipping);
    caster_ = std::make_unique<RayCaster>(*grid_, *table, render, setup.spacing);
    table_ = std::move(table);
    function_ = std::move(function);
    session_ = std::move(session);
    log_.info("restyle: tables and %lld empty macrocells rebuilt from the %zu blocks held", grid_->emptyCellCount(),
              owned_.size());
    sendToLauncher(readyMessage(0));  // the occupied cells change with the transfer function
}

}  // namespace ertvr::service
