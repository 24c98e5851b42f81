// How subimage pixels travel: the precision of each channel on the wire. The compositor works in
// float either way; a narrower encoding trades accuracy of the final image for bytes sent (the
// accuracy command measures both).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace ertvr::proto {

enum class PixelEncoding : std::uint8_t {
    Float32 = 0,  // 4 bytes per channel, exact
    Half = 1,     // IEEE 754 binary16, 2 bytes, round to nearest even: relative error <= 2^-11
    Unorm8 = 2    // round(v * 255) of v clamped to [0, 1], 1 byte: absolute error <= 1/510
};

constexpr std::size_t bytesPerChannel(PixelEncoding e) {
    return e == PixelEncoding::Float32 ? 4 : e == PixelEncoding::Half ? 2 : 1;
}

std::uint16_t floatToHalf(float value);
float halfToFloat(std::uint16_t bits);
std::uint8_t floatToUnorm8(float value);  // NaN maps to 0
inline float unorm8ToFloat(std::uint8_t v) { return static_cast<float>(v) * (1.0f / 255.0f); }

// "float", "half", "8bit"; parsePixelEncoding throws std::invalid_argument for anything else.
std::string_view pixelEncodingName(PixelEncoding e);
PixelEncoding parsePixelEncoding(const std::string& text);

}  // namespace ertvr::proto
