#include "image_file.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <system_error>

namespace ertvr {

namespace {

std::string lowerExtension(const std::filesystem::path& file) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    return ext;
}

void writeWithOiio(const std::filesystem::path& file, const OIIO::ImageSpec& spec, OIIO::TypeDesc type, const void* data) {
    // Same extension on the temporary file, so OpenImageIO picks the same format.
    std::filesystem::path temp = file;
    std::string name = file.stem().string();
    name.insert(0, 1, '.');  // (built in steps: GCC 12 warns falsely on "." + std::string)
    name += ".partial";
    name += file.extension().string();
    temp.replace_filename(name);
    auto out = OIIO::ImageOutput::create(temp.string());
    if (!out) throw ImageError(file.string() + ": cannot write this format: " + OIIO::geterror());
    if (!out->open(temp.string(), spec) || !out->write_image(type, data) || !out->close()) {
        const std::string message = out->geterror();
        std::error_code ignored;
        std::filesystem::remove(temp, ignored);
        throw ImageError(file.string() + ": write failed: " + message);
    }
    std::error_code ec;
    std::filesystem::rename(temp, file, ec);
    if (ec) {
        std::filesystem::remove(temp, ec);
        throw ImageError(file.string() + ": cannot move the written image into place: " + ec.message());
    }
}

// The frame composited over the background (straight alpha), straight colour in 8 bits, and the
// spec PNG stores it with.
std::vector<std::uint8_t> pngPixels(const Image& image, const std::array<float, 4>& background, PngEncoding encoding,
                                    OIIO::ImageSpec& spec) {
    const std::size_t pixels = static_cast<std::size_t>(image.width) * image.height;
    const bool opaque = background[3] >= 1.0f;
    const int channels = opaque ? 3 : 4;
    std::vector<std::uint8_t> bytes(pixels * channels);
    const auto quantise = [&](float linear) {
        const float v = encoding == PngEncoding::Srgb ? encodeSrgb(linear) : std::clamp(linear, 0.0f, 1.0f);
        return static_cast<std::uint8_t>(std::lround(v * 255.0f));
    };
    for (std::size_t i = 0; i < pixels; ++i) {
        const float* p = &image.rgba[4 * i];
        const float behind = 1.0f - p[3];
        const float alpha = p[3] + behind * background[3];
        for (int ch = 0; ch < 3; ++ch) {
            float premultiplied = p[ch] + behind * background[ch] * background[3];
            const float straight = alpha > 0.0f ? premultiplied / alpha : 0.0f;
            bytes[i * channels + ch] = quantise(straight);
        }
        if (!opaque) bytes[i * channels + 3] = static_cast<std::uint8_t>(std::lround(std::clamp(alpha, 0.0f, 1.0f) * 255.0f));
    }
    spec = OIIO::ImageSpec(image.width, image.height, channels, OIIO::TypeDesc::UINT8);
    if (!opaque) {
        spec.alpha_channel = 3;
        spec.attribute("oiio:UnassociatedAlpha", 1);
    }
    if (encoding == PngEncoding::Srgb) spec.attribute("oiio:ColorSpace", "sRGB");
    return bytes;
}

}  // namespace

void writeImage(const Image& image, const std::filesystem::path& file, const std::array<float, 4>& background,
                PngEncoding encoding) {
    if (image.width <= 0 || image.height <= 0) throw ImageError(file.string() + ": image has no pixels");
    const std::string ext = lowerExtension(file);
    if (ext == ".exr") {
        OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::FLOAT);
        spec.alpha_channel = 3;
        writeWithOiio(file, spec, OIIO::TypeDesc::FLOAT, image.rgba.data());
        return;
    }
    if (ext != ".png") throw ImageError(file.string() + ": unsupported image extension '" + ext + "' (use .png or .exr)");

    OIIO::ImageSpec spec;
    const std::vector<std::uint8_t> bytes = pngPixels(image, background, encoding, spec);
    writeWithOiio(file, spec, OIIO::TypeDesc::UINT8, bytes.data());
}

std::vector<unsigned char> encodePng(const Image& image, const std::array<float, 4>& background, PngEncoding encoding) {
    if (image.width <= 0 || image.height <= 0) throw ImageError("PNG in memory: image has no pixels");
    OIIO::ImageSpec spec;
    const std::vector<std::uint8_t> bytes = pngPixels(image, background, encoding, spec);
    std::vector<unsigned char> png;
    OIIO::Filesystem::IOVecOutput proxy(png);
    auto out = OIIO::ImageOutput::create("frame.png");
    if (!out || !out->supports("ioproxy") || !out->set_ioproxy(&proxy))
        throw ImageError("PNG in memory: OpenImageIO cannot write PNG to memory");
    // A frame sent once is not worth zlib's default effort: level 1 encodes a 512x512 frame in a
    // fraction of the time for a somewhat larger file (lossless either way).
    spec.attribute("png:compressionLevel", 1);
    if (!out->open("frame.png", spec) || !out->write_image(OIIO::TypeDesc::UINT8, bytes.data()) || !out->close())
        throw ImageError("PNG in memory: " + out->geterror());
    return png;
}

Image readImage(const std::filesystem::path& file) {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) throw ImageError(file.string() + ": cannot read image: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<float> data(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data()))
        throw ImageError(file.string() + ": cannot read image: " + in->geterror());
    Image image(spec.width, spec.height);
    for (std::size_t i = 0; i < static_cast<std::size_t>(spec.width) * spec.height; ++i) {
        float* p = &image.rgba[4 * i];
        for (int ch = 0; ch < 4; ++ch)
            p[ch] = ch < spec.nchannels ? data[i * spec.nchannels + ch] : (ch == 3 ? 1.0f : 0.0f);
    }
    return image;
}

}  // namespace ertvr
