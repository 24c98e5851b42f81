// A rendered frame and its files. Pixels are premultiplied linear RGBA, alpha = 1 - T, row 0 at
// the top. PNG holds the frame composited over the background, 8-bit, sRGB-encoded by default or
// with the colours as they are (linear, as VTK and ParaView write them); EXR holds the premultiplied
// linear RGBA as floats. The format follows the file's extension. Files are written to a temporary
// name and renamed, so a failed write never leaves a file that looks valid.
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

// Writes `image` to `file` (.png or .exr); `background` is straight linear RGBA.
void writeImage(const Image& image, const std::filesystem::path& file, const std::array<float, 4>& background,
                PngEncoding encoding = PngEncoding::Srgb);

// Reads any image OpenImageIO understands as float RGBA (channels it lacks: colour 0, alpha 1);
// values as stored in the file (8-bit PNG values are scaled to [0, 1], not decoded from sRGB).
Image readImage(const std::filesystem::path& file);

}  // namespace ertvr
