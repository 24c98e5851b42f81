// Any image file, read through OpenImageIO: the tests' check of the files ertvr writes, by a reader
// independent of the writer (image_file.hpp). A library of its own (ertvr_image_reader) that only the
// tests link, so that no ertvr executable carries OpenImageIO's 260 libraries.
#pragma once

#include "image.hpp"

#include <filesystem>

namespace ertvr {

// Reads any image OpenImageIO understands as float RGBA (channels it lacks: colour 0, alpha 1);
// values as stored in the file (8-bit PNG values are scaled to [0, 1], not decoded from sRGB).
Image readImage(const std::filesystem::path& file);

}  // namespace ertvr
