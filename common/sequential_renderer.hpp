// The sequential renderer: the whole volume as one region, one ray per pixel with global ERT and
// empty-space skipping. Its image is the reference every other method is checked against and its
// sample count is N_s, the floor of the paper's Table 1.
#pragma once

#include "brick.hpp"
#include "camera.hpp"
#include "image.hpp"
#include "macrocell_grid.hpp"
#include "ray_caster.hpp"
#include "scene.hpp"
#include "transfer_function.hpp"
#include "volume.hpp"

#include <memory>

namespace ertvr {

struct FrameResult {
    int view = 0;
    Image image;
    RenderCounters counters;
    double wallMs = 0;  // rendering only, without setup or file output
};

// Converts a region's subimage covering the whole frame into an image (alpha = 1 - T).
Image imageFromSubImage(const SubImage& sub, int width, int height);

class SequentialRenderer {
public:
    // Takes the volume: it is copied once into a brick with the ghost layer the effects need and
    // then released.
    SequentialRenderer(const Scene& scene, Volume volume, int threads);

    FrameResult render(int viewIndex) const;

    const MacrocellGrid& grid() const { return grid_; }
    const Brick& brick() const { return brick_; }
    const RayCaster& caster() const { return *caster_; }
    const std::array<int, 3>& volumeDims() const { return dims_; }
    const std::array<double, 3>& spacing() const { return spacing_; }
    int threads() const { return threads_; }

private:
    const Scene& scene_;
    std::array<int, 3> dims_;
    std::array<double, 3> spacing_;
    int threads_;
    TransferFunction function_;
    TransferTable table_;
    MacrocellGrid grid_;
    Brick brick_;
    std::unique_ptr<RayCaster> caster_;
};

}  // namespace ertvr
