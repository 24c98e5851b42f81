// What a renderer or compositor knows after the launcher's Setup: the scene and the geometry of the
// decomposition, rebuilt locally by the same code the launcher used, so that every process computes
// the same frame plans.
#pragma once

#include "block_grid.hpp"
#include "camera.hpp"
#include "frame_plan.hpp"
#include "kd_decomposition.hpp"
#include "macrocell_grid.hpp"
#include "messages.hpp"
#include "scene.hpp"
#include "tile_grid.hpp"

namespace ertvr::service {

struct Session {
    proto::Setup setup;
    Scene scene;
    CellGeometry geometry;
    BlockGrid blocks;
    TileGrid tiles;
    Box volume;
    // By block id: the cells that are not empty space, from the launcher's Occupancy (each block's
    // whole cells until then).
    std::vector<CellBox> occupied;

    // Throws std::invalid_argument (or SceneError) when the setup is inconsistent.
    explicit Session(const proto::Setup& s);

    // Takes the launcher's Occupancy; throws std::invalid_argument unless it has one box per block,
    // each inside its block.
    void setOccupancy(const proto::Occupancy& o);

    FramePlan plan(const ViewSpec& view) const {
        return FramePlan::make(scene.camera, view, scene.image, blocks, volume, occupied);
    }
    int blockOwner(int block) const { return setup.blockOwner[static_cast<std::size_t>(block)]; }

    // What renderer `rank` holds: for the paper's method its blocks, each a box of cells; for SRC and
    // SRCLB one box, the renderer's box of the block-block decomposition grown by the margin.
    struct Holding {
        int id;          // block id (SRC, SRCLB: the rank)
        CellBox cells;
        VoxelBox source;  // the voxels to read or ship: the cells' voxels plus the ghost layer, clamped
    };
    std::vector<Holding> holdings(int rank) const;
    // The ghost layer this scene needs: 2 with shading (central-difference gradients), else 1.
    int ghost() const { return scene.render.shading.enabled ? 2 : 1; }
    int tileOwner(int tile) const { return setup.tileOwner[static_cast<std::size_t>(tile)]; }
};

}  // namespace ertvr::service
