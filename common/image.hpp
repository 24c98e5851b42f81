// A rendered frame. Pixels are premultiplied linear RGBA, alpha = 1 - T, row 0 at the top. Its files
// (PNG, EXR) are image_file/image_file.hpp's, kept apart so that only the launcher links OpenImageIO.
#pragma once

#include <array>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace ertvr {

class ImageError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct Image {
    int width = 0, height = 0;
    std::vector<float> rgba;  // 4 floats per pixel

    Image() = default;
    Image(int w, int h) : width(w), height(h), rgba(4 * static_cast<std::size_t>(w) * h, 0.0f) {}
    float* at(int x, int y) { return &rgba[4 * (static_cast<std::size_t>(y) * width + x)]; }
    const float* at(int x, int y) const { return &rgba[4 * (static_cast<std::size_t>(y) * width + x)]; }
};

// The largest per-channel difference between two images of the same size: how every comparison
// with the sequential renderer is measured.
double maxDifference(const Image& a, const Image& b);

enum class PngEncoding { Srgb, Linear };

// sRGB transfer curve for a linear value in [0, 1].
float encodeSrgb(float linear);

}  // namespace ertvr
