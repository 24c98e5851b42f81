#include "guideline.hpp"

#include "macrocell_grid.hpp"
#include "scene.hpp"
#include "sequential_renderer.hpp"
#include "tile_compositor.hpp"
#include "volume_generators.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace ertvr {

ProcessSplit splitProcesses(int p, const GuidelineCosts& costs, double volumeN, double screenN) {
    if (p < 2)
        throw std::invalid_argument("--processes: expected at least 2 (one renderer and one compositor), got " +
                                    std::to_string(p));
    if (!(costs.w2 > 0) || !(costs.w1 >= 0) || !std::isfinite(costs.w1) || !std::isfinite(costs.w2))
        throw std::invalid_argument("guideline costs: expected w1 >= 0 and w2 > 0, finite");
    if (!(volumeN > 0) || !(screenN > 0)) throw std::invalid_argument("guideline: expected volume and screen sizes > 0");

    ProcessSplit split;
    split.ratio = (costs.w1 + costs.w2) / costs.w2 * (volumeN * volumeN * volumeN) / (screenN * screenN);
    // Frame time of a split in units of the compositing work: rendering is `ratio` times as much.
    const auto slowerSide = [&](int r) { return std::max(split.ratio / r, 1.0 / (p - r)); };
    const double exact = p * split.ratio / (1.0 + split.ratio);
    const int below = std::clamp(static_cast<int>(std::floor(exact)), 1, p - 1);
    const int above = std::clamp(below + 1, 1, p - 1);
    split.renderers = slowerSide(above) <= slowerSide(below) ? above : below;
    split.compositors = p - split.renderers;
    return split;
}

int stopWhenNoLongerFalling(const std::vector<std::pair<int, double>>& times, double tolerance) {
    if (times.empty()) throw std::invalid_argument("stop rule: no measurements");
    for (std::size_t i = 0; i + 1 < times.size(); ++i)
        if (!(times[i + 1].second < times[i].second * (1.0 - tolerance))) return times[i].first;
    return times.back().first;
}

namespace {

// Raises the axis whose divisions are longest (extent / count, compared exactly in integers; ties
// to the lower axis) among those that can still be raised; false when none can.
template <std::size_t N>
bool raiseLongest(std::array<int, N>& counts, const std::array<int, N>& extent) {
    int best = -1;
    for (std::size_t a = 0; a < N; ++a) {
        if (counts[a] >= extent[a]) continue;
        const auto b = static_cast<std::size_t>(best);
        if (best < 0 || static_cast<long long>(extent[a]) * counts[b] > static_cast<long long>(extent[b]) * counts[a])
            best = static_cast<int>(a);
    }
    if (best < 0) return false;
    ++counts[static_cast<std::size_t>(best)];
    return true;
}

template <std::size_t N>
long long product(const std::array<int, N>& counts) {
    return std::accumulate(counts.begin(), counts.end(), 1LL, [](long long x, int y) { return x * y; });
}

template <std::size_t N>
std::vector<std::array<int, N>> candidates(int minimum, const std::array<int, N>& extent, int limit,
                                           const std::string& tooFew) {
    if (limit < 1) throw std::invalid_argument("candidates: expected a limit of at least 1");
    if (product(extent) < minimum) throw std::invalid_argument(tooFew + std::to_string(product(extent)));
    std::array<int, N> counts;
    counts.fill(1);
    while (product(counts) < minimum) raiseLongest(counts, extent);
    std::vector<std::array<int, N>> out{counts};
    while (static_cast<int>(out.size()) < limit && raiseLongest(counts, extent)) out.push_back(counts);
    return out;
}

double median(std::vector<double> values) {
    std::sort(values.begin(), values.end());
    return values[values.size() / 2];
}

// w1: seconds per sample of the sequential kernel on one thread, every sample taken.
double measureSampleCost(const CostProbe& probe) {
    Scene scene;
    GeneratorSpec noise;
    noise.kind = GeneratorKind::Noise;
    noise.dims = {probe.volumeSize, probe.volumeSize, probe.volumeSize};
    scene.volume.generator = noise;
    // A faint, non-zero opacity everywhere: no cell is empty and no ray saturates.
    scene.transfer.points = {{0.0, {0.2f, 0.4f, 0.8f, 0.002f}}, {1.0, {1.0f, 0.8f, 0.2f, 0.01f}}};
    ViewSpec view;
    view.azimuthDeg = 30;  // off the axes, so rays cross cells in every direction as in a real frame
    view.elevationDeg = 20;
    scene.camera.views = {view};
    scene.image.width = scene.image.height = probe.imageSize;
    scene.render.ertThreshold = 1.0;
    scene.render.emptySpaceSkipping = false;
    const SequentialRenderer renderer(scene, generateVolume(noise), 1);
    renderer.render(0);  // warm the caches and the pages of the brick
    std::vector<double> perSample;
    for (int i = 0; i < probe.repetitions; ++i) {
        const FrameResult f = renderer.render(0);
        perSample.push_back(f.wallMs / 1000.0 / static_cast<double>(std::max<std::uint64_t>(f.counters.samples, 1)));
    }
    return median(perSample);
}

// w2: seconds per pixel of TileCompositor::accept, subimages covering the whole tile, in order.
double measurePixelCost(const CostProbe& probe) {
    const PixelRect rect{0, 0, probe.tileSize, probe.tileSize};
    std::vector<int> order(static_cast<std::size_t>(probe.blocks));
    std::iota(order.begin(), order.end(), 0);
    // Colour and transparency that keep T away from 0 and 1 over all the blocks, as in a real frame.
    std::vector<float> sub(4 * static_cast<std::size_t>(rect.area()));
    for (std::size_t i = 0; i < sub.size(); i += 4) {
        sub[i] = sub[i + 1] = sub[i + 2] = 0.01f;
        sub[i + 3] = 0.97f;
    }
    std::vector<double> perPixel;
    for (int i = 0; i < probe.repetitions + 1; ++i) {
        TileCompositor tile(0, rect, order);
        const auto start = std::chrono::steady_clock::now();
        for (int b = 0; b < probe.blocks; ++b) tile.accept(b, rect, sub.data());
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (i > 0) perPixel.push_back(seconds / (static_cast<double>(rect.area()) * probe.blocks));  // 0 warms up
    }
    return median(perPixel);
}

}  // namespace

std::array<int, 3> cyclicBlockGrid(int renderers, std::array<int, 3> cells) {
    int k = 1;
    while (k * k * k < 8 * renderers) ++k;
    return {std::min(k, cells[0]), std::min(k, cells[1]), std::min(k, cells[2])};
}

std::vector<std::array<int, 3>> blockCandidates(int renderers, std::array<int, 3> cells, int limit) {
    return candidates<3>(renderers, cells, limit,
                         std::to_string(renderers) + " renderers need as many blocks, but the macrocells are only ");
}

std::vector<std::array<int, 2>> tileCandidates(int compositors, std::array<int, 2> pixels, int limit) {
    return candidates<2>(compositors, pixels, limit,
                         std::to_string(compositors) + " compositors need as many tiles, but the pixels are only ");
}

GuidelineCosts measureCosts(const CostProbe& probe) {
    if (probe.volumeSize < 2 || probe.imageSize < 1 || probe.tileSize < 1 || probe.blocks < 1 || probe.repetitions < 1)
        throw std::invalid_argument("cost probe: expected volume >= 2 and image, tile, blocks, repetitions >= 1");
    return {measureSampleCost(probe), measurePixelCost(probe)};
}

std::array<int, 2> tilesForCompositors(std::array<int, 2> tiles, int compositors) {
    while (tiles[0] * tiles[1] < compositors) tiles[tiles[0] <= tiles[1] ? 0 : 1] *= 2;
    return tiles;
}

std::array<int, 2> readyScheduleTiles(std::array<int, 2> tiles, std::array<int, 3> blocks, std::array<int, 2> pixels) {
    const int want = static_cast<int>(std::ceil(kReadyTilesPerBlock * std::max({blocks[0], blocks[1], blocks[2]})));
    for (int a = 0; a < 2; ++a) tiles[a] = std::max(tiles[a], std::min(want, std::max(1, pixels[a] / kReadyMinTilePixels)));
    return tiles;
}

namespace {

// Times candidates in order, stopping at the first that is not faster than the one before; returns
// the chosen one (the stop rule over what was timed).
template <class Grid>
Grid searchFalling(const std::vector<Grid>& candidates, const std::function<double(int, const Grid&)>& time) {
    std::vector<std::pair<int, double>> times;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        times.emplace_back(static_cast<int>(i), time(static_cast<int>(i), candidates[i]));
        if (stopWhenNoLongerFalling(times, kGridSearchTolerance) != static_cast<int>(i)) break;
    }
    return candidates[static_cast<std::size_t>(stopWhenNoLongerFalling(times, kGridSearchTolerance))];
}

}  // namespace

ProcessPlan planProcesses(const PlanInput& in, GridRule rule, const FrameTimer& time) {
    ProcessPlan plan{{}, in.blocks, in.tiles};
    if (!in.compositors) {
        plan.split = {in.processes, 0, 0};
        return plan;
    }
    const double voxels = 1.0 * in.volumeDims[0] * in.volumeDims[1] * in.volumeDims[2];
    plan.split = splitProcesses(in.processes, in.costs, std::cbrt(voxels), std::sqrt(1.0 * in.image[0] * in.image[1]));
    const ProcessSplit& split = plan.split;
    const std::array<int, 3> cells = CellGeometry(in.volumeDims, in.cellSize).cells();
    if (rule == GridRule::Cyclic) {
        plan.blocks = cyclicBlockGrid(split.renderers, cells);
        plan.tiles = tilesForCompositors(in.tiles, split.compositors);
    } else if (rule == GridRule::Search) {
        const auto vCandidates = blockCandidates(split.renderers, cells, kGridSearchCandidates);
        const auto sCandidates = tileCandidates(split.compositors, in.image, kGridSearchCandidates);
        const std::array<int, 2> searchTiles =
            kGridSearchTiles[0] * kGridSearchTiles[1] >= split.compositors ? kGridSearchTiles : sCandidates.front();
        plan.blocks = searchFalling<std::array<int, 3>>(vCandidates, [&](int i, const std::array<int, 3>& v) {
            return time({false, i, split, v, searchTiles});
        });
        plan.tiles = searchFalling<std::array<int, 2>>(sCandidates, [&](int i, const std::array<int, 2>& s) {
            return time({true, i, split, plan.blocks, s});
        });
    }
    return plan;
}

}  // namespace ertvr
