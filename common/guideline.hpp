// The paper's guideline for its four parameters (section 4.2): r renderers and c compositors from
// the measured costs of rendering and compositing (equations 1 and 2), then v volume blocks raised
// from r and s screen tiles raised from c until the frame time stops falling. This file holds the
// arithmetic, the cost measurement and planProcesses, the one place that chooses r, c, v and s for
// p processes (`ertvr render --processes/--auto`, `ertvr-lab tune`, `simulate`, `bench`); the frames
// a search times are the caller's (launcher/tuning.hpp runs them on a local cluster).
#pragma once

#include <array>
#include <functional>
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

// `tiles`, doubled along its shorter axis until there are at least `compositors` (s >= c: every
// compositor owns a tile).
std::array<int, 2> tilesForCompositors(std::array<int, 2> tiles, int compositors);

// The ready schedule's tiles at scale: `tiles`, raised along each axis to at least
// kReadyTilesPerBlock times the most blocks along any axis of `blocks` (rounded up), but never to
// tiles narrower than kReadyMinTilePixels of `pixels`. Why: ready renders a block's piece of a tile
// once every block in front of it there is composited, so a tile's pieces are a chain in depth, each
// link a render, a subimage and a reply. The paper's s (chosen for its own schedule, which never
// waits) gives a block's footprint one to three tiles per axis; from p = 64 in the simulation that
// chain held more work than the paper schedule's whole frame (CT head p = 128: 11.2 against 6.5 ms).
// Smaller pieces pipeline it, but each costs three messages, and a message costs CPU at both ends
// (CostModel::messageNs): with that charged, 3.5 tiles per block per axis was the fastest of 2 to 6
// at p = 32 to 128 on the CT head (p = 128, 2 GB/s: 4.48 ms at 28x28, 5.11 at 18x18, 4.84 at 42x42).
std::array<int, 2> readyScheduleTiles(std::array<int, 2> tiles, std::array<int, 3> blocks, std::array<int, 2> pixels);
inline constexpr double kReadyTilesPerBlock = 3.5;
inline constexpr int kReadyMinTilePixels = 8;

// The search's limits: at most this many grids per search (with early stopping a p = 4 run on the
// default scene takes a few minutes), and a step must be faster by more than this fraction to count
// as falling (frame times on a shared machine scatter by a few percent).
inline constexpr int kGridSearchCandidates = 6;
inline constexpr double kGridSearchTolerance = 0.03;
// The tiles of the v search (ertvr render's default) unless the compositors need more.
inline constexpr std::array<int, 2> kGridSearchTiles{8, 8};

// How planProcesses chooses v and s once r and c are known.
enum class GridRule {
    Given,   // the grids passed in (ertvr render --processes)
    Cyclic,  // the benchmarks': v = cyclicBlockGrid(r), the given s doubled until s >= c (tilesForCompositors)
    Search,  // the guideline's: v raised from r (blockCandidates, tiles kGridSearchTiles or the fewest that
             // give every compositor one), then s from c (tileCandidates), each until the frame time stops
             // falling (stopWhenNoLongerFalling with kGridSearchTolerance)
};

// What a plan is made for: p, whether the method has compositors, the costs, the volume and screen.
struct PlanInput {
    int processes = 0;
    bool compositors = true;  // false: SRC and SRCLB, whose p renderers composite among themselves
    GuidelineCosts costs;     // from measureCosts, or a simulation's cost model
    std::array<int, 3> volumeDims{1, 1, 1};
    int cellSize = 1;  // macrocell size in voxels
    std::array<int, 2> image{1, 1};
    std::array<int, 3> blocks{4, 4, 4};   // GridRule::Given
    std::array<int, 2> tiles{8, 8};       // GridRule::Given, and where GridRule::Cyclic starts
};

struct ProcessPlan {
    ProcessSplit split;  // r and c (ratio 0 without compositors)
    std::array<int, 3> blocks{1, 1, 1};
    std::array<int, 2> tiles{1, 1};
};

// One frame time a search asks for: the `index`-th candidate of the v search (raisingTiles false)
// or of the s search, with the split and both grids.
struct GridTrial {
    bool raisingTiles = false;
    int index = 0;
    const ProcessSplit& split;
    std::array<int, 3> blocks;
    std::array<int, 2> tiles;
};
using FrameTimer = std::function<double(const GridTrial&)>;

// Chooses r, c, v and s for input.processes: without compositors p renderers; otherwise equations
// (1) and (2) for r and c, then v and s by `rule` (GridRule::Search calls `time` for each candidate
// in turn). Throws std::invalid_argument naming "--processes" as splitProcesses does.
ProcessPlan planProcesses(const PlanInput& input, GridRule rule, const FrameTimer& time = {});

}  // namespace ertvr
