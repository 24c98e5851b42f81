#include "pixel_encoding.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>

namespace ertvr::proto {

std::uint16_t floatToHalf(float value) {
    const std::uint32_t f = std::bit_cast<std::uint32_t>(value);
    const std::uint16_t sign = static_cast<std::uint16_t>((f >> 16) & 0x8000u);
    const std::uint32_t magnitude = f & 0x7fffffffu;
    if (magnitude >= 0x7f800000u)  // Inf stays Inf, NaN stays a (quiet) NaN
        return static_cast<std::uint16_t>(sign | 0x7c00u | (magnitude > 0x7f800000u ? 0x0200u : 0u));
    if (magnitude >= 0x477ff000u) return static_cast<std::uint16_t>(sign | 0x7c00u);  // rounds past 65504
    if (magnitude < 0x38800000u) {
        // Below the smallest normal half (2^-14): a subnormal half, or zero. Shift the mantissa with
        // its implicit bit into place and round to nearest even.
        if (magnitude < 0x33000000u) return sign;  // below half the smallest subnormal (2^-25)
        const std::uint32_t exponent = magnitude >> 23, mantissa = (magnitude & 0x7fffffu) | 0x800000u;
        const std::uint32_t shift = 126 - exponent;  // 14..24
        std::uint32_t half = mantissa >> shift;
        const std::uint32_t rest = mantissa & ((1u << shift) - 1), midpoint = 1u << (shift - 1);
        if (rest > midpoint || (rest == midpoint && (half & 1u))) ++half;
        return static_cast<std::uint16_t>(sign | half);
    }
    // Normal: rebias the exponent (127 -> 15) and round the 23-bit mantissa to 10 bits, nearest even;
    // a carry out of the mantissa correctly bumps the exponent.
    std::uint32_t half = (magnitude - 0x38000000u) >> 13;
    const std::uint32_t rest = magnitude & 0x1fffu;
    if (rest > 0x1000u || (rest == 0x1000u && (half & 1u))) ++half;
    return static_cast<std::uint16_t>(sign | half);
}

float halfToFloat(std::uint16_t bits) {
    const std::uint32_t sign = static_cast<std::uint32_t>(bits & 0x8000u) << 16;
    const std::uint32_t exponent = (bits >> 10) & 0x1fu, mantissa = bits & 0x3ffu;
    if (exponent == 0) {
        const float subnormal = std::ldexp(static_cast<float>(mantissa), -24);
        return sign ? -subnormal : subnormal;
    }
    if (exponent == 31) return std::bit_cast<float>(sign | 0x7f800000u | (mantissa << 13));
    return std::bit_cast<float>(sign | ((exponent + 112) << 23) | (mantissa << 13));
}

std::uint8_t floatToUnorm8(float value) {
    if (!(value > 0.0f)) return 0;  // also NaN
    if (value >= 1.0f) return 255;
    return static_cast<std::uint8_t>(std::lround(value * 255.0f));
}

std::string_view pixelEncodingName(PixelEncoding e) {
    switch (e) {
        case PixelEncoding::Float32: return "float";
        case PixelEncoding::Half: return "half";
        case PixelEncoding::Unorm8: return "8bit";
    }
    return "unknown";
}

PixelEncoding parsePixelEncoding(const std::string& text) {
    for (PixelEncoding e : {PixelEncoding::Float32, PixelEncoding::Half, PixelEncoding::Unorm8})
        if (text == pixelEncodingName(e)) return e;
    throw std::invalid_argument("expected float, half or 8bit, got '" + text + "'");
}

}  // namespace ertvr::proto
