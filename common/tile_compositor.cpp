#include "tile_compositor.hpp"

#include "compositing.hpp"
#include "tile_grid.hpp"

#include <algorithm>
#include <string>

namespace ertvr {

namespace {
bool overlap(const PixelRect& a, const PixelRect& b) {
    return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
}

// The sum of n values `stride` apart, in eight float lanes (which the compiler keeps in one vector
// register) added up in double at the end: a single running sum is a chain of dependent additions,
// and serve() takes one for every transparency reply. It only feeds the staleness statistics.
double laneSum(const float* v, std::size_t n, std::size_t stride) {
    float lane[8] = {};
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (std::size_t k = 0; k < 8; ++k) lane[k] += v[(i + k) * stride];
    double sum = 0;
    for (; i < n; ++i) sum += v[i * stride];
    for (float l : lane) sum += l;
    return sum;
}
}  // namespace

TileCompositor::TileCompositor(int tileId, const PixelRect& rect, const std::vector<int>& order,
                               const std::vector<PixelRect>& pieces)
    : tileId_(tileId), rect_(rect) {
    reset(order, pieces);
}

void TileCompositor::reset(const std::vector<int>& order, const std::vector<PixelRect>& pieces) {
    if (!pieces.empty() && pieces.size() != order.size())
        throw std::invalid_argument("tile " + std::to_string(tileId_) + ": " + std::to_string(pieces.size()) +
                                    " pieces for " + std::to_string(order.size()) + " blocks");
    const std::size_t n = order.size();
    order_.assign(order.begin(), order.end());
    received_.assign(n, false);
    composited_ = 0;
    bufferedEarly_ = 0;
    staleness_ = {};
    position_.clear();
    pieces_.clear();
    for (std::size_t i = 0; i < n; ++i) {
        position_.push_back({order_[i], i});
        pieces_.push_back(pieces.empty() ? rect_ : intersect(pieces[i], rect_));
    }
    std::sort(position_.begin(), position_.end());
    if (behind_.size() < n) behind_.resize(n);
    if (pending_.size() < n) pending_.resize(n);
    if (served_.size() < n) served_.resize(n);
    // Two blocks are ordered here only if their pieces share pixels; an empty piece (a block that
    // touches the tile only at its edge) then waits for nothing and holds nothing up.
    waiting_.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        behind_[i].clear();
        pending_[i].held = false;
        served_[i].clear();
        for (std::size_t j = i + 1; j < n; ++j)
            if (overlap(pieces_[i], pieces_[j])) {
                behind_[i].push_back(j);
                ++waiting_[j];
            }
    }
    image_.reset(rect_);
}

std::size_t TileCompositor::indexOf(int blockId) const {
    const auto found = std::lower_bound(position_.begin(), position_.end(), std::pair<int, std::size_t>(blockId, 0));
    return found != position_.end() && found->first == blockId ? found->second : npos;
}

bool TileCompositor::inside(const PixelRect& r, const PixelRect& outer) const {
    return r.isEmpty() || (r.x0 >= outer.x0 && r.y0 >= outer.y0 && r.x1 <= outer.x1 && r.y1 <= outer.y1);
}

void TileCompositor::accept(int blockId, const PixelRect& rect, const float* pixels) {
    const std::size_t index = indexOf(blockId);
    // Built only to throw: a string each subimage was an allocation per message.
    const auto where = [&] { return "tile " + std::to_string(tileId_) + ": block " + std::to_string(blockId); };
    if (index == npos) throw std::invalid_argument(where() + " does not overlap this tile");
    if (received_[index]) throw std::invalid_argument(where() + " sent a second subimage");
    if (!inside(rect, rect_)) throw std::invalid_argument(where() + ": subimage rectangle outside the tile");
    if (!inside(rect, pieces_[index])) throw std::invalid_argument(where() + ": subimage rectangle outside its footprint");
    received_[index] = true;

    if (waiting_[index] > 0) {
        const std::size_t n = 4 * static_cast<std::size_t>(rect.isEmpty() ? 0 : rect.area());
        Pending& p = pending_[index];
        p.held = true;
        p.rect = rect;
        p.pixels.assign(pixels, pixels + n);
        ++bufferedEarly_;
        return;
    }
    composite(index, rect, pixels);
}

void TileCompositor::composite(std::size_t index, const PixelRect& rect, const float* pixels) {
    if (!rect.isEmpty())
        for (int y = rect.y0; y < rect.y1; ++y) {
            float* acc = image_.at(rect.x0, y);
            const float* in = pixels + 4 * static_cast<std::size_t>(y - rect.y0) * rect.width();
            compositeUnder(acc, in, static_cast<std::size_t>(rect.width()));
        }
    ++composited_;
    // The blocks behind this one that it was holding up; those whose subimage is buffered go next
    // (in M order, each before anything behind it).
    for (std::size_t j : behind_[index]) {
        if (--waiting_[j] > 0) continue;
        becameReady(j);
        Pending& buffered = pending_[j];
        if (!buffered.held) continue;
        buffered.held = false;
        composite(j, buffered.rect, buffered.pixels.data());
    }
}

void TileCompositor::becameReady(std::size_t index) {
    for (const Served& s : served_[index]) {
        staleness_.servedSum += s.meanT;
        staleness_.exactSum += meanTransparency(s.rect);
        ++staleness_.count;
    }
    served_[index].clear();
    if (listener_) listener_(order_[index]);
}

bool TileCompositor::ready(int blockId) const {
    const std::size_t index = indexOf(blockId);
    return index != npos && waiting_[index] == 0;
}

bool TileCompositor::serve(int blockId, const PixelRect& rect, float* out) {
    transparency(rect, out);
    const std::size_t index = indexOf(blockId);
    if (index == npos) return false;
    const bool exact = waiting_[index] == 0;
    if (rect.isEmpty()) return exact;
    const double mean = laneSum(out, static_cast<std::size_t>(rect.area()), 1) / static_cast<double>(rect.area());
    if (exact) {
        // Served and exact are the same, but it counts in the mean staleness.
        staleness_.servedSum += mean;
        staleness_.exactSum += mean;
        ++staleness_.count;
    } else {
        served_[index].push_back({rect, mean});
    }
    return exact;
}

double TileCompositor::meanTransparency(const PixelRect& rect) const {
    double sum = 0;
    for (int y = rect.y0; y < rect.y1; ++y) sum += laneSum(image_.at(rect.x0, y) + 3, static_cast<std::size_t>(rect.width()), 4);
    return sum / static_cast<double>(rect.area());
}

void TileCompositor::transparency(const PixelRect& rect, float* out) const {
    // Row pointers, not at() per pixel: a reply is served for every piece of every block.
    for (int y = rect.y0; y < rect.y1; ++y) {
        const float* row = image_.at(rect.x0, y);
        for (int x = 0, w = rect.width(); x < w; ++x) *out++ = row[4 * x + 3];
    }
}

}  // namespace ertvr
