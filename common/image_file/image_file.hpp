// A frame's files. PNG holds the frame composited over the background, 8-bit, sRGB-encoded by default
// or with the colours as they are (linear, as VTK and ParaView write them); EXR holds the premultiplied
// linear RGBA as floats. The format follows the file's extension. Files are written to a temporary
// name and renamed, so a failed write never leaves a file that looks valid.
// Written through libpng and OpenEXR, the libraries OpenImageIO itself uses for these two formats, but
// without the 260 others Debian's OpenImageIO pulls in (OpenVDB, GDAL, FFmpeg, poppler, ...: 110 MiB
// resident and 30 MiB of heap from their initialisers in every process that links it), so that the
// launcher, which holds no volume, stays small (issue 19). The tests read these files back through
// OpenImageIO (image_reader.hpp), a reader independent of this writer.
// A library of its own (ertvr_image_file): the launcher links it, the renderer and the compositor do not.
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

}  // namespace ertvr
