// Encoding and decoding of the wire protocol (README.md has the byte layout).
//
// The fields of every message are listed once, in message_fields.hpp. Writer and Reader walk those
// lists, take each field's wire form from its C++ type and own the byte order and the bounds checks;
// the check() overloads hold the rules that relate fields to each other and run on both sides, so
// encode refuses exactly what decode would refuse.
#include "messages.hpp"

#include "message_fields.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <compare>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <limits>
#include <optional>
#include <type_traits>
#include <utility>

namespace ertvr::proto {

namespace {

constexpr std::size_t kHeaderBytes = 8;
// Scene JSON and paths are tiny; the limit keeps a forged length from reserving a large buffer.
constexpr std::size_t kMaxStringBytes = std::size_t(16) << 20;
// Images never come close; bounding coordinates keeps rect areas and pixel counts far from overflow.
constexpr int kMaxCoordinate = 65536;
constexpr int kRgbaChannels = 4;
constexpr int kTransparencyChannels = 1;

[[noreturn]] void fail(std::string_view type, std::string_view field, const std::string& detail) {
    throw ProtocolError(std::string(type) + ": " + std::string(field) + ": " + detail);
}

std::string hex32(std::uint32_t value) {
    char text[11];
    std::snprintf(text, sizeof text, "0x%08x", static_cast<unsigned>(value));
    return text;
}

// Assembles the integer from its bytes, least significant first, whatever the host's order.
template <typename U>
U loadLittle(const std::uint8_t* bytes) {
    U value = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) value |= static_cast<U>(static_cast<U>(bytes[i]) << (8 * i));
    return value;
}

// The little-endian values of type T stored at `bytes`, as a random-access iterator, so that a vector
// is built from them in one pass. A vector sized first and then copied into was zero-filled first: as
// many bytes again as the copy, and the compositor decodes every subimage's pixels (17 MB a frame on
// hydrogen at 512x512).
template <class T>
class LittleValues {
public:
    using iterator_category = std::random_access_iterator_tag;
    using value_type = T;
    using difference_type = std::ptrdiff_t;
    using pointer = const T*;
    using reference = T;

    explicit LittleValues(const std::uint8_t* bytes) : bytes_(bytes) {}
    T operator*() const {
        if constexpr (std::endian::native == std::endian::little || sizeof(T) == 1) {
            T value;
            std::memcpy(&value, bytes_, sizeof(T));
            return value;
        } else {
            using U = std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint32_t>;
            return std::bit_cast<T>(loadLittle<U>(bytes_));
        }
    }
    T operator[](difference_type i) const { return *(*this + i); }
    LittleValues& operator++() { bytes_ += sizeof(T); return *this; }
    LittleValues operator++(int) { LittleValues old = *this; ++*this; return old; }
    LittleValues& operator--() { bytes_ -= sizeof(T); return *this; }
    LittleValues operator--(int) { LittleValues old = *this; --*this; return old; }
    LittleValues& operator+=(difference_type n) { bytes_ += n * static_cast<difference_type>(sizeof(T)); return *this; }
    LittleValues& operator-=(difference_type n) { return *this += -n; }
    friend LittleValues operator+(LittleValues it, difference_type n) { return it += n; }
    friend LittleValues operator+(difference_type n, LittleValues it) { return it += n; }
    friend LittleValues operator-(LittleValues it, difference_type n) { return it -= n; }
    friend difference_type operator-(const LittleValues& a, const LittleValues& b) {
        return (a.bytes_ - b.bytes_) / static_cast<difference_type>(sizeof(T));
    }
    friend auto operator<=>(const LittleValues& a, const LittleValues& b) = default;

private:
    const std::uint8_t* bytes_;
};

// The n values of type T at `bytes`, stored little-endian.
template <class T>
std::vector<T> littleVector(const std::uint8_t* bytes, std::size_t n) {
    const LittleValues<T> first(bytes);
    return std::vector<T>(first, first + static_cast<std::ptrdiff_t>(n));
}

template <class T>
struct IsVector : std::false_type {};
template <class T>
struct IsVector<std::vector<T>> : std::true_type {};
template <class T>
struct IsArray : std::false_type {};
template <class T, std::size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};

// An enum is one byte on the wire, except a message type (in traffic entries), which is a u16.
template <class E>
using EnumWire = std::conditional_t<std::is_same_v<E, MessageType>, std::uint16_t, std::uint8_t>;

// The fewest bytes a field of type T takes: what a vector's count must leave room for per element.
class MinBytes {
public:
    template <class T>
    void operator()(std::string_view, const T& value) {
        if constexpr (std::is_enum_v<T>) bytes += sizeof(EnumWire<T>);
        else if constexpr (std::is_arithmetic_v<T>) bytes += sizeof(T);  // bool is one byte
        else if constexpr (std::is_same_v<T, std::optional<double>>) bytes += 1 + sizeof(double);
        else if constexpr (std::is_same_v<T, PixelRect>) bytes += 4 * sizeof(std::int32_t);
        else if constexpr (std::is_same_v<T, Vec3>) bytes += 3 * sizeof(double);
        else if constexpr (std::is_same_v<T, VoxelRegion::Values>) bytes += 1 + sizeof(std::uint32_t);
        else if constexpr (std::is_same_v<T, std::string> || IsVector<T>::value) bytes += sizeof(std::uint32_t);
        else if constexpr (IsArray<T>::value) for (const auto& e : value) (*this)("", e);
        else fields(*this, value);
    }
    void encoded(std::string_view, const std::vector<float>&, PixelEncoding) { bytes += sizeof(std::uint32_t); }

    std::size_t bytes = 0;
};

template <class T>
std::size_t minWireBytes() {
    static const std::size_t bytes = [] {
        MinBytes sizer;
        sizer("", T{});
        return sizer.bytes;
    }();
    return bytes;
}

// Appends the fields of one message, little-endian.
class Writer {
public:
    explicit Writer(MessageType type) : type_(typeName(type)) {
        u32(kMagic);
        u16(kVersion);
        u16(static_cast<std::uint16_t>(type));
    }

    template <class T>
    void operator()(std::string_view field, const T& value) {
        if constexpr (std::is_same_v<T, bool>) {
            out_.push_back(value ? 1 : 0);
        } else if constexpr (std::is_enum_v<T>) {
            little(static_cast<EnumWire<T>>(value));
        } else if constexpr (std::is_same_v<T, float>) {
            little(std::bit_cast<std::uint32_t>(value));
        } else if constexpr (std::is_same_v<T, double>) {
            little(std::bit_cast<std::uint64_t>(value));
        } else if constexpr (std::is_integral_v<T>) {
            little(static_cast<std::make_unsigned_t<T>>(value));
        } else if constexpr (std::is_same_v<T, std::optional<double>>) {
            (*this)(field, value.has_value());
            (*this)(field, value.value_or(0.0));
        } else if constexpr (std::is_same_v<T, PixelRect>) {
            for (std::int32_t c : {value.x0, value.y0, value.x1, value.y1}) (*this)(field, c);
        } else if constexpr (std::is_same_v<T, Vec3>) {
            for (int i = 0; i < 3; ++i) (*this)(field, value[i]);
        } else if constexpr (std::is_same_v<T, std::string>) {
            str(field, value);
        } else if constexpr (std::is_same_v<T, VoxelRegion::Values>) {
            voxels(field, value);
        } else if constexpr (std::is_same_v<T, std::vector<float>>) {
            floats(field, value);
        } else if constexpr (IsVector<T>::value) {
            count(field, value.size(), minWireBytes<typename T::value_type>());
            for (const auto& element : value) (*this)(field, element);
        } else if constexpr (IsArray<T>::value) {
            for (const auto& element : value) (*this)(field, element);
        } else {
            fields(*this, value);
        }
    }

    // Pixels in a narrower encoding: u32 count, then each value rounded to the encoding.
    void encoded(std::string_view field, const std::vector<float>& values, PixelEncoding encoding) {
        if (encoding == PixelEncoding::Float32) return floats(field, values);
        count(field, values.size(), bytesPerChannel(encoding));
        if (encoding == PixelEncoding::Half)
            for (float value : values) little(floatToHalf(value));
        else
            for (float value : values) out_.push_back(floatToUnorm8(value));
    }

    std::vector<std::uint8_t> take() {
        if (out_.size() > kMaxMessageBytes)
            throw ProtocolError(std::string(type_) + ": message of " + std::to_string(out_.size()) +
                                " bytes exceeds the limit of " + std::to_string(kMaxMessageBytes));
        return std::move(out_);
    }

private:
    void u16(std::uint16_t value) { little(value); }
    void u32(std::uint32_t value) { little(value); }

    void str(std::string_view field, std::string_view text) {
        if (text.size() > kMaxStringBytes)
            fail(type_, field, "string of " + std::to_string(text.size()) + " bytes exceeds the limit of " +
                                   std::to_string(kMaxStringBytes));
        count(field, text.size(), 1);
        out_.insert(out_.end(), text.begin(), text.end());
    }

    // The pixel vectors are the bulk of the traffic: one copy on little-endian hosts.
    void floats(std::string_view field, const std::vector<float>& values) {
        count(field, values.size(), sizeof(float));
        if constexpr (std::endian::native == std::endian::little) {
            const auto* bytes = reinterpret_cast<const std::uint8_t*>(values.data());
            out_.insert(out_.end(), bytes, bytes + values.size() * sizeof(float));
        } else {
            for (float value : values) (*this)(field, value);
        }
    }

    // Voxels: their type (u8, VoxelType), u32 count, then each value little-endian in that type.
    void voxels(std::string_view field, const VoxelRegion::Values& values) {
        out_.push_back(static_cast<std::uint8_t>(values.index()));
        std::visit(
            [&](const auto& v) {
                using T = typename std::decay_t<decltype(v)>::value_type;
                count(field, v.size(), sizeof(T));
                if constexpr (std::endian::native == std::endian::little || sizeof(T) == 1) {
                    const auto* bytes = reinterpret_cast<const std::uint8_t*>(v.data());
                    out_.insert(out_.end(), bytes, bytes + v.size() * sizeof(T));
                } else {
                    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint32_t>;
                    for (const T value : v) little(std::bit_cast<U>(value));
                }
            },
            values);
    }

    // Refuses a vector that cannot be counted in a u32 or would push the message past the limit,
    // before its elements are copied.
    void count(std::string_view field, std::size_t n, std::size_t elementBytes) {
        const bool fits = n <= std::numeric_limits<std::uint32_t>::max() &&
                          out_.size() + sizeof(std::uint32_t) + n * elementBytes <= kMaxMessageBytes;
        if (!fits)
            fail(type_, field, std::to_string(n) + " elements make the message exceed the limit of " +
                                   std::to_string(kMaxMessageBytes) + " bytes");
        u32(static_cast<std::uint32_t>(n));
    }

    template <typename U>
    void little(U value) {
        for (std::size_t i = 0; i < sizeof(U); ++i) out_.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
    }

    std::string_view type_;
    std::vector<std::uint8_t> out_;
};

// Reads the fields of one message, little-endian; every read checks that its bytes are there.
class Reader {
public:
    Reader(std::string_view type, const std::uint8_t* data, std::size_t size, std::size_t offset)
        : type_(type), data_(data), size_(size), pos_(offset) {}

    template <class T>
    void operator()(std::string_view field, T& value) {
        if constexpr (std::is_same_v<T, bool>) {
            const std::uint8_t byte = *take(field, 1);
            if (byte > 1) fail(type_, field, "invalid bool byte " + std::to_string(byte));
            value = byte == 1;
        } else if constexpr (std::is_enum_v<T>) {
            value = static_cast<T>(little<EnumWire<T>>(field));  // check() tells a value out of range
        } else if constexpr (std::is_same_v<T, float>) {
            value = std::bit_cast<float>(little<std::uint32_t>(field));
        } else if constexpr (std::is_same_v<T, double>) {
            value = std::bit_cast<double>(little<std::uint64_t>(field));
        } else if constexpr (std::is_integral_v<T>) {
            value = static_cast<T>(little<std::make_unsigned_t<T>>(field));
        } else if constexpr (std::is_same_v<T, std::optional<double>>) {
            bool present = false;
            double number = 0;
            (*this)(field, present);
            (*this)(field, number);  // on the wire either way
            value = present ? std::optional<double>(number) : std::nullopt;
        } else if constexpr (std::is_same_v<T, PixelRect>) {
            for (int* c : {&value.x0, &value.y0, &value.x1, &value.y1}) (*this)(field, *c);
        } else if constexpr (std::is_same_v<T, Vec3>) {
            for (int i = 0; i < 3; ++i) (*this)(field, value[i]);
        } else if constexpr (std::is_same_v<T, std::string>) {
            value = str(field);
        } else if constexpr (std::is_same_v<T, VoxelRegion::Values>) {
            value = voxels(field);
        } else if constexpr (std::is_same_v<T, std::vector<float>>) {
            value = floats(field);
        } else if constexpr (IsVector<T>::value) {
            value.resize(count(field, minWireBytes<typename T::value_type>()));
            for (auto& element : value) (*this)(field, element);
        } else if constexpr (IsArray<T>::value) {
            for (auto& element : value) (*this)(field, element);
        } else {
            fields(*this, value);
        }
    }

    // The encoding is read before the pixels and decides their width: it is checked here.
    void encoded(std::string_view field, std::vector<float>& values, PixelEncoding encoding) {
        if (static_cast<std::uint8_t>(encoding) > static_cast<std::uint8_t>(PixelEncoding::Unorm8))
            fail(type_, "encoding",
                 "value " + std::to_string(static_cast<unsigned>(encoding)) + " out of range [0, " +
                     std::to_string(static_cast<unsigned>(PixelEncoding::Unorm8)) + "]");
        if (encoding == PixelEncoding::Float32) {
            values = floats(field);
            return;
        }
        const std::size_t width = bytesPerChannel(encoding);
        const std::size_t n = count(field, width);
        const std::uint8_t* bytes = take(field, n * width);
        values.resize(n);
        for (std::size_t i = 0; i < n; ++i)
            values[i] = encoding == PixelEncoding::Half ? halfToFloat(loadLittle<std::uint16_t>(bytes + 2 * i))
                                                        : unorm8ToFloat(bytes[i]);
    }

    void finish() const {
        if (pos_ != size_)
            throw ProtocolError(std::string(type_) + ": " + std::to_string(size_ - pos_) +
                                " trailing bytes after the last field");
    }

private:
    std::string str(std::string_view field) {
        const std::size_t n = count(field, 1);
        if (n > kMaxStringBytes)
            fail(type_, field, "string of " + std::to_string(n) + " bytes exceeds the limit of " +
                                   std::to_string(kMaxStringBytes));
        const std::uint8_t* bytes = take(field, n);
        return std::string(reinterpret_cast<const char*>(bytes), n);
    }

    // The pixel vectors are the bulk of the traffic: one pass over them, no zero-fill.
    std::vector<float> floats(std::string_view field) {
        const std::size_t n = count(field, sizeof(float));
        return littleVector<float>(take(field, n * sizeof(float)), n);
    }

    VoxelRegion::Values voxels(std::string_view field) {
        const std::uint8_t type = *take(field, 1);
        if (type > static_cast<std::uint8_t>(VoxelType::Float32))
            fail(type_, field, "voxel type " + std::to_string(type) + ", expected 0-3");
        VoxelRegion::Values values;
        withVoxelType(static_cast<VoxelType>(type), [&](auto tag) {
            using T = typename decltype(tag)::type;
            const std::size_t n = count(field, sizeof(T));
            values = littleVector<T>(take(field, n * sizeof(T)), n);
        });
        return values;
    }

    // Rejects a count the remaining bytes could not hold, so a forged count fails here instead of
    // allocating.
    std::size_t count(std::string_view field, std::size_t minElementBytes) {
        const std::uint32_t n = little<std::uint32_t>(field);
        const std::uint64_t needed = std::uint64_t(n) * minElementBytes;
        if (needed > size_ - pos_)
            fail(type_, field, "count " + std::to_string(n) + " needs at least " + std::to_string(needed) +
                                   " bytes, only " + std::to_string(size_ - pos_) + " left");
        return n;
    }

    const std::uint8_t* take(std::string_view field, std::size_t n) {
        if (n > size_ - pos_)
            fail(type_, field, "message ends after " + std::to_string(size_) + " bytes, field at offset " +
                                   std::to_string(pos_) + " needs " + std::to_string(n));
        const std::uint8_t* bytes = data_ + pos_;
        pos_ += n;
        return bytes;
    }

    template <typename U>
    U little(std::string_view field) {
        return loadLittle<U>(take(field, sizeof(U)));
    }

    std::string_view type_;
    const std::uint8_t* data_;
    std::size_t size_;
    std::size_t pos_;
};

// ---- Rules that relate fields to each other, shared by encode and decode.

template <typename E>
void checkEnum(std::string_view type, std::string_view field, E value, E last) {
    const auto raw = static_cast<long long>(value);
    if (raw < 0 || raw > static_cast<long long>(last))
        fail(type, field,
             "value " + std::to_string(raw) + " out of range [0, " + std::to_string(static_cast<long long>(last)) + "]");
}

void checkFinite(std::string_view type, std::string_view field, double value) {
    if (!std::isfinite(value)) fail(type, field, "non-finite value " + std::to_string(value));
}

void checkAtLeastOne(std::string_view type, std::string_view field, std::int64_t value) {
    if (value < 1) fail(type, field, "must be at least 1, got " + std::to_string(value));
}

// Appends instead of starting from a literal, which trips GCC 12's false -Wrestrict (PR 105651).
std::string describe(const PixelRect& r) {
    std::string text = "[";
    text += std::to_string(r.x0) + ", " + std::to_string(r.x1) + ") x [";
    text += std::to_string(r.y0) + ", " + std::to_string(r.y1) + ")";
    return text;
}

void checkRect(std::string_view type, const PixelRect& r) {
    for (int c : {r.x0, r.y0, r.x1, r.y1})
        if (c < 0 || c > kMaxCoordinate)
            fail(type, "rect", describe(r) + " has a coordinate outside [0, " + std::to_string(kMaxCoordinate) + "]");
    if (r.x1 < r.x0 || r.y1 < r.y0) fail(type, "rect", describe(r) + " is inverted");
}

// `values` must hold `expected` floats; `what` says what they are for.
void checkFloatCount(std::string_view type, std::string_view field, const std::vector<float>& values,
                     std::uint64_t expected, const std::string& what) {
    if (values.size() != expected)
        fail(type, field, "expected " + std::to_string(expected) + " floats for " + what + ", got " + std::to_string(values.size()));
}

// Call after checkRect, which makes the area non-negative.
void checkPixelCount(std::string_view type, std::string_view field, const std::vector<float>& values,
                     const PixelRect& r, int channels) {
    checkFloatCount(type, field, values, static_cast<std::uint64_t>(r.area()) * static_cast<std::uint64_t>(channels),
                    "rect " + std::to_string(r.width()) + "x" + std::to_string(r.height()));
}

void checkView(std::string_view type, const ViewSpec& view) {
    checkEnum(type, "view.kind", view.kind, ViewSpec::Kind::LookAt);
    checkFinite(type, "view.azimuthDeg", view.azimuthDeg);
    checkFinite(type, "view.elevationDeg", view.elevationDeg);
    if (view.distance) checkFinite(type, "view.distance", *view.distance);
    for (int i = 0; i < 3; ++i) checkFinite(type, "view.eye", view.eye[i]);
    for (int i = 0; i < 3; ++i) checkFinite(type, "view.center", view.center[i]);
}

// Counts above any u32 saturate, which is enough to tell that no owner vector can match.
template <std::size_t N>
std::uint64_t gridSize(const std::array<std::int32_t, N>& counts) {
    constexpr std::uint64_t kSaturated = std::uint64_t(std::numeric_limits<std::uint32_t>::max()) + 1;
    std::uint64_t product = 1;
    for (std::int32_t c : counts) product = std::min(product * static_cast<std::uint64_t>(c), kSaturated);
    return product;
}

void checkOwners(std::string_view field, const std::vector<std::int32_t>& owners, std::uint64_t expected,
                 std::uint32_t processes) {
    if (owners.size() != expected)
        fail("setup", field,
             "expected " + std::to_string(expected) + " owners, got " + std::to_string(owners.size()));
    for (std::int32_t owner : owners)
        if (owner < 0 || static_cast<std::uint32_t>(owner) >= processes)
            fail("setup", field,
                 "owner " + std::to_string(owner) + " out of range [0, " + std::to_string(processes) + ")");
}

// Setup and restyle: 1 to kMaxCoordinate pixels per side.
void checkImageSize(std::string_view type, std::int32_t width, std::int32_t height) {
    checkAtLeastOne(type, "imageWidth", width);
    checkAtLeastOne(type, "imageHeight", height);
    if (width > kMaxCoordinate || height > kMaxCoordinate)
        fail(type, "imageWidth", "image " + std::to_string(width) + "x" + std::to_string(height) + " exceeds " +
                                     std::to_string(kMaxCoordinate) + " pixels per side");
}

void check(const Setup& s) {
    constexpr std::string_view type = "setup";
    checkEnum(type, "role", s.role, Role::Compositor);
    checkEnum(type, "ert", s.frame.ert, ErtMode::None);
    for (std::int32_t d : s.volumeDims) checkAtLeastOne(type, "volumeDims", d);
    for (double d : s.spacing) {
        checkFinite(type, "spacing", d);
        if (d <= 0) fail(type, "spacing", "must be positive, got " + std::to_string(d));
    }
    checkAtLeastOne(type, "cellSize", s.cellSize);
    for (std::int32_t c : s.blockCounts) checkAtLeastOne(type, "blockCounts", c);
    for (std::int32_t c : s.tileCounts) checkAtLeastOne(type, "tileCounts", c);
    checkImageSize(type, s.imageWidth, s.imageHeight);
    const std::uint32_t peers = s.role == Role::Renderer ? s.renderers : s.compositors;
    if (s.rank >= peers)
        fail(type, "rank", std::to_string(s.rank) + " out of range [0, " + std::to_string(peers) + ")");
    checkEnum(type, "method", s.frame.method, Method::Srclb);
    checkEnum(type, "subimageEncoding", s.subimageEncoding, PixelEncoding::Unorm8);
    checkEnum(type, "schedule", s.frame.schedule, Schedule::Ready);
    if (s.marginCells < 0) fail(type, "marginCells", "must be >= 0, got " + std::to_string(s.marginCells));
    if (s.frame.method == Method::Cyclic) {
        checkOwners("blockOwner", s.blockOwner, gridSize(s.blockCounts), s.renderers);
        checkOwners("tileOwner", s.tileOwner, gridSize(s.tileCounts), s.compositors);
        // Renderers send to every compositor; a compositor only binds its own endpoint.
        const bool endpointsOptional = s.role == Role::Compositor && s.compositorEndpoints.empty();
        if (!endpointsOptional && s.compositorEndpoints.size() != s.compositors)
            fail(type, "compositorEndpoints",
                 "expected " + std::to_string(s.compositors) + " endpoints, got " +
                     std::to_string(s.compositorEndpoints.size()));
    } else {
        // SRC and SRCLB: renderers only, which composite among themselves.
        if (s.role != Role::Renderer) fail(type, "role", "SRC and SRCLB have no compositors");
        if (s.compositors != 0 || !s.tileOwner.empty() || !s.blockOwner.empty() || !s.compositorEndpoints.empty())
            fail(type, "method", "SRC and SRCLB take no compositors, tile or block owners");
        if (s.peerEndpoints.size() != s.renderers)
            fail(type, "peerEndpoints",
                 "expected " + std::to_string(s.renderers) + " endpoints, got " + std::to_string(s.peerEndpoints.size()));
    }
    checkAtLeastOne(type, "threads", s.threads);
}

// A box of cells: 0 <= lo <= hi on every axis (lo = hi: empty).
void checkCellBox(std::string_view type, std::string_view field, const CellBox& box) {
    for (int a = 0; a < 3; ++a)
        if (box.lo[a] < 0 || box.hi[a] < box.lo[a])
            fail(type, field, "expected 0 <= lo <= hi on every axis, got [" + std::to_string(box.lo[a]) + ", " +
                                  std::to_string(box.hi[a]) + ")");
}

void check(const Ready& m) {
    checkEnum("ready", "role", m.role, Role::Compositor);
    for (const OccupiedBlock& o : m.occupied) checkCellBox("ready", "occupied", o.cells);
}

void check(const FrameStart& m) { checkView("frame_start", m.view); }

// The pixels of pieces laid one after another: channels floats per pixel of every piece's rect.
template <class Piece>
void checkPiecesPixelCount(std::string_view type, std::string_view field, const std::vector<float>& values,
                           const std::vector<Piece>& pieces, int channels) {
    std::uint64_t expected = 0;
    for (const Piece& piece : pieces) expected += static_cast<std::uint64_t>(piece.rect.area()) * static_cast<std::uint64_t>(channels);
    checkFloatCount(type, field, values, expected, "the " + std::to_string(pieces.size()) + " pieces' rects");
}

template <class Piece>
void checkPieces(std::string_view type, const std::vector<Piece>& pieces) {
    if (pieces.empty()) fail(type, "pieces", "no piece");
    for (const Piece& piece : pieces) checkRect(type, piece.rect);
}

void check(const TransparencyRequest& m) { checkPieces("transparency_request", m.pieces); }

void check(const TransparencyReply& m) {
    checkPieces("transparency_reply", m.pieces);
    checkPiecesPixelCount("transparency_reply", "transparency", m.transparency, m.pieces, kTransparencyChannels);
}

void check(const Subimage& m) {
    checkPieces("subimage", m.pieces);
    checkEnum("subimage", "encoding", m.encoding, PixelEncoding::Unorm8);
    if (m.culled)
        for (const TilePiece& piece : m.pieces)
            if (!piece.rect.isEmpty()) fail("subimage", "rect", describe(piece.rect) + " in a culled subimage, which has no pixels");
    checkPiecesPixelCount("subimage", "pixels", m.pixels, m.pieces, kRgbaChannels);
}

void check(const TileResult& m) {
    checkRect("tile_result", m.rect);
    checkPixelCount("tile_result", "pixels", m.pixels, m.rect, kRgbaChannels);
}

void check(const TileBatch& m) {
    if (m.tiles.empty()) fail("tile_batch", "tiles", "no tile");
    for (const TileBatch::Tile& t : m.tiles) {
        checkRect("tile_batch", t.rect);
        checkPixelCount("tile_batch", "pixels", t.pixels, t.rect, kRgbaChannels);
    }
}

// Statistics, free text and the bare shutdown have no rules beyond their field types.
void checkTraffic(std::string_view type, const std::vector<TrafficEntry>& traffic) {
    for (const TrafficEntry& e : traffic)
        if (static_cast<std::uint16_t>(e.type) < static_cast<std::uint16_t>(MessageType::Setup) ||
            static_cast<std::uint16_t>(e.type) > static_cast<std::uint16_t>(MessageType::TileBatch))
            fail(type, "traffic", "unknown message type " + std::to_string(static_cast<std::uint16_t>(e.type)));
}
void check(const RendererFinish& m) {
    checkTraffic("renderer_finish", m.traffic);
    checkFinite("renderer_finish", "cpuMs", m.cpuMs);
    checkFinite("renderer_finish", "idleMs", m.idleMs);
}
void check(const CompositorFinish& m) {
    checkTraffic("compositor_finish", m.traffic);
    checkFinite("compositor_finish", "cpuMs", m.cpuMs);
    checkFinite("compositor_finish", "stalenessServedSum", m.stalenessServedSum);
    checkFinite("compositor_finish", "stalenessExactSum", m.stalenessExactSum);
}
void check(const Error&) {}
void check(const Shutdown&) {}
void check(const Heartbeat&) {}
void check(const Release&) {}
void check(const Occupancy& m) {
    for (const CellBox& box : m.cells) checkCellBox("occupancy", "cells", box);
}
void check(const Restyle& m) {
    checkImageSize("restyle", m.imageWidth, m.imageHeight);
}
void check(const SetupProgress& m) {
    if (m.blocksReady > m.blocksTotal)
        fail("setup_progress", "blocksReady",
             "expected at most blocksTotal (" + std::to_string(m.blocksTotal) + "), got " + std::to_string(m.blocksReady));
}
void check(const BlockData& m) {
    if (static_cast<unsigned>(m.sourceType) > static_cast<unsigned>(VoxelType::Float32))
        fail("block_data", "sourceType", "voxel type " + std::to_string(static_cast<unsigned>(m.sourceType)) + ", expected 0-3");
    std::uint64_t voxels = 1;
    for (int a = 0; a < 3; ++a) {
        if (m.lo[a] < 0 || m.hi[a] <= m.lo[a])
            fail("block_data", "box", "expected 0 <= lo < hi on every axis, got [" + std::to_string(m.lo[a]) + ", " +
                                          std::to_string(m.hi[a]) + ")");
        voxels *= static_cast<std::uint64_t>(m.hi[a] - m.lo[a]);
    }
    const std::size_t values = std::visit([](const auto& v) { return v.size(); }, m.values);
    if (values != voxels)
        fail("block_data", "values", "expected " + std::to_string(voxels) + " values for the box, got " + std::to_string(values));
}
void check(const SwapPiece& m) {
    if (m.round < -1) fail("swap_piece", "round", "must be >= -1, got " + std::to_string(m.round));
    checkRect("swap_piece", m.rect);
    checkPixelCount("swap_piece", "pixels", m.pixels, m.rect, kRgbaChannels);
}


// ---- The message types, each from its struct's kType and kName.

template <std::size_t... I>
constexpr bool typesInVariantOrder(std::index_sequence<I...>) {
    return ((static_cast<std::size_t>(std::variant_alternative_t<I, Message>::kType) == I + 1) && ...);
}
constexpr auto kMessageIndices = std::make_index_sequence<std::variant_size_v<Message>>();
// typeOf maps the variant index to the enum, and the tables below are indexed by it.
static_assert(typesInVariantOrder(kMessageIndices));

template <std::size_t... I>
constexpr std::array<std::string_view, sizeof...(I)> messageNames(std::index_sequence<I...>) {
    return {std::variant_alternative_t<I, Message>::kName...};
}
constexpr auto kMessageNames = messageNames(kMessageIndices);

template <typename T>
Message readAs(Reader& r) {
    T message;
    fields(r, message);
    return message;
}

template <typename T>
Message defaultOf() {
    return T{};
}

template <std::size_t... I>
constexpr std::array<Message (*)(Reader&), sizeof...(I)> messageReaders(std::index_sequence<I...>) {
    return {&readAs<std::variant_alternative_t<I, Message>>...};
}
constexpr auto kMessageReaders = messageReaders(kMessageIndices);

template <std::size_t... I>
constexpr std::array<Message (*)(), sizeof...(I)> messageDefaults(std::index_sequence<I...>) {
    return {&defaultOf<std::variant_alternative_t<I, Message>>...};
}
constexpr auto kMessageDefaults = messageDefaults(kMessageIndices);

// The index of a valid type in the tables above, or none.
std::optional<std::size_t> indexOf(MessageType type) {
    const auto raw = static_cast<std::size_t>(type);
    if (raw < 1 || raw > kMessageNames.size()) return std::nullopt;
    return raw - 1;
}

// Writes each field's name and wire form, as proto/README.md's table lists them.
class FieldDescriber {
public:
    template <class T>
    void operator()(std::string_view field, const T& value) {
        next();
        text += field;
        text += ' ';
        form(value);
    }
    void encoded(std::string_view field, const std::vector<float>&, PixelEncoding) {
        next();
        text += field;
        text += " vec<f32, f16 or u8 by encoding>";
    }

    std::string text;

private:
    void next() {
        if (!text.empty() && text.back() != '{') text += ", ";
    }

    template <class T>
    void form(const T& value) {
        if constexpr (std::is_same_v<T, bool>) text += "bool";
        else if constexpr (std::is_enum_v<T>) text += sizeof(EnumWire<T>) == 1 ? "u8" : "u16";
        else if constexpr (std::is_same_v<T, float>) text += "f32";
        else if constexpr (std::is_same_v<T, double>) text += "f64";
        else if constexpr (std::is_integral_v<T>) text += (std::is_signed_v<T> ? "i" : "u") + std::to_string(8 * sizeof(T));
        else if constexpr (std::is_same_v<T, std::optional<double>>) text += "bool + f64";
        else if constexpr (std::is_same_v<T, PixelRect>) text += "rect";
        else if constexpr (std::is_same_v<T, Vec3>) text += "3 × f64";
        else if constexpr (std::is_same_v<T, std::string>) text += "string";
        else if constexpr (std::is_same_v<T, VoxelRegion::Values>) text += "voxels";
        else if constexpr (IsVector<T>::value) {
            text += "vec<";
            form(typename T::value_type{});
            text += ">";
        } else if constexpr (IsArray<T>::value) {
            text += std::to_string(value.size()) + " × ";
            form(value[0]);
        } else {
            text += "{";
            fields(*this, value);
            text += "}";
        }
    }
};

}  // namespace

std::string describeFields(MessageType type) {
    const auto index = indexOf(type);
    if (!index) return "";
    FieldDescriber describer;
    std::visit([&](const auto& m) { fields(describer, m); }, kMessageDefaults[*index]());
    return describer.text;
}

std::size_t minBodyBytes(MessageType type) {
    const auto index = indexOf(type);
    if (!index) return 0;
    MinBytes sizer;
    std::visit([&](const auto& m) { fields(sizer, m); }, kMessageDefaults[*index]());
    return sizer.bytes;
}

std::vector<std::uint8_t> encode(const Message& message) {
    return std::visit(
        [&](const auto& m) {
            check(m);
            Writer w(typeOf(message));
            fields(w, m);
            return w.take();
        },
        message);
}

Message decode(const std::uint8_t* data, std::size_t size) {
    if (size > kMaxMessageBytes)
        throw ProtocolError("message of " + std::to_string(size) + " bytes exceeds the limit of " +
                            std::to_string(kMaxMessageBytes));
    if (size < kHeaderBytes)
        throw ProtocolError("message of " + std::to_string(size) + " bytes is shorter than the " +
                            std::to_string(kHeaderBytes) + "-byte header");
    const auto magic = loadLittle<std::uint32_t>(data);
    if (magic != kMagic) throw ProtocolError("not an ertvr message (magic " + hex32(magic) + ", expected " + hex32(kMagic) + ")");
    const auto version = loadLittle<std::uint16_t>(data + 4);
    if (version != kVersion)
        throw ProtocolError("protocol version " + std::to_string(version) + ", this build speaks " +
                            std::to_string(kVersion));
    const auto type = static_cast<MessageType>(loadLittle<std::uint16_t>(data + 6));
    const auto index = indexOf(type);
    if (!index) throw ProtocolError("unknown message type " + std::to_string(static_cast<unsigned>(type)));
    Reader reader(kMessageNames[*index], data, size, kHeaderBytes);
    Message message = kMessageReaders[*index](reader);
    reader.finish();
    std::visit([](const auto& m) { check(m); }, message);
    return message;
}

MessageType typeOf(const Message& message) { return static_cast<MessageType>(message.index() + 1); }

std::string_view typeName(MessageType type) {
    const auto index = indexOf(type);
    return index ? kMessageNames[*index] : "unknown";
}

}  // namespace ertvr::proto
