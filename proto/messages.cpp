// Encoding and decoding of the wire protocol (README.md has the byte layout).
//
// Writer and Reader put every field in one line and own the byte order and the bounds checks; the
// check() overloads hold the rules that relate fields to each other and run on both sides, so
// encode refuses exactly what decode would refuse.
#include "messages.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

namespace ertvr::proto {

namespace {

constexpr std::size_t kHeaderBytes = 8;
// Scene JSON and paths are tiny; the limit keeps a forged length from reserving a large buffer.
constexpr std::size_t kMaxStringBytes = std::size_t(16) << 20;
constexpr std::size_t kTrafficEntryBytes = sizeof(std::uint16_t) + 2 * sizeof(std::uint64_t);
constexpr std::size_t kCellBoxBytes = 6 * sizeof(std::int32_t);
constexpr std::size_t kOccupiedBlockBytes = sizeof(std::uint32_t) + kCellBoxBytes;
// A batched tile's id, rect and pixel count, before its pixels.
constexpr std::size_t kBatchTileBytes = sizeof(std::uint32_t) + 4 * sizeof(std::int32_t) + sizeof(std::uint32_t);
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

// Appends the fields of one message, little-endian.
class Writer {
public:
    explicit Writer(MessageType type) : type_(typeName(type)) {
        u32(kMagic);
        u16(kVersion);
        u16(static_cast<std::uint16_t>(type));
    }

    void u8(std::uint8_t value) { out_.push_back(value); }
    void u16(std::uint16_t value) { little(value); }
    void u32(std::uint32_t value) { little(value); }
    void u64(std::uint64_t value) { little(value); }
    void i32(std::int32_t value) { little(static_cast<std::uint32_t>(value)); }
    void f32(float value) { little(std::bit_cast<std::uint32_t>(value)); }
    void f64(double value) { little(std::bit_cast<std::uint64_t>(value)); }
    void boolean(bool value) { u8(value ? 1 : 0); }

    void rect(const PixelRect& r) {
        i32(r.x0);
        i32(r.y0);
        i32(r.x1);
        i32(r.y1);
    }

    void str(std::string_view field, std::string_view text) {
        if (text.size() > kMaxStringBytes)
            fail(type_, field, "string of " + std::to_string(text.size()) + " bytes exceeds the limit of " +
                                   std::to_string(kMaxStringBytes));
        count(field, text.size(), 1);
        out_.insert(out_.end(), text.begin(), text.end());
    }

    void strs(std::string_view field, const std::vector<std::string>& texts) {
        count(field, texts.size(), sizeof(std::uint32_t));
        for (const std::string& text : texts) str(field, text);
    }

    void i32s(std::string_view field, const std::vector<std::int32_t>& values) {
        count(field, values.size(), sizeof(std::int32_t));
        for (std::int32_t value : values) i32(value);
    }

    void cellBox(const CellBox& box) {
        for (int v : box.lo) i32(v);
        for (int v : box.hi) i32(v);
    }

    void cellBoxes(std::string_view field, const std::vector<CellBox>& boxes) {
        count(field, boxes.size(), kCellBoxBytes);
        for (const CellBox& box : boxes) cellBox(box);
    }

    void occupiedBlocks(std::string_view field, const std::vector<OccupiedBlock>& blocks) {
        count(field, blocks.size(), kOccupiedBlockBytes);
        for (const OccupiedBlock& o : blocks) {
            u32(o.block);
            cellBox(o.cells);
        }
    }

    void batchTiles(std::string_view field, const std::vector<TileBatch::Tile>& tiles) {
        count(field, tiles.size(), kBatchTileBytes);
        for (const TileBatch::Tile& t : tiles) {
            u32(t.tileId);
            rect(t.rect);
            floats(field, t.pixels);
        }
    }

    void traffic(std::string_view field, const std::vector<TrafficEntry>& entries) {
        count(field, entries.size(), kTrafficEntryBytes);
        for (const TrafficEntry& e : entries) {
            u16(static_cast<std::uint16_t>(e.type));
            u64(e.messages);
            u64(e.bytes);
        }
    }

    // The pixel vectors are the bulk of the traffic: one copy on little-endian hosts.
    void floats(std::string_view field, const std::vector<float>& values) {
        count(field, values.size(), sizeof(float));
        if constexpr (std::endian::native == std::endian::little) {
            const auto* bytes = reinterpret_cast<const std::uint8_t*>(values.data());
            out_.insert(out_.end(), bytes, bytes + values.size() * sizeof(float));
        } else {
            for (float value : values) f32(value);
        }
    }

    // Voxels: their type (u8, VoxelType), u32 count, then each value little-endian in that type.
    void voxels(std::string_view field, const VoxelRegion::Values& values) {
        u8(static_cast<std::uint8_t>(values.index()));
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

    // Pixels in a narrower encoding: u32 count, then each value rounded to the encoding.
    void encodedFloats(std::string_view field, const std::vector<float>& values, PixelEncoding encoding) {
        if (encoding == PixelEncoding::Float32) return floats(field, values);
        count(field, values.size(), bytesPerChannel(encoding));
        if (encoding == PixelEncoding::Half)
            for (float value : values) u16(floatToHalf(value));
        else
            for (float value : values) u8(floatToUnorm8(value));
    }

    std::vector<std::uint8_t> take() {
        if (out_.size() > kMaxMessageBytes)
            throw ProtocolError(std::string(type_) + ": message of " + std::to_string(out_.size()) +
                                " bytes exceeds the limit of " + std::to_string(kMaxMessageBytes));
        return std::move(out_);
    }

private:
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

    std::uint8_t u8(std::string_view field) { return *take(field, 1); }
    std::uint16_t u16(std::string_view field) { return little<std::uint16_t>(field); }
    std::uint32_t u32(std::string_view field) { return little<std::uint32_t>(field); }
    std::uint64_t u64(std::string_view field) { return little<std::uint64_t>(field); }
    std::int32_t i32(std::string_view field) { return static_cast<std::int32_t>(u32(field)); }
    double f64(std::string_view field) { return std::bit_cast<double>(u64(field)); }

    bool boolean(std::string_view field) {
        const std::uint8_t value = u8(field);
        if (value > 1) fail(type_, field, "invalid bool byte " + std::to_string(value));
        return value == 1;
    }

    PixelRect rect(std::string_view field) {
        PixelRect r;
        r.x0 = i32(field);
        r.y0 = i32(field);
        r.x1 = i32(field);
        r.y1 = i32(field);
        return r;
    }

    std::string str(std::string_view field) {
        const std::size_t n = count(field, 1);
        if (n > kMaxStringBytes)
            fail(type_, field, "string of " + std::to_string(n) + " bytes exceeds the limit of " +
                                   std::to_string(kMaxStringBytes));
        const std::uint8_t* bytes = take(field, n);
        return std::string(reinterpret_cast<const char*>(bytes), n);
    }

    std::vector<std::string> strs(std::string_view field) {
        const std::size_t n = count(field, sizeof(std::uint32_t));
        std::vector<std::string> texts;
        texts.reserve(n);
        for (std::size_t i = 0; i < n; ++i) texts.push_back(str(field));
        return texts;
    }

    std::vector<std::int32_t> i32s(std::string_view field) {
        std::vector<std::int32_t> values(count(field, sizeof(std::int32_t)));
        for (std::int32_t& value : values) value = i32(field);
        return values;
    }

    CellBox cellBox(std::string_view field) {
        CellBox box;
        for (int& v : box.lo) v = i32(field);
        for (int& v : box.hi) v = i32(field);
        return box;
    }

    std::vector<CellBox> cellBoxes(std::string_view field) {
        std::vector<CellBox> boxes(count(field, kCellBoxBytes));
        for (CellBox& box : boxes) box = cellBox(field);
        return boxes;
    }

    std::vector<OccupiedBlock> occupiedBlocks(std::string_view field) {
        std::vector<OccupiedBlock> blocks(count(field, kOccupiedBlockBytes));
        for (OccupiedBlock& o : blocks) {
            o.block = u32(field);
            o.cells = cellBox(field);
        }
        return blocks;
    }

    std::vector<TileBatch::Tile> batchTiles(std::string_view field) {
        std::vector<TileBatch::Tile> tiles(count(field, kBatchTileBytes));
        for (TileBatch::Tile& t : tiles) {
            t.tileId = u32(field);
            t.rect = rect(field);
            t.pixels = floats(field);
        }
        return tiles;
    }

    std::vector<TrafficEntry> traffic(std::string_view field) {
        std::vector<TrafficEntry> entries(count(field, kTrafficEntryBytes));
        for (TrafficEntry& e : entries) {
            e.type = static_cast<MessageType>(u16(field));
            e.messages = u64(field);
            e.bytes = u64(field);
        }
        return entries;
    }

    // The pixel vectors are the bulk of the traffic: one copy on little-endian hosts.
    std::vector<float> floats(std::string_view field) {
        const std::size_t n = count(field, sizeof(float));
        const std::uint8_t* bytes = take(field, n * sizeof(float));
        std::vector<float> values(n);
        if constexpr (std::endian::native == std::endian::little) {
            if (n > 0) std::memcpy(values.data(), bytes, n * sizeof(float));
        } else {
            for (std::size_t i = 0; i < n; ++i)
                values[i] = std::bit_cast<float>(loadLittle<std::uint32_t>(bytes + i * sizeof(float)));
        }
        return values;
    }

    VoxelRegion::Values voxels(std::string_view field) {
        const std::uint8_t type = u8(field);
        if (type > static_cast<std::uint8_t>(VoxelType::Float32))
            fail(type_, field, "voxel type " + std::to_string(type) + ", expected 0-3");
        VoxelRegion::Values values;
        withVoxelType(static_cast<VoxelType>(type), [&](auto tag) {
            using T = typename decltype(tag)::type;
            const std::size_t n = count(field, sizeof(T));
            const std::uint8_t* bytes = take(field, n * sizeof(T));
            std::vector<T> v(n);
            if constexpr (std::endian::native == std::endian::little || sizeof(T) == 1) {
                if (n > 0) std::memcpy(v.data(), bytes, n * sizeof(T));
            } else {
                using U = std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint32_t>;
                for (std::size_t i = 0; i < n; ++i) v[i] = std::bit_cast<T>(loadLittle<U>(bytes + i * sizeof(T)));
            }
            values = std::move(v);
        });
        return values;
    }

    std::vector<float> encodedFloats(std::string_view field, PixelEncoding encoding) {
        if (encoding == PixelEncoding::Float32) return floats(field);
        const std::size_t width = bytesPerChannel(encoding);
        const std::size_t n = count(field, width);
        const std::uint8_t* bytes = take(field, n * width);
        std::vector<float> values(n);
        for (std::size_t i = 0; i < n; ++i)
            values[i] = encoding == PixelEncoding::Half ? halfToFloat(loadLittle<std::uint16_t>(bytes + 2 * i))
                                                        : unorm8ToFloat(bytes[i]);
        return values;
    }

    void finish() const {
        if (pos_ != size_)
            throw ProtocolError(std::string(type_) + ": " + std::to_string(size_ - pos_) +
                                " trailing bytes after the last field");
    }

private:
    // Rejects a count the remaining bytes could not hold, so a forged count fails here instead of
    // allocating.
    std::size_t count(std::string_view field, std::size_t minElementBytes) {
        const std::uint32_t n = u32(field);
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

// Call after checkRect, which makes the area non-negative.
void checkPixelCount(std::string_view type, std::string_view field, const std::vector<float>& values,
                     const PixelRect& r, int channels) {
    const auto expected = static_cast<std::uint64_t>(r.area()) * static_cast<std::uint64_t>(channels);
    if (values.size() != expected)
        fail(type, field,
             "expected " + std::to_string(expected) + " floats for rect " + std::to_string(r.width()) + "x" +
                 std::to_string(r.height()) + ", got " + std::to_string(values.size()));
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
    checkEnum(type, "ert", s.ert, ErtMode::None);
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
    checkEnum(type, "method", s.method, Method::Srclb);
    checkEnum(type, "subimageEncoding", s.subimageEncoding, PixelEncoding::Unorm8);
    checkEnum(type, "schedule", s.schedule, Schedule::Ready);
    if (s.marginCells < 0) fail(type, "marginCells", "must be >= 0, got " + std::to_string(s.marginCells));
    if (s.method == Method::Cyclic) {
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

void check(const TransparencyRequest& m) { checkRect("transparency_request", m.rect); }

void check(const TransparencyReply& m) {
    checkRect("transparency_reply", m.rect);
    checkPixelCount("transparency_reply", "transparency", m.transparency, m.rect, kTransparencyChannels);
}

void check(const Subimage& m) {
    checkRect("subimage", m.rect);
    checkEnum("subimage", "encoding", m.encoding, PixelEncoding::Unorm8);
    checkPixelCount("subimage", "pixels", m.pixels, m.rect, kRgbaChannels);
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

// ---- Field order on the wire: write and read list the same fields in struct order.

void writeView(Writer& w, const ViewSpec& v) {
    w.u8(static_cast<std::uint8_t>(v.kind));
    w.f64(v.azimuthDeg);
    w.f64(v.elevationDeg);
    w.boolean(v.distance.has_value());
    w.f64(v.distance.value_or(0.0));
    for (int i = 0; i < 3; ++i) w.f64(v.eye[i]);
    for (int i = 0; i < 3; ++i) w.f64(v.center[i]);
}

ViewSpec readView(Reader& r) {
    ViewSpec v;
    v.kind = static_cast<ViewSpec::Kind>(r.u8("view.kind"));
    v.azimuthDeg = r.f64("view.azimuthDeg");
    v.elevationDeg = r.f64("view.elevationDeg");
    const bool hasDistance = r.boolean("view.distance");
    const double distance = r.f64("view.distance");  // present on the wire either way
    if (hasDistance) v.distance = distance;
    for (int i = 0; i < 3; ++i) v.eye[i] = r.f64("view.eye");
    for (int i = 0; i < 3; ++i) v.center[i] = r.f64("view.center");
    return v;
}

void writeCounters(Writer& w, const RenderCounters& c) {
    for (std::uint64_t value : {c.samples, c.samplesSkippedEmpty, c.raysCast, c.raysTerminatedEarly,
                                c.pixelsSkippedOpaque, c.gradientEvaluations})
        w.u64(value);
}

RenderCounters readCounters(Reader& r) {
    RenderCounters c;
    for (std::uint64_t* value : {&c.samples, &c.samplesSkippedEmpty, &c.raysCast, &c.raysTerminatedEarly,
                                 &c.pixelsSkippedOpaque, &c.gradientEvaluations})
        *value = r.u64("counters");
    return c;
}

void write(Writer& w, const Setup& s) {
    w.u8(static_cast<std::uint8_t>(s.role));
    w.u32(s.rank);
    w.str("sceneJson", s.sceneJson);
    w.str("sceneDir", s.sceneDir);
    for (std::int32_t d : s.volumeDims) w.i32(d);
    for (double d : s.spacing) w.f64(d);
    w.i32(s.cellSize);
    for (std::int32_t c : s.blockCounts) w.i32(c);
    for (std::int32_t c : s.tileCounts) w.i32(c);
    w.i32(s.imageWidth);
    w.i32(s.imageHeight);
    w.u32(s.renderers);
    w.u32(s.compositors);
    w.i32s("blockOwner", s.blockOwner);
    w.i32s("tileOwner", s.tileOwner);
    w.strs("compositorEndpoints", s.compositorEndpoints);
    w.u8(static_cast<std::uint8_t>(s.ert));
    w.u32(s.threads);
    w.boolean(s.prefetch);
    w.u8(static_cast<std::uint8_t>(s.method));
    w.strs("peerEndpoints", s.peerEndpoints);
    w.i32(s.marginCells);
    w.boolean(s.shipBlocks);
    w.u8(static_cast<std::uint8_t>(s.subimageEncoding));
    w.u8(static_cast<std::uint8_t>(s.schedule));
    w.u32(s.readyWaitMs);
    w.str("session", s.session);
}

void read(Reader& r, Setup& s) {
    s.role = static_cast<Role>(r.u8("role"));
    s.rank = r.u32("rank");
    s.sceneJson = r.str("sceneJson");
    s.sceneDir = r.str("sceneDir");
    for (std::int32_t& d : s.volumeDims) d = r.i32("volumeDims");
    for (double& d : s.spacing) d = r.f64("spacing");
    s.cellSize = r.i32("cellSize");
    for (std::int32_t& c : s.blockCounts) c = r.i32("blockCounts");
    for (std::int32_t& c : s.tileCounts) c = r.i32("tileCounts");
    s.imageWidth = r.i32("imageWidth");
    s.imageHeight = r.i32("imageHeight");
    s.renderers = r.u32("renderers");
    s.compositors = r.u32("compositors");
    s.blockOwner = r.i32s("blockOwner");
    s.tileOwner = r.i32s("tileOwner");
    s.compositorEndpoints = r.strs("compositorEndpoints");
    s.ert = static_cast<ErtMode>(r.u8("ert"));
    s.threads = r.u32("threads");
    s.prefetch = r.boolean("prefetch");
    s.method = static_cast<Method>(r.u8("method"));
    s.peerEndpoints = r.strs("peerEndpoints");
    s.marginCells = r.i32("marginCells");
    s.shipBlocks = r.boolean("shipBlocks");
    s.subimageEncoding = static_cast<PixelEncoding>(r.u8("subimageEncoding"));
    s.schedule = static_cast<Schedule>(r.u8("schedule"));
    s.readyWaitMs = r.u32("readyWaitMs");
    s.session = r.str("session");
}

void write(Writer& w, const Ready& m) {
    w.u8(static_cast<std::uint8_t>(m.role));
    w.u32(m.rank);
    w.u64(m.peakRssBytes);
    w.u32(m.blocksLoaded);
    w.occupiedBlocks("occupied", m.occupied);
}

void read(Reader& r, Ready& m) {
    m.role = static_cast<Role>(r.u8("role"));
    m.rank = r.u32("rank");
    m.peakRssBytes = r.u64("peakRssBytes");
    m.blocksLoaded = r.u32("blocksLoaded");
    m.occupied = r.occupiedBlocks("occupied");
}

void write(Writer& w, const FrameStart& m) {
    w.u32(m.frameId);
    writeView(w, m.view);
    w.i32s("splits", m.splits);
}

void read(Reader& r, FrameStart& m) {
    m.frameId = r.u32("frameId");
    m.view = readView(r);
    m.splits = r.i32s("splits");
}

void write(Writer& w, const BlockData& m) {
    w.u32(m.holding);
    for (std::int32_t v : m.lo) w.i32(v);
    for (std::int32_t v : m.hi) w.i32(v);
    w.u8(static_cast<std::uint8_t>(m.sourceType));
    w.voxels("values", m.values);
}

void read(Reader& r, BlockData& m) {
    m.holding = r.u32("holding");
    for (std::int32_t& v : m.lo) v = r.i32("lo");
    for (std::int32_t& v : m.hi) v = r.i32("hi");
    const std::uint8_t source = r.u8("sourceType");
    if (source > static_cast<std::uint8_t>(VoxelType::Float32))
        fail("block_data", "sourceType", "voxel type " + std::to_string(source) + ", expected 0-3");
    m.sourceType = static_cast<VoxelType>(source);
    m.values = r.voxels("values");
}

void write(Writer& w, const SwapPiece& m) {
    w.u32(m.frameId);
    w.i32(m.round);
    w.rect(m.rect);
    w.floats("pixels", m.pixels);
}

void read(Reader& r, SwapPiece& m) {
    m.frameId = r.u32("frameId");
    m.round = r.i32("round");
    m.rect = r.rect("rect");
    m.pixels = r.floats("pixels");
}

void write(Writer& w, const TransparencyRequest& m) {
    w.u32(m.frameId);
    w.u32(m.blockId);
    w.u32(m.tileId);
    w.rect(m.rect);
    w.boolean(m.holdUntilReady);
}

void read(Reader& r, TransparencyRequest& m) {
    m.frameId = r.u32("frameId");
    m.blockId = r.u32("blockId");
    m.tileId = r.u32("tileId");
    m.rect = r.rect("rect");
    m.holdUntilReady = r.boolean("holdUntilReady");
}

void write(Writer& w, const TransparencyReply& m) {
    w.u32(m.frameId);
    w.u32(m.blockId);
    w.u32(m.tileId);
    w.rect(m.rect);
    w.floats("transparency", m.transparency);
    w.boolean(m.exact);
}

void read(Reader& r, TransparencyReply& m) {
    m.frameId = r.u32("frameId");
    m.blockId = r.u32("blockId");
    m.tileId = r.u32("tileId");
    m.rect = r.rect("rect");
    m.transparency = r.floats("transparency");
    m.exact = r.boolean("exact");
}

void write(Writer& w, const Subimage& m) {
    w.u32(m.frameId);
    w.u32(m.blockId);
    w.u32(m.tileId);
    w.boolean(m.culled);
    w.rect(m.rect);
    w.u8(static_cast<std::uint8_t>(m.encoding));
    w.encodedFloats("pixels", m.pixels, m.encoding);
}

void read(Reader& r, Subimage& m) {
    m.frameId = r.u32("frameId");
    m.blockId = r.u32("blockId");
    m.tileId = r.u32("tileId");
    m.culled = r.boolean("culled");
    m.rect = r.rect("rect");
    m.encoding = static_cast<PixelEncoding>(r.u8("encoding"));
    checkEnum("subimage", "encoding", m.encoding, PixelEncoding::Unorm8);
    m.pixels = r.encodedFloats("pixels", m.encoding);
}

void write(Writer& w, const RendererFinish& m) {
    w.u32(m.frameId);
    w.u32(m.rank);
    writeCounters(w, m.counters);
    w.f64(m.renderMs);
    w.u32(m.blocksRendered);
    w.u32(m.blocksCulled);
    w.u64(m.transparencyRequests);
    w.u64(m.messagesSent);
    w.u64(m.bytesSent);
    w.u64(m.peakRssBytes);
    w.traffic("traffic", m.traffic);
    w.f64(m.cpuMs);
    w.u32(m.blocksExact);
    w.u32(m.blocksStale);
    w.f64(m.idleMs);
}

void read(Reader& r, RendererFinish& m) {
    m.frameId = r.u32("frameId");
    m.rank = r.u32("rank");
    m.counters = readCounters(r);
    m.renderMs = r.f64("renderMs");
    m.blocksRendered = r.u32("blocksRendered");
    m.blocksCulled = r.u32("blocksCulled");
    m.transparencyRequests = r.u64("transparencyRequests");
    m.messagesSent = r.u64("messagesSent");
    m.bytesSent = r.u64("bytesSent");
    m.peakRssBytes = r.u64("peakRssBytes");
    m.traffic = r.traffic("traffic");
    m.cpuMs = r.f64("cpuMs");
    m.blocksExact = r.u32("blocksExact");
    m.blocksStale = r.u32("blocksStale");
    m.idleMs = r.f64("idleMs");
}

void write(Writer& w, const TileResult& m) {
    w.u32(m.frameId);
    w.u32(m.tileId);
    w.rect(m.rect);
    w.floats("pixels", m.pixels);
}

void read(Reader& r, TileResult& m) {
    m.frameId = r.u32("frameId");
    m.tileId = r.u32("tileId");
    m.rect = r.rect("rect");
    m.pixels = r.floats("pixels");
}

void write(Writer& w, const TileBatch& m) {
    w.u32(m.frameId);
    w.batchTiles("tiles", m.tiles);
}

void read(Reader& r, TileBatch& m) {
    m.frameId = r.u32("frameId");
    m.tiles = r.batchTiles("tiles");
}

void write(Writer& w, const CompositorFinish& m) {
    w.u32(m.frameId);
    w.u32(m.rank);
    w.u64(m.subimagesComposited);
    w.u64(m.subimagesBufferedEarly);
    w.u64(m.transparencyRequestsServed);
    w.u64(m.messagesReceived);
    w.u64(m.bytesReceived);
    w.u64(m.peakRssBytes);
    w.traffic("traffic", m.traffic);
    w.f64(m.cpuMs);
    w.f64(m.stalenessServedSum);
    w.f64(m.stalenessExactSum);
    w.u64(m.stalenessCount);
    w.u64(m.requestsHeld);
}

void read(Reader& r, CompositorFinish& m) {
    m.frameId = r.u32("frameId");
    m.rank = r.u32("rank");
    m.subimagesComposited = r.u64("subimagesComposited");
    m.subimagesBufferedEarly = r.u64("subimagesBufferedEarly");
    m.transparencyRequestsServed = r.u64("transparencyRequestsServed");
    m.messagesReceived = r.u64("messagesReceived");
    m.bytesReceived = r.u64("bytesReceived");
    m.peakRssBytes = r.u64("peakRssBytes");
    m.traffic = r.traffic("traffic");
    m.cpuMs = r.f64("cpuMs");
    m.stalenessServedSum = r.f64("stalenessServedSum");
    m.stalenessExactSum = r.f64("stalenessExactSum");
    m.stalenessCount = r.u64("stalenessCount");
    m.requestsHeld = r.u64("requestsHeld");
}

void write(Writer& w, const Error& m) {
    w.u32(m.code);
    w.str("text", m.text);
}

void read(Reader& r, Error& m) {
    m.code = r.u32("code");
    m.text = r.str("text");
}

void write(Writer&, const Shutdown&) {}
void read(Reader&, Shutdown&) {}
void write(Writer& w, const Heartbeat& m) { w.str("session", m.session); }
void read(Reader& r, Heartbeat& m) { m.session = r.str("session"); }
void write(Writer& w, const Release& m) { w.str("session", m.session); }
void read(Reader& r, Release& m) { m.session = r.str("session"); }
void write(Writer& w, const Occupancy& m) { w.cellBoxes("cells", m.cells); }
void read(Reader& r, Occupancy& m) { m.cells = r.cellBoxes("cells"); }
void write(Writer& w, const Restyle& m) {
    w.str("sceneJson", m.sceneJson);
    w.i32(m.imageWidth);
    w.i32(m.imageHeight);
}
void read(Reader& r, Restyle& m) {
    m.sceneJson = r.str("sceneJson");
    m.imageWidth = r.i32("imageWidth");
    m.imageHeight = r.i32("imageHeight");
}
void write(Writer& w, const SetupProgress& m) {
    w.u32(m.rank);
    w.u32(m.blocksReady);
    w.u32(m.blocksTotal);
}
void read(Reader& r, SetupProgress& m) {
    m.rank = r.u32("rank");
    m.blocksReady = r.u32("blocksReady");
    m.blocksTotal = r.u32("blocksTotal");
}

template <typename T>
Message readAs(Reader& r) {
    T message;
    read(r, message);
    return message;
}

Message readBody(MessageType type, Reader& r) {
    switch (type) {
        case MessageType::Setup: return readAs<Setup>(r);
        case MessageType::Ready: return readAs<Ready>(r);
        case MessageType::FrameStart: return readAs<FrameStart>(r);
        case MessageType::TransparencyRequest: return readAs<TransparencyRequest>(r);
        case MessageType::TransparencyReply: return readAs<TransparencyReply>(r);
        case MessageType::Subimage: return readAs<Subimage>(r);
        case MessageType::RendererFinish: return readAs<RendererFinish>(r);
        case MessageType::TileResult: return readAs<TileResult>(r);
        case MessageType::CompositorFinish: return readAs<CompositorFinish>(r);
        case MessageType::Error: return readAs<Error>(r);
        case MessageType::Shutdown: return readAs<Shutdown>(r);
        case MessageType::SwapPiece: return readAs<SwapPiece>(r);
        case MessageType::BlockData: return readAs<BlockData>(r);
        case MessageType::Heartbeat: return readAs<Heartbeat>(r);
        case MessageType::Release: return readAs<Release>(r);
        case MessageType::Occupancy: return readAs<Occupancy>(r);
        case MessageType::Restyle: return readAs<Restyle>(r);
        case MessageType::SetupProgress: return readAs<SetupProgress>(r);
        case MessageType::TileBatch: return readAs<TileBatch>(r);
    }
    throw ProtocolError("unknown message type " + std::to_string(static_cast<unsigned>(type)));
}

// typeOf maps the variant index to the enum; these keep the two lists in the same order.
template <MessageType type, typename T>
constexpr bool kAt = std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(type) - 1, Message>, T>;
static_assert(std::variant_size_v<Message> == static_cast<std::size_t>(MessageType::TileBatch));
static_assert(kAt<MessageType::Setup, Setup> && kAt<MessageType::Ready, Ready> &&
              kAt<MessageType::FrameStart, FrameStart> && kAt<MessageType::TransparencyRequest, TransparencyRequest> &&
              kAt<MessageType::TransparencyReply, TransparencyReply> && kAt<MessageType::Subimage, Subimage> &&
              kAt<MessageType::RendererFinish, RendererFinish> && kAt<MessageType::TileResult, TileResult> &&
              kAt<MessageType::CompositorFinish, CompositorFinish> && kAt<MessageType::Error, Error> &&
              kAt<MessageType::Shutdown, Shutdown> && kAt<MessageType::SwapPiece, SwapPiece> &&
              kAt<MessageType::BlockData, BlockData> && kAt<MessageType::Heartbeat, Heartbeat> &&
              kAt<MessageType::Release, Release> && kAt<MessageType::Occupancy, Occupancy> &&
              kAt<MessageType::Restyle, Restyle> && kAt<MessageType::SetupProgress, SetupProgress> &&
              kAt<MessageType::TileBatch, TileBatch>);

}  // namespace

std::vector<std::uint8_t> encode(const Message& message) {
    return std::visit(
        [&](const auto& m) {
            check(m);
            Writer w(typeOf(message));
            write(w, m);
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
    Reader reader(typeName(type), data, size, kHeaderBytes);
    Message message = readBody(type, reader);
    reader.finish();
    std::visit([](const auto& m) { check(m); }, message);
    return message;
}

MessageType typeOf(const Message& message) { return static_cast<MessageType>(message.index() + 1); }

std::string_view typeName(MessageType type) {
    switch (type) {
        case MessageType::Setup: return "setup";
        case MessageType::Ready: return "ready";
        case MessageType::FrameStart: return "frame_start";
        case MessageType::TransparencyRequest: return "transparency_request";
        case MessageType::TransparencyReply: return "transparency_reply";
        case MessageType::Subimage: return "subimage";
        case MessageType::RendererFinish: return "renderer_finish";
        case MessageType::TileResult: return "tile_result";
        case MessageType::CompositorFinish: return "compositor_finish";
        case MessageType::Error: return "error";
        case MessageType::Shutdown: return "shutdown";
        case MessageType::SwapPiece: return "swap_piece";
        case MessageType::BlockData: return "block_data";
        case MessageType::Heartbeat: return "heartbeat";
        case MessageType::Release: return "release";
        case MessageType::Occupancy: return "occupancy";
        case MessageType::Restyle: return "restyle";
        case MessageType::SetupProgress: return "setup_progress";
        case MessageType::TileBatch: return "tile_batch";
    }
    return "unknown";
}

}  // namespace ertvr::proto
