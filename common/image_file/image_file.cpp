#include "image_file.hpp"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <new>
#include <string>
#include <system_error>

namespace ertvr {

namespace {

std::string lowerExtension(const std::filesystem::path& file) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    return ext;
}

// Writes through `write` (which returns an error message, empty on success) to a temporary name beside
// `file`, then renames it into place: a failed write never leaves a file that looks valid.
void writeAtomically(const std::filesystem::path& file, const std::function<std::string(const std::filesystem::path&)>& write) {
    std::filesystem::path temp = file;
    std::string name = file.stem().string();
    name.insert(0, 1, '.');  // (built in steps: GCC 12 warns falsely on "." + std::string)
    name += ".partial";
    name += file.extension().string();
    temp.replace_filename(name);
    std::string error;
    try {
        error = write(temp);
    } catch (const std::exception& e) {
        error = e.what();
    }
    std::error_code ec;
    if (!error.empty()) {
        std::filesystem::remove(temp, ec);
        throw ImageError(file.string() + ": write failed: " + error);
    }
    std::filesystem::rename(temp, file, ec);
    if (ec) {
        std::filesystem::remove(temp, ec);
        throw ImageError(file.string() + ": cannot move the written image into place: " + ec.message());
    }
}

// 8-bit pixels as a PNG stores them.
struct PngPixels {
    int width = 0, height = 0, channels = 0;  // channels: 3 (RGB) or 4 (RGBA, straight alpha)
    bool srgb = false;                        // tagged sRGB (gAMA, sRGB and cHRM chunks) or untagged
    std::vector<std::uint8_t> bytes;
};

// The frame composited over the background (straight alpha), straight colour in 8 bits.
PngPixels pngPixels(const Image& image, const std::array<float, 4>& background, PngEncoding encoding) {
    PngPixels out;
    out.width = image.width;
    out.height = image.height;
    const std::size_t pixels = static_cast<std::size_t>(image.width) * image.height;
    const bool opaque = background[3] >= 1.0f;
    out.channels = opaque ? 3 : 4;
    out.srgb = encoding == PngEncoding::Srgb;
    out.bytes.resize(pixels * out.channels);
    const auto quantise = [&](float linear) {
        const float v = out.srgb ? encodeSrgb(linear) : std::clamp(linear, 0.0f, 1.0f);
        return static_cast<std::uint8_t>(std::lround(v * 255.0f));
    };
    for (std::size_t i = 0; i < pixels; ++i) {
        const float* p = &image.rgba[4 * i];
        const float behind = 1.0f - p[3];
        const float alpha = p[3] + behind * background[3];
        for (int ch = 0; ch < 3; ++ch) {
            float premultiplied = p[ch] + behind * background[ch] * background[3];
            const float straight = alpha > 0.0f ? premultiplied / alpha : 0.0f;
            out.bytes[i * out.channels + ch] = quantise(straight);
        }
        if (!opaque) out.bytes[i * out.channels + 3] = static_cast<std::uint8_t>(std::lround(std::clamp(alpha, 0.0f, 1.0f) * 255.0f));
    }
    return out;
}

// libpng reports an error by longjmp out of the call that met it. The error handler keeps the message
// here; writePng holds no C++ object that is constructed after its setjmp, so the jump skips no destructor.
struct PngError {
    char message[256] = "unknown libpng error";
};

void onPngError(png_structp png, png_const_charp message) {
    auto* error = static_cast<PngError*>(png_get_error_ptr(png));
    std::snprintf(error->message, sizeof error->message, "%s", message);
    png_longjmp(png, 1);
}

void onPngWarning(png_structp, png_const_charp) {}

void appendToMemory(png_structp png, png_bytep data, png_size_t length) {
    auto* memory = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(png));
    try {
        memory->insert(memory->end(), data, data + length);
    } catch (const std::bad_alloc&) {
        png_error(png, "out of memory");  // an exception must not cross libpng's C frames
    }
}

void flushNothing(png_structp) {}

// Writes `pixels` to `file` (when not null) or appends them to `memory`; returns libpng's message on
// failure, empty on success. zlib `level`: 1 is fastest, 9 smallest.
std::string writePng(const PngPixels& pixels, std::FILE* file, std::vector<unsigned char>* memory, int level) {
    PngError error;
    std::vector<png_bytep> rows(static_cast<std::size_t>(pixels.height));
    for (int y = 0; y < pixels.height; ++y)
        rows[y] = const_cast<png_bytep>(pixels.bytes.data() + static_cast<std::size_t>(y) * pixels.width * pixels.channels);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
    if (png == nullptr) return "cannot create a PNG writer";
    png_infop info = png_create_info_struct(png);
    if (info == nullptr) {
        png_destroy_write_struct(&png, nullptr);
        return "cannot create a PNG writer";
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return error.message;
    }
    if (file != nullptr)
        png_init_io(png, file);
    else
        png_set_write_fn(png, memory, appendToMemory, flushNothing);
    png_set_IHDR(png, info, static_cast<png_uint_32>(pixels.width), static_cast<png_uint_32>(pixels.height), 8,
                 pixels.channels == 4 ? PNG_COLOR_TYPE_RGB_ALPHA : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (pixels.srgb) png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_set_compression_level(png, level);
    png_set_rows(png, info, rows.data());
    png_write_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
    png_destroy_write_struct(&png, &info);
    return {};
}

std::string writePngFile(const PngPixels& pixels, const std::filesystem::path& file) {
    std::FILE* out = std::fopen(file.c_str(), "wb");
    if (out == nullptr) return std::error_code(errno, std::generic_category()).message();
    std::string error = writePng(pixels, out, nullptr, 6);
    if (std::fclose(out) != 0 && error.empty()) error = std::error_code(errno, std::generic_category()).message();
    return error;
}

// Premultiplied linear RGBA as 32-bit floats, ZIP-compressed (OpenEXR's default, as OpenImageIO wrote it).
std::string writeExrFile(const Image& image, const std::filesystem::path& file) {
    Imf::Header header(image.width, image.height);
    static constexpr const char* channels[4] = {"R", "G", "B", "A"};
    Imf::FrameBuffer frame;
    const std::size_t xStride = 4 * sizeof(float), yStride = xStride * image.width;
    for (int ch = 0; ch < 4; ++ch) {
        header.channels().insert(channels[ch], Imf::Channel(Imf::FLOAT));
        frame.insert(channels[ch], Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(image.rgba.data() + ch)),
                                              xStride, yStride));
    }
    Imf::OutputFile out(file.c_str(), header);  // throws (an std::exception) on any failure
    out.setFrameBuffer(frame);
    out.writePixels(image.height);
    return {};
}

}  // namespace

void writeImage(const Image& image, const std::filesystem::path& file, const std::array<float, 4>& background,
                PngEncoding encoding) {
    if (image.width <= 0 || image.height <= 0) throw ImageError(file.string() + ": image has no pixels");
    const std::string ext = lowerExtension(file);
    if (ext == ".exr") {
        writeAtomically(file, [&](const std::filesystem::path& temp) { return writeExrFile(image, temp); });
        return;
    }
    if (ext != ".png") throw ImageError(file.string() + ": unsupported image extension '" + ext + "' (use .png or .exr)");
    const PngPixels pixels = pngPixels(image, background, encoding);
    writeAtomically(file, [&](const std::filesystem::path& temp) { return writePngFile(pixels, temp); });
}

std::vector<unsigned char> encodePng(const Image& image, const std::array<float, 4>& background, PngEncoding encoding) {
    if (image.width <= 0 || image.height <= 0) throw ImageError("PNG in memory: image has no pixels");
    const PngPixels pixels = pngPixels(image, background, encoding);
    std::vector<unsigned char> png;
    png.reserve(pixels.bytes.size() / 4);
    // A frame sent once is not worth zlib's default effort: level 1 encodes a 512x512 frame in a
    // fraction of the time for a somewhat larger file (lossless either way).
    const std::string error = writePng(pixels, nullptr, &png, 1);
    if (!error.empty()) throw ImageError("PNG in memory: " + error);
    return png;
}

}  // namespace ertvr
