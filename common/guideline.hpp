// The paper's guideline for its four parameters (section 4.2): r renderers and c compositors from
// the measured costs of rendering and compositing (equations 1 and 2), then v volume blocks raised
// from r and s screen tiles raised from c until the frame time stops falling. This file holds the
// arithmetic and the cost measurement; the searches that run real frames are `ertvr tune`.
#pragma once

#include <array>
#include <utility>
#include <vector>

namespace ertvr {

// Seconds per unit of work on this machine.
struct GuidelineCosts {
    double w1 = 0;  // one sample of the ray-casting kernel
    double w2 = 0;  // one pixel's colour and opacity composited by a compositor
};

struct ProcessSplit {
    int renderers = 1, compositors = 1;
    double ratio = 0;  // r/c of equation (1), before rounding
};

// Equations (1) and (2): r/c = (w1 + w2)/w2 * n^3/n^2 and p = r + c.
//
// n^3 is the number of voxels and n^2 the number of pixels, each taken as it is: pass volumeN as
// the cube root of the voxel count and screenN as the square root of the pixel count, so that a
// non-cubic volume or screen enters by its size alone (r/c = (w1 + w2)/w2 * voxels/pixels).
//
// The real r* = p * ratio / (1 + ratio) is rounded to the neighbouring integer whose slower side is
// faster, that is the r in [1, p - 1] minimising max(ratio / r, 1 / c): the split that balances the
// two workloads best, which is what equation (1) assumes. A tie goes to more renderers. Throws
// std::invalid_argument naming "--processes" for p < 2, and for w2 <= 0, w1 < 0 or n <= 0.
ProcessSplit splitProcesses(int p, const GuidelineCosts& costs, double volumeN, double screenN);

// The stop rule of the v and s searches: `times` holds (value, time) in increasing value order;
// returns the first value whose successor is not faster by more than `tolerance` (a fraction of its
// time), or the last value when every step was faster. Throws std::invalid_argument when empty.
int stopWhenNoLongerFalling(const std::vector<std::pair<int, double>>& times, double tolerance = 0.03);

// The block grids to try for v, raised from r: the first is the smallest grid with at least
// `renderers` blocks, each next one has one block more along one axis. The axis raised is the one
// whose blocks are longest in macrocells (for a cubic volume: the one with the fewest blocks; ties
// go to x, then y), so blocks stay near cubic, and no axis exceeds its `cells`. At most `limit`
// grids; fewer when every axis is at its cell count. Throws std::invalid_argument when the volume
// has fewer macrocells than renderers or limit < 1.
std::vector<std::array<int, 3>> blockCandidates(int renderers, std::array<int, 3> cells, int limit);

// The tile grids to try for s, raised from c likewise: the smallest grid with at least `compositors`
// tiles, then one tile more along the axis whose tiles are widest in pixels (ties to x), never more
// tiles than pixels along an axis. Throws std::invalid_argument when the screen has fewer pixels
// than compositors or limit < 1.
std::vector<std::array<int, 2>> tileCandidates(int compositors, std::array<int, 2> pixels, int limit);

// The benchmarks' v for the block-cyclic method: the smallest cube with at least 8 blocks per
// renderer (so that the cyclic deal balances), clamped to the macrocells per axis.
std::array<int, 3> cyclicBlockGrid(int renderers, std::array<int, 3> cells);

// How measureCosts times the two operators; the defaults take about a second.
struct CostProbe {
    int volumeSize = 128;   // w1: cubic value-noise volume, voxels per side
    int imageSize = 192;    // w1: square image, pixels per side
    int tileSize = 256;     // w2: square tile, pixels per side
    int blocks = 64;        // w2: subimages composited into the tile per repetition
    int repetitions = 5;    // the median is taken
};

// Measures w1 and w2 here, on one thread. w1: the sequential renderer's wall time per sample over a
// built-in volume with ERT and empty-space skipping off, so that every sample on every ray is
// taken; it is the whole per-sample cost a renderer pays (trilinear interpolation, transfer table,
// accumulation). w2: the wall time of TileCompositor::accept per pixel composited, subimages taken
// in order into one large tile.
GuidelineCosts measureCosts(const CostProbe& probe = {});

// The four parameters chosen by the guideline, with the costs they were derived from.
struct TunedParameters {
    int renderers = 1, compositors = 1;
    std::array<int, 3> blocks{1, 1, 1};
    std::array<int, 2> tiles{1, 1};
    GuidelineCosts costs;
};

}  // namespace ertvr
