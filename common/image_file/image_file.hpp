// A frame's files. PNG holds the frame composited over the background, 8-bit, sRGB-encoded by default
// or with the colours as they are (linear, as VTK and ParaView write them); EXR holds the premultiplied
// linear RGBA as floats. The format follows the file's extension. Files are written to a temporary
// name and renamed, so a failed write never leaves a file that looks valid.
// A library of its own (ertvr_image_file), because it needs OpenImageIO and everything that pulls in:
// the launcher links it, the renderer and the compositor do not.
#pragma once

#include "image.hpp"

#include <array>
#include <filesystem>
#include <vector>

namespace ertvr {

// Writes `image` to `file` (.png or .exr); `background` is straight linear RGBA.
void writeImage(const Image& image, const std::filesystem::path& file, const std::array<float, 4>& background,
                PngEncoding encoding = PngEncoding::Srgb);

// The pixels of the PNG file writeImage would write, in memory and compressed faster (a frame
// served over HTTP).
std::vector<unsigned char> encodePng(const Image& image, const std::array<float, 4>& background,
                                     PngEncoding encoding = PngEncoding::Srgb);

// Reads any image OpenImageIO understands as float RGBA (channels it lacks: colour 0, alpha 1);
// values as stored in the file (8-bit PNG values are scaled to [0, 1], not decoded from sRGB).
Image readImage(const std::filesystem::path& file);

}  // namespace ertvr
