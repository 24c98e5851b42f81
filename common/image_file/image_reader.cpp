#include "image_reader.hpp"

#include <OpenImageIO/imageio.h>

#include <vector>

namespace ertvr {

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
