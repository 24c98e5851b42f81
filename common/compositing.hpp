// The front-to-back "over" operator on (r, g, b, T) pixels with premultiplied colour:
// C = C_front + T_front C_back, T = T_front T_back. Associative, so pieces can be composited in any
// grouping that keeps their order (docs/design-notes.md §1). Every compositing strategy uses this one definition.
#pragma once

#include <cstddef>

namespace ertvr {

// front = front over back, for `pixels` consecutive pixels.
inline void compositeUnder(float* front, const float* back, std::size_t pixels) {
    for (std::size_t i = 0; i < pixels; ++i, front += 4, back += 4) {
        front[0] += front[3] * back[0];
        front[1] += front[3] * back[1];
        front[2] += front[3] * back[2];
        front[3] *= back[3];
    }
}

// back = front over back, for `pixels` consecutive pixels (when the pixels in front arrive later).
inline void compositeOver(const float* front, float* back, std::size_t pixels) {
    for (std::size_t i = 0; i < pixels; ++i, front += 4, back += 4) {
        back[0] = front[0] + front[3] * back[0];
        back[1] = front[1] + front[3] * back[1];
        back[2] = front[2] + front[3] * back[2];
        back[3] = front[3] * back[3];
    }
}

}  // namespace ertvr
