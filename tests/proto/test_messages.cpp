// The wire protocol: every message survives a round trip field for field, the bytes are the
// documented little-endian layout, and decode turns every kind of malformed input (truncation,
// forged counts, bad enums, inconsistent fields, random noise) into a ProtocolError naming the
// message and the field, never a crash or a huge allocation.
#include "message_compare.hpp"
#include "messages.hpp"
#include "sample_messages.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace ertvr::proto;
using ertvr::PixelRect;
using Bytes = std::vector<std::uint8_t>;
using Catch::Matchers::Contains;
using ertvr::test::compositorSetup;
using ertvr::test::differences;
using ertvr::test::fieldValues;
using ertvr::test::sampleFrameStart;
using ertvr::test::sampleSetup;
using ertvr::test::sampleSubimage;
using ertvr::test::srclbSetup;

namespace {

// Field by field, as message_compare.hpp walks them; floats bit for bit so NaN payloads count too.
template <class M>
bool same(const M& a, const M& b) {
    const std::string differ = differences(fieldValues(a), fieldValues(b));
    if (!differ.empty()) UNSCOPED_INFO(differ);
    return differ.empty();
}

template <typename T>
T roundTrip(const T& message) {
    const Bytes bytes = encode(message);
    const Message decoded = decode(bytes.data(), bytes.size());
    REQUIRE(std::holds_alternative<T>(decoded));
    return std::get<T>(decoded);
}

Message decodeBytes(const Bytes& bytes) { return decode(bytes.data(), bytes.size()); }

void putU32(Bytes& bytes, std::size_t offset, std::uint32_t value) {
    for (int i = 0; i < 4; ++i) bytes[offset + i] = static_cast<std::uint8_t>(value >> (8 * i));
}

void putF64(Bytes& bytes, std::size_t offset, double value) {
    std::uint64_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    for (int i = 0; i < 8; ++i) bytes[offset + i] = static_cast<std::uint8_t>(bits >> (8 * i));
}

// Byte offset of blockOwner's first element in the encoding of `s`: header, role, rank, the two
// strings, volumeDims, spacing, cellSize, blockCounts, tileCounts, image size, process counts, count.
std::size_t firstBlockOwnerOffset(const Setup& s) {
    return 8 + 1 + 4 + (4 + s.sceneJson.size()) + (4 + s.sceneDir.size()) + 12 + 24 + 4 + 12 + 8 + 8 + 8 + 4;
}

// Offset of the byte `back` bytes before the session in the encoding of sampleSetup(): its last fields
// are ert u8, threads u32, prefetch, method, an empty peerEndpoints u32, marginCells i32, shipBlocks,
// subimageEncoding, schedule u8, readyWaitMs u32, then the session (u32 count and its bytes).
std::size_t beforeSession(const Bytes& bytes, std::size_t back) {
    return bytes.size() - (4 + sampleSetup().session.size()) - back;
}

}  // namespace

// Every sample of sample_messages.hpp survives the round trip field for field (test_sample_messages.cpp);
// here the rules between fields, and the values that need more than a field-by-field comparison.
TEST_CASE("every message type survives a round trip", "[proto]") {
    SECTION("setup for SRCLB: renderers only, peers and a margin") {
        const Setup s = srclbSetup();
        Setup withCompositors = s;
        withCompositors.compositors = 1;
        CHECK_THROWS_WITH(encode(withCompositors), Contains("setup: method"));
        Setup missingPeer = s;
        missingPeer.peerEndpoints.pop_back();
        CHECK_THROWS_WITH(encode(missingPeer), Contains("setup: peerEndpoints"));
        Setup negativeMargin = s;
        negativeMargin.marginCells = -1;
        CHECK_THROWS_WITH(encode(negativeMargin), Contains("setup: marginCells"));
    }
    SECTION("swap_piece") {
        SwapPiece piece = ertvr::test::sampleOf<SwapPiece>();
        piece.pixels.pop_back();
        CHECK_THROWS_WITH(encode(piece), Contains("swap_piece: pixels"));
    }
    SECTION("block_data") {
        // In the file's type: a byte a voxel for uint8, two for int16 (sign kept), bit for bit.
        const BlockData bytes{1, {0, 0, 0}, {2, 2, 1}, ertvr::VoxelType::UInt8, std::vector<std::uint8_t>{0, 1, 200, 255}};
        const Bytes wire = encode(bytes);
        CHECK(wire.size() == 8 + 4 + 24 + 1 + 1 + 4 + 4);
        CHECK(std::get<BlockData>(decode(wire.data(), wire.size())).values == bytes.values);
        Bytes badType = wire;
        badType[8 + 4 + 24 + 1] = 4;  // the values' type: no such voxel type
        CHECK_THROWS_WITH(decode(badType.data(), badType.size()), Contains("block_data: values: voxel type 4"));
        Bytes badSource = wire;
        badSource[8 + 4 + 24] = 9;
        CHECK_THROWS_WITH(decode(badSource.data(), badSource.size()), Contains("block_data: sourceType"));
        BlockData block = ertvr::test::sampleOf<BlockData>();
        std::get<std::vector<float>>(block.values).pop_back();
        CHECK_THROWS_WITH(encode(block), Contains("block_data: values: expected 4 values"));
        BlockData empty{0, {2, 2, 2}, {2, 3, 3}, ertvr::VoxelType::Float32, std::vector<float>{}};
        CHECK_THROWS_WITH(encode(empty), Contains("block_data: box"));
    }
    SECTION("ready and frame_start with their defaults") {
        CHECK(same(Ready{}, roundTrip(Ready{})));
        CHECK_FALSE(roundTrip(ertvr::test::orbitFrameStart()).view.distance.has_value());
    }
    SECTION("occupancy and ready: a box must have 0 <= lo <= hi") {
        CHECK_THROWS_WITH(encode(Occupancy{{{{0, 3, 0}, {1, 2, 1}}}}), Contains("occupancy: cells"));
        CHECK_THROWS_WITH(encode(Occupancy{{{{-1, 0, 0}, {1, 2, 1}}}}), Contains("occupancy: cells"));
        CHECK_THROWS_WITH(encode(Ready{Role::Renderer, 0, 0, 0, {{0, {{2, 0, 0}, {1, 1, 1}}}}}), Contains("ready: occupied"));
    }
    SECTION("transparency_request: holdUntilReady must be 0 or 1") {
        Bytes bytes = encode(TransparencyRequest{1, 2, true, {{3, {1, 2, 3, 4}}}});
        bytes[16] = 2;  // after the header, frameId and blockId
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("holdUntilReady"));
    }
    SECTION("transparency_request: at least one piece") {
        CHECK_THROWS_WITH(encode(TransparencyRequest{1, 2, true, {}}), Contains("transparency_request: pieces: no piece"));
        Bytes bytes = encode(TransparencyRequest{1, 2, true, {{3, {1, 2, 3, 4}}}});
        bytes.resize(21);  // the header, frameId, blockId, holdUntilReady and a count
        putU32(bytes, 17, 0);
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("no piece"));
    }
    SECTION("transparency_reply and subimage: at least one piece, the pixels of every piece in turn") {
        CHECK_THROWS_WITH(encode(TransparencyReply{1, 2, {}, {}}), Contains("transparency_reply: pieces: no piece"));
        CHECK_THROWS_WITH(encode(Subimage{1, 2, false, PixelEncoding::Float32, {}, {}}), Contains("subimage: pieces: no piece"));
        const TransparencyReply two{1, 2, {{3, {0, 0, 2, 1}, true}, {4, {2, 0, 3, 1}, false}}, {0.25f, 0.5f, 0.75f}};
        const TransparencyReply back = roundTrip(two);
        CHECK(back.transparency == two.transparency);
        CHECK((back.pieces[0].exact && !back.pieces[1].exact && back.pieces[1].tileId == 4));
        CHECK_THROWS_WITH(encode(TransparencyReply{1, 2, two.pieces, {0.25f, 0.5f}}),
                          Contains("expected 3 floats for the 2 pieces' rects, got 2"));
    }
    SECTION("subimage: a culled one has no pixels") {
        CHECK_THROWS_WITH(encode(Subimage{1, 2, true, PixelEncoding::Float32, {{3, {0, 0, 1, 1}}}, {0, 0, 0, 1}}),
                          Contains("subimage: rect: [0, 1) x [0, 1) in a culled subimage"));
        Bytes bytes = encode(Subimage{1, 2, false, PixelEncoding::Float32, {{3, {0, 0, 1, 1}}}, {0, 0, 0, 1}});
        bytes[16] = 1;  // culled
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("in a culled subimage"));
    }
    SECTION("subimage: NaN pixels stay NaN") {
        CHECK(std::isnan(roundTrip(sampleSubimage()).pixels[10]));
    }
    SECTION("tile_batch: at least one tile, each with its rect's pixels") {
        CHECK_THROWS_WITH(encode(TileBatch{1, {}}), Contains("tile_batch: tiles: no tile"));
        CHECK_THROWS_WITH(encode(TileBatch{1, {{2, {0, 0, 1, 1}, {1, 1, 1}}}}), Contains("tile_batch: pixels"));
        CHECK_THROWS_WITH(encode(TileBatch{1, {{2, {1, 0, 0, 1}, {}}}}), Contains("tile_batch"));
        Bytes none = encode(TileBatch{1, {{2, {0, 0, 0, 0}, {}}}});
        none.resize(8 + 4 + 4);  // header, frameId, a tile count of 0 and no tile
        putU32(none, 12, 0);
        CHECK_THROWS_WITH(decodeBytes(none), Contains("tile_batch: tiles: no tile"));
        Bytes forged = encode(TileBatch{1, {{2, {0, 0, 0, 0}, {}}}});
        putU32(forged, 12, 0xffffffffu);
        CHECK_THROWS_WITH(decodeBytes(forged), Contains("tile_batch: tiles: count 4294967295"));
    }
    SECTION("compositor_finish: traffic of known message types only") {
        CompositorFinish bad = ertvr::test::sampleOf<CompositorFinish>();
        bad.traffic[0].type = static_cast<MessageType>(99);
        CHECK_THROWS_WITH(encode(bad), Contains("traffic"));
    }
    SECTION("restyle: an image size in range") {
        CHECK_THROWS_WITH(encode(Restyle{"{}", 0, 200}), Contains("restyle: imageWidth"));
        CHECK_THROWS_WITH(encode(Restyle{"{}", 70000, 200}), Contains("restyle: imageWidth") && Contains("exceeds"));
    }
    SECTION("setup_progress") {
        const Bytes bytes = encode(SetupProgress{3, 17, 64});
        CHECK(bytes.size() == 8 + 12);
        const Message m = decode(bytes.data(), bytes.size());
        REQUIRE(std::holds_alternative<SetupProgress>(m));
        const auto& got = std::get<SetupProgress>(m);
        CHECK(got.rank == 3);
        CHECK(got.blocksReady == 17);
        CHECK(got.blocksTotal == 64);
        CHECK(roundTrip(SetupProgress{0, 0, 0}).blocksTotal == 0);  // a renderer keeping every block
        CHECK_THROWS_WITH(encode(SetupProgress{3, 65, 64}), Contains("setup_progress: blocksReady") && Contains("at most"));
        Bytes tampered = bytes;
        tampered[8 + 4] = 65;  // blocksReady, little-endian: 65 of 64
        CHECK_THROWS_WITH(decode(tampered.data(), tampered.size()), Contains("setup_progress: blocksReady"));
        Bytes shortened(bytes.begin(), bytes.end() - 1);
        CHECK_THROWS_WITH(decode(shortened.data(), shortened.size()), Contains("setup_progress"));
    }
}

TEST_CASE("subimage pixels in half and 8-bit precision", "[proto]") {
    Subimage s;
    s.frameId = 3;
    s.pieces = {{0, {0, 0, 4, 2}}};
    for (int i = 0; i < 32; ++i) s.pixels.push_back(static_cast<float>(i) / 31.0f);
    SECTION("half: 2 bytes per channel, relative error <= 2^-11") {
        s.encoding = PixelEncoding::Half;
        const Bytes bytes = encode(s);
        CHECK(bytes.size() == encode(Subimage{s.frameId, 0, false, PixelEncoding::Float32, s.pieces, s.pixels}).size() - 64);
        const Subimage back = std::get<Subimage>(decode(bytes.data(), bytes.size()));
        CHECK(back.encoding == PixelEncoding::Half);
        REQUIRE(back.pixels.size() == s.pixels.size());
        for (std::size_t i = 0; i < s.pixels.size(); ++i)
            CHECK(std::abs(back.pixels[i] - s.pixels[i]) <= s.pixels[i] * (1.0f / 2048.0f));
        CHECK(back.pixels.front() == 0.0f);
        CHECK(back.pixels.back() == 1.0f);
    }
    SECTION("8-bit: 1 byte per channel, absolute error <= 1/510, clamped to [0, 1]") {
        s.encoding = PixelEncoding::Unorm8;
        s.pixels[1] = -0.5f;
        s.pixels[2] = 7.0f;
        s.pixels[3] = std::numeric_limits<float>::quiet_NaN();
        const Bytes bytes = encode(s);
        const Subimage back = std::get<Subimage>(decode(bytes.data(), bytes.size()));
        for (std::size_t i = 4; i < s.pixels.size(); ++i) CHECK(std::abs(back.pixels[i] - s.pixels[i]) <= 1.0f / 510.0f);
        CHECK(back.pixels[1] == 0.0f);
        CHECK(back.pixels[2] == 1.0f);
        CHECK(back.pixels[3] == 0.0f);
    }
    SECTION("an unknown encoding byte is refused") {
        s.encoding = PixelEncoding::Half;
        Bytes bytes = encode(s);
        bytes[8 + 9] = 3;  // after the header, ids and culled (9 bytes)
        CHECK_THROWS_WITH(decode(bytes.data(), bytes.size()), Contains("subimage: encoding"));
    }
}

TEST_CASE("half conversion rounds to nearest even and keeps the special values", "[proto]") {
    CHECK(floatToHalf(1.0f) == 0x3c00);
    CHECK(floatToHalf(65504.0f) == 0x7bff);
    CHECK(floatToHalf(65520.0f) == 0x7c00);             // the midpoint to the next step rounds to Inf
    CHECK(floatToHalf(1.0f + 1.0f / 2048.0f) == 0x3c00);  // a tie rounds to the even mantissa
    CHECK(floatToHalf(1.0f + 3.0f / 2048.0f) == 0x3c02);
    CHECK(floatToHalf(std::ldexp(1.0f, -24)) == 0x0001);  // the smallest subnormal
    CHECK(floatToHalf(std::ldexp(1.0f, -25)) == 0x0000);  // a tie with zero rounds to zero
    CHECK(floatToHalf(-0.0f) == 0x8000);
    CHECK(std::isinf(halfToFloat(floatToHalf(std::numeric_limits<float>::infinity()))));
    CHECK(std::isnan(halfToFloat(floatToHalf(std::numeric_limits<float>::quiet_NaN()))));
    for (std::uint32_t bits = 0; bits < 0x7c00; ++bits)  // every finite half survives the trip back
        CHECK(floatToHalf(halfToFloat(static_cast<std::uint16_t>(bits))) == bits);
}

TEST_CASE("subimages with an empty rect round-trip", "[proto]") {
    for (const PixelRect rect : {PixelRect{10, 10, 10, 10}, PixelRect{3, 5, 3, 9}, PixelRect{0, 0, 0, 0}}) {
        Subimage s;
        s.frameId = 1;
        s.pieces = {{0, rect}};
        const Subimage back = roundTrip(s);
        CHECK(same(s, back));
        CHECK(back.pixels.empty());
    }
}

TEST_CASE("the bytes are the documented little-endian layout", "[proto]") {
    CHECK(encode(Shutdown{}) == Bytes{0x45, 0x52, 0x54, 0x56, 0x0a, 0x00, 0x0b, 0x00});
    const Bytes error = encode(Error{0x01020304, "hi"});
    CHECK(error == Bytes{0x45, 0x52, 0x54, 0x56, 0x0a, 0x00, 0x0a, 0x00, 0x04, 0x03, 0x02, 0x01, 0x02, 0x00, 0x00,
                         0x00, 'h', 'i'});
    // 1.0f is 0x3f800000.
    const Bytes tile = encode(TileResult{0, 0, {0, 0, 1, 1}, {1.0f, 0.0f, 0.0f, 0.0f}});
    REQUIRE(tile.size() == 8 + 8 + 16 + 4 + 16);
    CHECK(Bytes(tile.begin() + 36, tile.begin() + 40) == Bytes{0x00, 0x00, 0x80, 0x3f});
}

TEST_CASE("typeOf and typeName", "[proto]") {
    CHECK(typeOf(Setup{}) == MessageType::Setup);
    CHECK(typeOf(Subimage{}) == MessageType::Subimage);
    CHECK(typeOf(Shutdown{}) == MessageType::Shutdown);
    CHECK(typeName(MessageType::FrameStart) == "frame_start");
    CHECK(typeName(MessageType::TransparencyRequest) == "transparency_request");
    CHECK(typeName(MessageType::CompositorFinish) == "compositor_finish");
    CHECK(typeOf(TileBatch{}) == MessageType::TileBatch);
    CHECK(typeName(MessageType::TileBatch) == "tile_batch");
    CHECK(typeName(static_cast<MessageType>(99)) == "unknown");
}

TEST_CASE("every truncation of a subimage and a setup is rejected", "[proto]") {
    for (const Bytes& bytes : {encode(sampleSubimage()), encode(sampleSetup())}) {
        for (std::size_t length = 0; length < bytes.size(); ++length) {
            INFO("prefix of " << length << " of " << bytes.size() << " bytes");
            REQUIRE_THROWS_AS(decode(bytes.data(), length), ProtocolError);
        }
    }
}

TEST_CASE("header errors", "[proto]") {
    const Bytes valid = encode(sampleSubimage());
    SECTION("shorter than the header") {
        CHECK_THROWS_WITH(decode(valid.data(), 7), Contains("shorter than the 8-byte header"));
    }
    SECTION("wrong magic") {
        Bytes bytes = valid;
        bytes[0] = 'X';
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("not an ertvr message"));
    }
    SECTION("other version") {
        Bytes bytes = valid;
        bytes[4] = 1;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("version 1") && Contains("speaks " + std::to_string(kVersion)));
    }
    SECTION("unknown type") {
        Bytes bytes = valid;
        bytes[6] = 99;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("unknown message type 99"));
    }
    SECTION("unknown type 0") {
        Bytes bytes = valid;
        bytes[6] = 0;
        CHECK_THROWS_AS(decodeBytes(bytes), ProtocolError);
    }
}

TEST_CASE("a trailing byte is rejected", "[proto]") {
    for (Bytes bytes : {encode(sampleSubimage()), encode(Shutdown{}), encode(sampleSetup())}) {
        bytes.push_back(0);
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("1 trailing bytes"));
    }
}

TEST_CASE("forged huge counts are rejected before allocating", "[proto]") {
    const auto start = std::chrono::steady_clock::now();
    SECTION("subimage pixels") {
        Bytes bytes = encode(sampleSubimage());
        putU32(bytes, 8 + 8 + 1 + 1 + 4 + 3 * 20, 0xffffffffu);  // header, ids, culled, encoding, pieces
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("subimage: pixels: count 4294967295"));
    }
    SECTION("subimage pieces") {
        Bytes bytes = encode(sampleSubimage());
        putU32(bytes, 8 + 8 + 1 + 1, 0xffffffffu);  // header, ids, culled, encoding
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("subimage: pieces: count 4294967295"));
    }
    SECTION("setup sceneJson") {
        Bytes bytes = encode(sampleSetup());
        putU32(bytes, 8 + 1 + 4, 4000000000u);  // header, role, rank
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: sceneJson"));
    }
    SECTION("setup blockOwner") {
        const Setup s = sampleSetup();
        Bytes bytes = encode(s);
        putU32(bytes, firstBlockOwnerOffset(s) - 4, 4000000000u);
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: blockOwner: count 4000000000"));
    }
    SECTION("a string longer than 16 MiB with the bytes present") {
        Bytes bytes = encode(Error{1, ""});
        const std::size_t length = (std::size_t(16) << 20) + 1;
        putU32(bytes, 12, static_cast<std::uint32_t>(length));
        bytes.resize(bytes.size() + length, 'a');
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("error: text: string of 16777217 bytes exceeds"));
    }
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(1));
}

TEST_CASE("rects must be ordered and in range", "[proto]") {
    SECTION("encode refuses an inverted rect") {
        CHECK_THROWS_WITH(encode(TransparencyRequest{1, 2, false, {{3, {5, 0, 3, 2}}}}),
                          Contains("transparency_request: rect: [5, 3) x [0, 2) is inverted"));
        CHECK_THROWS_AS(encode(Subimage{1, 2, false, PixelEncoding::Float32, {{3, {0, 4, 2, 1}}}, {}}), ProtocolError);
    }
    SECTION("encode refuses negative and oversized coordinates") {
        CHECK_THROWS_AS(encode(TransparencyRequest{1, 2, false, {{3, {-1, 0, 3, 2}}}}), ProtocolError);
        CHECK_THROWS_AS(encode(TransparencyRequest{1, 2, false, {{3, {0, 0, 65537, 2}}}}), ProtocolError);
        CHECK_THROWS_AS(encode(TransparencyRequest{1, 2, false, {{3, {0, 0, 1, 2}}, {4, {0, 0, 65537, 2}}}}), ProtocolError);
    }
    SECTION("decode refuses an inverted rect") {
        Bytes bytes = encode(TransparencyRequest{1, 2, false, {{3, {1, 2, 3, 4}}}});
        putU32(bytes, 25, 5);  // x0 past x1 (after the header, frameId, blockId, holdUntilReady, the count, tileId)
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("transparency_request: rect:") && Contains("inverted"));
    }
    SECTION("decode refuses a negative coordinate") {
        Bytes bytes = encode(TransparencyRequest{1, 2, false, {{3, {1, 2, 3, 4}}}});
        putU32(bytes, 29, 0xffffffffu);  // y0 = -1
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("outside [0, 65536]"));
    }
}

TEST_CASE("pixel counts must match the rect", "[proto]") {
    SECTION("encode") {
        Subimage s = sampleSubimage();
        s.pixels.pop_back();
        CHECK_THROWS_WITH(encode(s), "subimage: pixels: expected 104 floats for the 3 pieces' rects, got 103");
        CHECK_THROWS_WITH(encode(TransparencyReply{1, 2, {{3, {0, 0, 2, 2}, false}}, {1, 1, 1, 1, 1}}),
                          "transparency_reply: transparency: expected 4 floats for the 1 pieces' rects, got 5");
        CHECK_THROWS_AS(encode(TileResult{1, 2, {0, 0, 1, 1}, {1, 1, 1}}), ProtocolError);
    }
    SECTION("decode") {
        Bytes bytes = encode(sampleSubimage());
        putU32(bytes, 8 + 8 + 1 + 1 + 4 + 3 * 20, 103);  // the pixel count, after the ids, culled, encoding, pieces
        bytes.erase(bytes.end() - 4, bytes.end());
        CHECK_THROWS_WITH(decodeBytes(bytes), "subimage: pixels: expected 104 floats for the 3 pieces' rects, got 103");
    }
}

TEST_CASE("invalid enum and bool bytes are rejected", "[proto]") {
    SECTION("bool 2") {
        Bytes bytes = encode(sampleSubimage());
        bytes[16] = 2;  // culled, after header and ids
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("subimage: culled: invalid bool byte 2"));
    }
    SECTION("role 7") {
        Bytes bytes = encode(sampleSetup());
        bytes[8] = 7;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: role: value 7 out of range"));
        Bytes ready = encode(Ready{});
        ready[8] = 7;
        CHECK_THROWS_WITH(decodeBytes(ready), Contains("ready: role"));
    }
    SECTION("ert mode 3") {
        Bytes bytes = encode(sampleSetup());
        bytes[beforeSession(bytes, 22)] = 3;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: ert"));
    }
    SECTION("prefetch byte 2") {
        Bytes bytes = encode(sampleSetup());
        bytes[beforeSession(bytes, 17)] = 2;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: prefetch: invalid bool byte 2"));
    }
    SECTION("method 3") {
        Bytes bytes = encode(sampleSetup());
        bytes[beforeSession(bytes, 16)] = 3;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: method"));
    }
    SECTION("subimage encoding 3") {
        Bytes bytes = encode(sampleSetup());
        bytes[beforeSession(bytes, 6)] = 3;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: subimageEncoding"));
    }
    SECTION("schedule 2") {
        Bytes bytes = encode(sampleSetup());
        bytes[beforeSession(bytes, 5)] = 2;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: schedule"));
    }
    SECTION("exact byte 2") {
        Bytes bytes = encode(TransparencyReply{1, 2, {{3, {0, 0, 1, 1}, true}}, {0.5f}});
        bytes[8 + 8 + 4 + 4 + 16] = 2;  // exact, after the ids, the count, tileId and rect
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("transparency_reply: exact: invalid bool byte 2"));
    }
    SECTION("view kind 2") {
        Bytes bytes = encode(sampleFrameStart());
        bytes[12] = 2;
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("frame_start: view.kind"));
    }
    SECTION("encode refuses them too") {
        Setup s = sampleSetup();
        s.role = static_cast<Role>(7);
        CHECK_THROWS_AS(encode(s), ProtocolError);
    }
}

TEST_CASE("setup consistency", "[proto]") {
    SECTION("owner out of range on encode") {
        Setup s = sampleSetup();
        s.blockOwner[2] = 2;
        CHECK_THROWS_WITH(encode(s), Contains("setup: blockOwner: owner 2 out of range [0, 2)"));
        s = sampleSetup();
        s.tileOwner[0] = -1;
        CHECK_THROWS_WITH(encode(s), Contains("setup: tileOwner: owner -1"));
    }
    SECTION("owner out of range on decode") {
        const Setup s = sampleSetup();
        Bytes bytes = encode(s);
        putU32(bytes, firstBlockOwnerOffset(s), 5);
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("setup: blockOwner: owner 5 out of range [0, 2)"));
    }
    SECTION("owner vector sizes follow the grids") {
        Setup s = sampleSetup();
        s.blockOwner.push_back(0);
        CHECK_THROWS_WITH(encode(s), Contains("setup: blockOwner: expected 4 owners, got 5"));
        s = sampleSetup();
        s.tileCounts = {3, 3};
        CHECK_THROWS_WITH(encode(s), Contains("setup: tileOwner: expected 9 owners, got 6"));
    }
    SECTION("grid products that overflow do not match") {
        Setup s = sampleSetup();
        s.blockCounts = {std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max(), 2};
        CHECK_THROWS_WITH(encode(s), Contains("setup: blockOwner: expected"));
    }
    SECTION("sizes must be positive") {
        for (auto spoil : {+[](Setup& s) { s.volumeDims[1] = 0; }, +[](Setup& s) { s.cellSize = -8; },
                           +[](Setup& s) { s.blockCounts[2] = 0; }, +[](Setup& s) { s.tileCounts[0] = 0; },
                           +[](Setup& s) { s.imageWidth = 0; }, +[](Setup& s) { s.imageHeight = -1; },
                           +[](Setup& s) { s.spacing[0] = 0; }, +[](Setup& s) { s.threads = 0; }}) {
            Setup s = sampleSetup();
            spoil(s);
            CHECK_THROWS_AS(encode(s), ProtocolError);
        }
    }
    SECTION("non-finite spacing") {
        Setup s = sampleSetup();
        s.spacing[2] = std::numeric_limits<double>::infinity();
        CHECK_THROWS_WITH(encode(s), Contains("setup: spacing: non-finite"));
    }
    SECTION("rank within its role") {
        Setup s = sampleSetup();
        s.rank = 2;
        CHECK_THROWS_WITH(encode(s), Contains("setup: rank"));
    }
    SECTION("a renderer needs every compositor endpoint") {
        Setup s = sampleSetup();
        s.compositorEndpoints.pop_back();
        CHECK_THROWS_WITH(encode(s), Contains("setup: compositorEndpoints: expected 3 endpoints, got 2"));
        s.compositorEndpoints.clear();
        CHECK_THROWS_AS(encode(s), ProtocolError);
    }
}

TEST_CASE("camera fields must be finite", "[proto]") {
    SECTION("encode") {
        FrameStart f = sampleFrameStart();
        f.view.azimuthDeg = std::numeric_limits<double>::quiet_NaN();
        CHECK_THROWS_WITH(encode(f), Contains("frame_start: view.azimuthDeg: non-finite"));
        f = sampleFrameStart();
        f.view.distance = std::numeric_limits<double>::infinity();
        CHECK_THROWS_WITH(encode(f), Contains("frame_start: view.distance"));
        f = sampleFrameStart();
        f.view.center.z = -std::numeric_limits<double>::infinity();
        CHECK_THROWS_WITH(encode(f), Contains("frame_start: view.center"));
    }
    SECTION("decode") {
        Bytes bytes = encode(sampleFrameStart());
        putF64(bytes, 8 + 4 + 1, std::numeric_limits<double>::infinity());  // header, frameId, kind
        CHECK_THROWS_WITH(decodeBytes(bytes), Contains("frame_start: view.azimuthDeg: non-finite"));
    }
}

TEST_CASE("random bytes either decode or throw ProtocolError", "[proto]") {
    std::mt19937 rng(20240611);
    std::uniform_int_distribution<int> length(0, 200), byte(0, 255), type(1, 11);
    int decoded = 0, rejected = 0;
    for (int i = 0; i < 20000; ++i) {
        Bytes bytes(static_cast<std::size_t>(length(rng)));
        for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(byte(rng));
        // Half the buffers carry a valid header so the decoder gets past it into the fields.
        if (i % 2 == 0 && bytes.size() >= 8) {
            putU32(bytes, 0, kMagic);
            bytes[4] = static_cast<std::uint8_t>(kVersion);
            bytes[5] = 0;
            bytes[6] = static_cast<std::uint8_t>(type(rng));
            bytes[7] = 0;
        }
        try {
            decodeBytes(bytes);
            ++decoded;
        } catch (const ProtocolError&) {
            ++rejected;
        }
    }
    CHECK(decoded + rejected == 20000);
    CHECK(rejected > 10000);
}
