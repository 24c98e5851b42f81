// The ray caster: front-to-back emission-absorption along rays through one cell-aligned region of
// the volume, for one rectangle of pixels. The sequential renderer calls it once per frame with the
// whole volume; a distributed renderer once per block, with the transparency in front of the block.
//
// Samples sit at t_k = t0 + k*dt along each ray, t0 being the ray's entry into the whole volume's
// box (never restarted per region), and a region takes exactly the samples with t in [t_enter,
// t_exit), so every sample belongs to exactly one region (docs/design-notes.md §1). Rays walk the macrocell grid
// and skip empty cells. Within a region a ray starts with the transparency T_in it is given and
// stops when T_in * T_local drops below the ERT epsilon, which makes termination global.
//
// The per-sample loop is specialised at compile time for the effects the scene uses (shading,
// interpolation) and for the accumulation precision: nothing is computed or tested for an effect
// that is off.
#pragma once

#include "brick.hpp"
#include "camera.hpp"
#include "macrocell_grid.hpp"
#include "pixel_rect.hpp"
#include "render_counters.hpp"
#include "scene.hpp"
#include "transfer_function.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace ertvr {

// What one region contributes to a rectangle of pixels: premultiplied colour (r, g, b) and the
// transparency T of the samples rendered, 4 floats per pixel, row by row. A pixel with no sample
// holds (0, 0, 0, 1).
struct SubImage {
    PixelRect rect;
    std::vector<float> pixels;

    void reset(const PixelRect& r);
    float* at(int x, int y) { return &pixels[4 * (static_cast<std::size_t>(y - rect.y0) * rect.width() + (x - rect.x0))]; }
    const float* at(int x, int y) const {
        return &pixels[4 * (static_cast<std::size_t>(y - rect.y0) * rect.width() + (x - rect.x0))];
    }
};

class RayCaster {
public:
    // `grid` must be classified against `table`; `spacing` is the volume's voxel spacing.
    RayCaster(const MacrocellGrid& grid, const TransferTable& table, const RenderSpec& spec,
              std::array<double, 3> spacing);

    // Renders the samples of `region`, held in `brick` (ghost 1, or 2 with shading), for the pixels of
    // `rect`. `transparencyIn` is null (T_in = 1 everywhere) or one value per pixel of `rect`, row by
    // row. `out` is reset to `rect`. Runs on `threads` threads.
    RenderCounters render(const Brick& brick, const CellBox& region, const Camera& camera, const PixelRect& rect,
                          const float* transparencyIn, SubImage& out, int threads) const;

    // The ghost layer a brick needs for this scene's effects.
    int requiredGhost() const { return spec_.shading.enabled ? 2 : 1; }
    // Samples closer than this to termination stop the ray: 1 - ERT threshold (0 turns ERT off).
    float epsilon() const { return epsilon_; }

private:
    const MacrocellGrid& grid_;
    const TransferTable& table_;
    RenderSpec spec_;
    std::array<double, 3> spacing_;
    double dt_;  // sample spacing in world units
    float epsilon_;
};

}  // namespace ertvr
