#include "image.hpp"

#include <algorithm>
#include <cmath>

namespace ertvr {

double maxDifference(const Image& a, const Image& b) {
    if (a.width != b.width || a.height != b.height) throw ImageError("maxDifference: images of different sizes");
    double d = 0;
    for (std::size_t i = 0; i < a.rgba.size(); ++i) d = std::max(d, static_cast<double>(std::abs(a.rgba[i] - b.rgba[i])));
    return d;
}

float encodeSrgb(float v) {
    v = std::clamp(v, 0.0f, 1.0f);
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace ertvr
