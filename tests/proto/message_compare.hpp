// Messages compared field by field, walked from message_fields.hpp (fields(v, m)), so a field added
// to a message is compared without another list: fieldValues(m) is every field's name and value as
// text, a struct-valued field (a view, the counters) field by field, and differences(a, b) names the
// fields where two messages differ ("" when none).
//
// Floats and doubles compare bit for bit (NaN payloads and -0 count); a subimage's pixels compare as
// the wire holds them in the message's encoding (half or 8-bit rounds), which is what a round trip
// must keep.
#pragma once

#include "message_fields.hpp"
#include "messages.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <ranges>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace ertvr::test {

using FieldValues = std::vector<std::pair<std::string, std::string>>;

namespace detail {

template <class T>
concept HasFields = requires(T& m, void (*v)(std::string_view, int)) { proto::fields(v, m); };

inline std::string hex(std::uint64_t bits, int digits) {
    char text[24];
    std::snprintf(text, sizeof text, "0x%0*llx", digits, static_cast<unsigned long long>(bits));
    return text;
}

// One value as text; a struct as {name=value, ...} (inside a vector or an array).
class ValueText {
public:
    template <class T>
    static std::string of(const T& value) {
        if constexpr (std::is_same_v<T, bool>) return value ? "true" : "false";
        else if constexpr (std::is_enum_v<T>) return std::to_string(static_cast<long long>(value));
        else if constexpr (std::is_same_v<T, float>) return number(value, 9) + "/" + hex(std::bit_cast<std::uint32_t>(value), 8);
        else if constexpr (std::is_same_v<T, double>) return number(value, 17) + "/" + hex(std::bit_cast<std::uint64_t>(value), 16);
        else if constexpr (std::is_integral_v<T>) return std::to_string(value);
        else if constexpr (std::is_same_v<T, std::optional<double>>) return value ? of(*value) : "none";
        else if constexpr (std::is_same_v<T, PixelRect>)
            return "[" + of(value.x0) + ", " + of(value.x1) + ") x [" + of(value.y0) + ", " + of(value.y1) + ")";
        else if constexpr (std::is_same_v<T, Vec3>) return "(" + of(value.x) + ", " + of(value.y) + ", " + of(value.z) + ")";
        else if constexpr (std::is_same_v<T, std::string>) return quoted(value);
        else if constexpr (std::is_same_v<T, VoxelRegion::Values>)
            return "type " + std::to_string(value.index()) + " " + std::visit([](const auto& v) { return of(v); }, value);
        else if constexpr (std::ranges::range<T>) {  // a vector or an array
            std::string text = "[";
            for (const auto& element : value) text += (text.size() > 1 ? ", " : "") + of(element);
            return text + "]";
        } else {
            ValueText walk;
            proto::fields(walk, value);
            return "{" + walk.text + "}";
        }
    }

    template <class T>
    void operator()(std::string_view name, const T& value) {
        text += (text.empty() ? "" : ", ") + std::string(name) + "=" + of(value);
    }
    void encoded(std::string_view name, const std::vector<float>& pixels, proto::PixelEncoding encoding) {
        text += (text.empty() ? "" : ", ") + std::string(name) + "=" + onWire(pixels, encoding);
    }

    // The pixels as the wire holds them: float bits, half bits or 8-bit values.
    static std::string onWire(const std::vector<float>& pixels, proto::PixelEncoding encoding) {
        if (encoding == proto::PixelEncoding::Float32) return of(pixels);
        std::string text = "[";
        for (float p : pixels)
            text += (text.size() > 1 ? ", " : "") +
                    (encoding == proto::PixelEncoding::Half ? hex(proto::floatToHalf(p), 4)
                                                            : std::to_string(proto::floatToUnorm8(p)));
        return text + "]";
    }

    std::string text;

private:
    static std::string number(double value, int digits) {
        char text[40];
        std::snprintf(text, sizeof text, "%.*g", digits, value);
        return text;
    }
    static std::string quoted(const std::string& s) {
        std::string text = "\"";
        for (unsigned char c : s) text += c >= 0x20 && c < 0x7f && c != '"' && c != '\\' ? std::string(1, char(c)) : hex(c, 2);
        return text + "\"";
    }
};

// A message's fields, a struct-valued one (view, counters) by its own fields.
class Collect {
public:
    template <class T>
    void operator()(std::string_view name, const T& value) {
        if constexpr (std::is_class_v<T> && HasFields<T>) proto::fields(*this, value);
        else out.emplace_back(std::string(name), ValueText::of(value));
    }
    void encoded(std::string_view name, const std::vector<float>& pixels, proto::PixelEncoding encoding) {
        out.emplace_back(std::string(name), ValueText::onWire(pixels, encoding));
    }

    FieldValues out;
};

}  // namespace detail

template <class M>
FieldValues fieldValues(const M& message) {
    detail::Collect collect;
    proto::fields(collect, message);
    return collect.out;
}

inline FieldValues fieldValues(const proto::Message& message) {
    return std::visit([](const auto& m) { return fieldValues(m); }, message);
}

// "" when a and b are the same message field for field; otherwise the fields that differ, with both
// values, one a line.
inline std::string differences(const FieldValues& a, const FieldValues& b) {
    std::string text;
    for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
        const std::string name = i < a.size() ? a[i].first : b[i].first;
        const std::string left = i < a.size() ? a[i].second : "(missing)";
        const std::string right = i < b.size() ? b[i].second : "(missing)";
        if (left != right || (i < a.size() && i < b.size() && a[i].first != b[i].first))
            text += name + ": " + left + " vs " + right + "\n";
    }
    return text;
}

inline std::string differences(const proto::Message& a, const proto::Message& b) {
    if (a.index() != b.index())
        return "type: " + std::string(proto::typeName(proto::typeOf(a))) + " vs " +
               std::string(proto::typeName(proto::typeOf(b))) + "\n";
    return differences(fieldValues(a), fieldValues(b));
}

}  // namespace ertvr::test
