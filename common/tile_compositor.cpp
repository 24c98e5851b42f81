#include "tile_compositor.hpp"

#include "compositing.hpp"
#include "tile_grid.hpp"

#include <string>

namespace ertvr {

namespace {
bool overlap(const PixelRect& a, const PixelRect& b) {
    return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
}
}  // namespace

TileCompositor::TileCompositor(int tileId, const PixelRect& rect, std::vector<int> order, std::vector<PixelRect> pieces)
    : tileId_(tileId), rect_(rect), order_(std::move(order)), received_(order_.size(), false),
      done_(order_.size(), false), ready_(order_.size(), false) {
    if (!pieces.empty() && pieces.size() != order_.size())
        throw std::invalid_argument("tile " + std::to_string(tileId) + ": " + std::to_string(pieces.size()) +
                                    " pieces for " + std::to_string(order_.size()) + " blocks");
    for (std::size_t i = 0; i < order_.size(); ++i) {
        position_[order_[i]] = i;
        pieces_.push_back(pieces.empty() ? rect_ : TileGrid::intersect(pieces[i], rect_));
    }
    // Two blocks are ordered here only if their pieces share pixels; an empty piece (a block that
    // touches the tile only at its edge) then waits for nothing and holds nothing up.
    behind_.resize(order_.size());
    for (std::size_t i = 0; i < order_.size(); ++i)
        for (std::size_t j = i + 1; j < order_.size(); ++j)
            if (overlap(pieces_[i], pieces_[j])) behind_[i].push_back(j);
    for (std::size_t i = 0; i < order_.size(); ++i) ready_[i] = inFrontDone(i);
    SubImage blank;
    blank.reset(rect);
    pixels_ = std::move(blank.pixels);
}

bool TileCompositor::inside(const PixelRect& r, const PixelRect& outer) const {
    return r.isEmpty() || (r.x0 >= outer.x0 && r.y0 >= outer.y0 && r.x1 <= outer.x1 && r.y1 <= outer.y1);
}

bool TileCompositor::inFrontDone(std::size_t index) const {
    for (std::size_t j = 0; j < index; ++j)
        if (!done_[j] && overlap(pieces_[j], pieces_[index])) return false;
    return true;
}

void TileCompositor::accept(int blockId, const PixelRect& rect, const float* pixels) {
    const auto found = position_.find(blockId);
    const std::string where = "tile " + std::to_string(tileId_) + ": block " + std::to_string(blockId);
    if (found == position_.end()) throw std::invalid_argument(where + " does not overlap this tile");
    const std::size_t index = found->second;
    if (received_[index]) throw std::invalid_argument(where + " sent a second subimage");
    if (!inside(rect, rect_)) throw std::invalid_argument(where + ": subimage rectangle outside the tile");
    if (!inside(rect, pieces_[index])) throw std::invalid_argument(where + ": subimage rectangle outside its footprint");
    received_[index] = true;

    if (!ready_[index]) {
        const std::size_t n = 4 * static_cast<std::size_t>(rect.isEmpty() ? 0 : rect.area());
        pending_[index] = {rect, std::vector<float>(pixels, pixels + n)};
        ++bufferedEarly_;
        return;
    }
    composite(index, rect, pixels);
}

void TileCompositor::composite(std::size_t index, const PixelRect& rect, const float* pixels) {
    if (!rect.isEmpty())
        for (int y = rect.y0; y < rect.y1; ++y) {
            float* acc = &pixels_[4 * (static_cast<std::size_t>(y - rect_.y0) * rect_.width() + (rect.x0 - rect_.x0))];
            const float* in = pixels + 4 * static_cast<std::size_t>(y - rect.y0) * rect.width();
            compositeUnder(acc, in, static_cast<std::size_t>(rect.width()));
        }
    done_[index] = true;
    ++composited_;
    // The blocks behind this one that it was holding up; those whose subimage is buffered go next
    // (in M order, each before anything behind it).
    for (std::size_t j : behind_[index]) {
        if (ready_[j] || !inFrontDone(j)) continue;
        ready_[j] = true;
        becameReady(j);
        const auto it = pending_.find(j);
        if (it == pending_.end()) continue;
        const Pending buffered = std::move(it->second);
        pending_.erase(it);
        composite(j, buffered.rect, buffered.pixels.data());
    }
}

void TileCompositor::becameReady(std::size_t index) {
    const auto [first, last] = served_.equal_range(index);
    for (auto it = first; it != last; ++it) {
        staleness_.servedSum += it->second.meanT;
        staleness_.exactSum += meanTransparency(it->second.rect);
        ++staleness_.count;
    }
    served_.erase(first, last);
    if (listener_) listener_(order_[index]);
}

bool TileCompositor::ready(int blockId) const {
    const auto found = position_.find(blockId);
    return found != position_.end() && ready_[found->second];
}

bool TileCompositor::serve(int blockId, const PixelRect& rect, float* out) {
    transparency(rect, out);
    const auto found = position_.find(blockId);
    if (found == position_.end()) return false;
    const bool exact = ready_[found->second];
    if (rect.isEmpty()) return exact;
    double sum = 0;
    for (std::size_t i = 0, n = static_cast<std::size_t>(rect.area()); i < n; ++i) sum += out[i];
    const double mean = sum / static_cast<double>(rect.area());
    if (exact) {
        // Served and exact are the same, but it counts in the mean staleness.
        staleness_.servedSum += mean;
        staleness_.exactSum += mean;
        ++staleness_.count;
    } else {
        served_.insert({found->second, {rect, mean}});
    }
    return exact;
}

double TileCompositor::meanTransparency(const PixelRect& rect) const {
    double sum = 0;
    for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x)
            sum += pixels_[4 * (static_cast<std::size_t>(y - rect_.y0) * rect_.width() + (x - rect_.x0)) + 3];
    return sum / static_cast<double>(rect.area());
}

void TileCompositor::transparency(const PixelRect& rect, float* out) const {
    for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x)
            *out++ = pixels_[4 * (static_cast<std::size_t>(y - rect_.y0) * rect_.width() + (x - rect_.x0)) + 3];
}

}  // namespace ertvr
