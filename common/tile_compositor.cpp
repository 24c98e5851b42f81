#include "tile_compositor.hpp"

#include "compositing.hpp"

#include <string>

namespace ertvr {

TileCompositor::TileCompositor(int tileId, const PixelRect& rect, std::vector<int> order)
    : tileId_(tileId), rect_(rect), order_(std::move(order)), received_(order_.size(), false) {
    for (std::size_t i = 0; i < order_.size(); ++i) position_[order_[i]] = i;
    SubImage blank;
    blank.reset(rect);
    pixels_ = std::move(blank.pixels);
}

bool TileCompositor::inside(const PixelRect& r) const {
    return r.isEmpty() || (r.x0 >= rect_.x0 && r.y0 >= rect_.y0 && r.x1 <= rect_.x1 && r.y1 <= rect_.y1);
}

void TileCompositor::accept(int blockId, const PixelRect& rect, const float* pixels) {
    const auto found = position_.find(blockId);
    const std::string where = "tile " + std::to_string(tileId_) + ": block " + std::to_string(blockId);
    if (found == position_.end()) throw std::invalid_argument(where + " does not overlap this tile");
    if (received_[found->second]) throw std::invalid_argument(where + " sent a second subimage");
    if (!inside(rect)) throw std::invalid_argument(where + ": subimage rectangle outside the tile");
    received_[found->second] = true;

    if (found->second != next_) {
        const std::size_t n = 4 * static_cast<std::size_t>(rect.isEmpty() ? 0 : rect.area());
        pending_[found->second] = {rect, std::vector<float>(pixels, pixels + n)};
        ++bufferedEarly_;
        return;
    }
    composite(rect, pixels);
    ++next_;
    // Everything buffered that is now next in M.
    for (auto it = pending_.find(next_); it != pending_.end(); it = pending_.find(next_)) {
        composite(it->second.rect, it->second.pixels.data());
        pending_.erase(it);
        ++next_;
    }
}

void TileCompositor::composite(const PixelRect& rect, const float* pixels) {
    if (rect.isEmpty()) return;
    for (int y = rect.y0; y < rect.y1; ++y) {
        float* acc = &pixels_[4 * (static_cast<std::size_t>(y - rect_.y0) * rect_.width() + (rect.x0 - rect_.x0))];
        const float* in = pixels + 4 * static_cast<std::size_t>(y - rect.y0) * rect.width();
        compositeUnder(acc, in, static_cast<std::size_t>(rect.width()));
    }
}

void TileCompositor::transparency(const PixelRect& rect, float* out) const {
    for (int y = rect.y0; y < rect.y1; ++y)
        for (int x = rect.x0; x < rect.x1; ++x)
            *out++ = pixels_[4 * (static_cast<std::size_t>(y - rect_.y0) * rect_.width() + (x - rect_.x0)) + 3];
}

}  // namespace ertvr
