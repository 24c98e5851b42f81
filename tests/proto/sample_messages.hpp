// Sample messages of the wire protocol, written out once: the codec's tests (test_messages.cpp,
// test_sample_messages.cpp), the stats' test (test_message_json.cpp) and the fuzz seed generator
// (tests/fuzz/make_corpus.cpp) all take them from here.
//
// everySample() has at least one sample of every message type, in MessageType order, and between a
// type's samples every field is away from its default (a Setup's compositor and SRC fields cannot be
// in one message, so its variants share them out), so a codec that drops, swaps or misreads a field
// fails the round trip of test_sample_messages.cpp, which also checks that this stays true when a
// type or a field is added. The first sample of a type is its fullest (sampleOf<T>()); the named
// functions below are the variants tests start from.
#pragma once

#include "messages.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace ertvr::test {

// n values in [0, 1], in steps of 1/16: exact in every pixel encoding but 8-bit.
inline std::vector<float> ramp(std::size_t n) {
    std::vector<float> values(n);
    for (std::size_t i = 0; i < n; ++i) values[i] = static_cast<float>(i % 17) / 16.0f;
    return values;
}

// A renderer's setup for the paper's method: 2 renderers, 3 compositors, every knob away from its
// default; the strings hold non-ASCII JSON and an embedded NUL.
inline proto::Setup sampleSetup() {
    proto::Setup s;
    s.role = proto::Role::Renderer;
    s.rank = 1;
    s.sceneJson = R"({"volume": {"generator": {"kind": "sphere"}}, "name": "k\u00e4se"})";
    s.sceneDir = std::string("/data/scenes\0odd", 16);
    s.volumeDims = {64, 32, 16};
    s.spacing = {1.0, 0.5, 2.25};
    s.cellSize = 8;
    s.blockCounts = {2, 2, 1};
    s.tileCounts = {3, 2};
    s.imageWidth = 640;
    s.imageHeight = 480;
    s.renderers = 2;
    s.compositors = 3;
    s.blockOwner = {0, 1, 1, 0};
    s.tileOwner = {0, 1, 2, 2, 1, 0};
    s.compositorEndpoints = {"tcp://10.0.0.1:5555", "tcp://10.0.0.2:5555", "ipc:///tmp/ertvr-cp2"};
    s.frame.ert = proto::ErtMode::Local;
    s.threads = 2;
    s.frame.prefetch = true;
    s.frame.schedule = proto::Schedule::Paper;
    s.frame.readyWaitMs = 35;
    s.shipBlocks = true;
    s.subimageEncoding = proto::PixelEncoding::Half;
    s.session = "5e1f0a2c@render-host";
    return s;
}

// The same run's setup for compositor 2, which binds only its own endpoint.
inline proto::Setup compositorSetup() {
    proto::Setup s = sampleSetup();
    s.role = proto::Role::Compositor;
    s.rank = 2;
    s.compositorEndpoints.clear();
    s.frame.ert = proto::ErtMode::None;
    s.shipBlocks = false;
    return s;
}

// SRCLB: renderers only, no owners, every renderer's endpoint and a margin.
inline proto::Setup srclbSetup() {
    proto::Setup s = sampleSetup();
    s.frame.method = proto::Method::Srclb;
    s.compositors = 0;
    s.tileOwner.clear();
    s.blockOwner.clear();
    s.compositorEndpoints.clear();
    s.peerEndpoints = {"tcp://10.0.0.1:7000", "tcp://10.0.0.2:7000"};
    s.marginCells = 5;
    return s;
}

// A look-at view (with the orbit's fields set too, which the wire carries whatever the kind) and
// SRCLB splits.
inline proto::FrameStart sampleFrameStart() {
    proto::FrameStart f;
    f.frameId = 42;
    f.view.kind = ViewSpec::Kind::LookAt;
    f.view.azimuthDeg = -37.5;
    f.view.elevationDeg = 12.25;
    f.view.distance = 321.0;
    f.view.eye = {1.5, -2.5, 3.5};
    f.view.center = {-0.125, 0.0, 1e-300};
    f.splits = {4, 9, 2};
    return f;
}

// An orbit that fits the volume (no distance), without splits.
inline proto::FrameStart orbitFrameStart() {
    proto::FrameStart f;
    f.frameId = 7;
    f.view.azimuthDeg = 30;
    f.view.elevationDeg = -15;
    return f;
}

// Three pieces: 4x6 at (4, 6), an empty one and 2x1 at (8, 6); 104 floats including values a
// renderer should never produce but must not crash on: NaN, infinity, negative zero.
inline proto::Subimage sampleSubimage() {
    proto::Subimage s;
    s.frameId = 7;
    s.blockId = 3;
    s.pieces = {{5, {4, 6, 8, 12}}, {6, {}}, {9, {8, 6, 10, 7}}};
    for (int i = 0; i < 104; ++i) s.pixels.push_back(0.25f * static_cast<float>(i) - 3.0f);
    s.pixels[10] = std::numeric_limits<float>::quiet_NaN();
    s.pixels[11] = std::numeric_limits<float>::infinity();
    s.pixels[12] = -0.0f;
    return s;
}

inline proto::RendererFinish sampleRendererFinish() {
    proto::RendererFinish r;
    r.frameId = 5;
    r.rank = 6;
    r.counters = {1, 2, 3, 4, 5, 0xffffffffffffffffULL};
    r.renderMs = 12.375;
    r.blocksRendered = 17;
    r.blocksCulled = 4;
    r.transparencyRequests = 100;
    r.messagesSent = 200;
    r.bytesSent = 1ULL << 40;
    r.peakRssBytes = 123456789;
    r.traffic = {{proto::MessageType::Subimage, 40, 1 << 20}, {proto::MessageType::TransparencyRequest, 41, 1100}};
    r.cpuMs = 12.5;
    r.blocksExact = 13;
    r.blocksStale = 8;
    r.idleMs = 3.75;
    return r;
}

// Every sample, in MessageType order, the fullest of each type first.
inline std::vector<proto::Message> everySample() {
    using namespace proto;
    const PixelRect rect{2, 3, 5, 5};  // 3 x 2 pixels
    std::vector<Message> out;
    out.push_back(sampleSetup());
    out.push_back(compositorSetup());
    out.push_back(srclbSetup());
    out.push_back(Ready{Role::Renderer, 3, 0x0123456789abcdefULL, 17, {{4, {{0, 8, 2}, {3, 9, 5}}}, {7, {{1, 1, 1}, {1, 1, 1}}}}});
    out.push_back(Ready{Role::Compositor, 1, 123456789, 0, {}});
    out.push_back(sampleFrameStart());
    out.push_back(orbitFrameStart());
    out.push_back(TransparencyRequest{9, 8, true, {{7, {1, 2, 65536, 65536}}, {6, {0, 0, 0, 0}}}});
    out.push_back(TransparencyReply{1, 2, {{3, {10, 20, 13, 22}, true}, {4, {0, 0, 0, 0}, false}, {5, {7, 8, 8, 9}, false}},
                                    {1.0f, 0.5f, 1.0f / 3, 0.25f, 0.2f, 1.0f / 6, 0.125f}});
    out.push_back(TransparencyReply{1, 2, {{3, {10, 20, 13, 22}, false}}, {1.0f, 0.5f, 1.0f / 3, 0.25f, 0.2f, 1.0f / 6}});
    out.push_back(sampleSubimage());
    out.push_back(Subimage{7, 3, false, PixelEncoding::Half, {{1, rect}}, ramp(24)});
    out.push_back(Subimage{7, 3, false, PixelEncoding::Unorm8, {{1, rect}, {2, {}}}, ramp(24)});
    out.push_back(Subimage{7, 4, true, PixelEncoding::Float32, {{1, {}}, {2, {}}}, {}});
    out.push_back(sampleRendererFinish());
    TileResult tile{11, 12, {0, 0, 3, 1}, {}};
    for (int i = 0; i < 12; ++i) tile.pixels.push_back(static_cast<float>(i) * 1e-3f);
    out.push_back(tile);
    out.push_back(CompositorFinish{1, 2, 3, 4, 5, 6, 7, 8, {{MessageType::RendererFinish, 3, 300}}, 4.25, 10.5, 9.25, 11, 12});
    out.push_back(Error{17, "renderer 3: out of memory\nwhile loading block 12"});
    out.push_back(Shutdown{});
    out.push_back(SwapPiece{7, 1, rect, ramp(24)});
    out.push_back(SwapPiece{8, -1, PixelRect{}, {}});  // the fold of an extra process
    out.push_back(BlockData{4, {1, 2, 3}, {3, 3, 5}, VoxelType::UInt8, std::vector<float>{0.0f, 0.5f, 1.0f, 1.5f}});
    out.push_back(BlockData{1, {0, 0, 8}, {2, 3, 10}, VoxelType::UInt8, std::vector<std::uint8_t>(12, 7)});
    out.push_back(BlockData{1, {0, 0, 0}, {3, 1, 1}, VoxelType::Int16, std::vector<std::int16_t>{-32768, -1, 32767}});
    out.push_back(BlockData{1, {0, 0, 0}, {2, 1, 1}, VoxelType::UInt16, std::vector<std::uint16_t>{0, 65535}});
    out.push_back(Heartbeat{"5e1f0a2c@render-host"});
    out.push_back(Release{"5e1f0a2c@render-host"});
    out.push_back(Occupancy{{{{0, 0, 0}, {2, 3, 4}}, {{5, 5, 5}, {5, 5, 5}}, {{8, 0, 1}, {16, 1, 2}}}});
    out.push_back(Restyle{R"({"transfer_function": {"points": [{"value": 1, "color": [1, 0, 0], "opacity": 0.1}]}})", 320, 200});
    out.push_back(SetupProgress{3, 17, 64});
    TileBatch batch{11, {{12, {0, 0, 3, 1}, {}}, {13, {3, 0, 4, 2}, {}}, {14, {4, 4, 4, 4}, {}}}};
    for (int i = 0; i < 12; ++i) batch.tiles[0].pixels.push_back(static_cast<float>(i) * 1e-3f);
    for (int i = 0; i < 8; ++i) batch.tiles[1].pixels.push_back(static_cast<float>(-i));
    out.push_back(batch);
    return out;
}

// The first (fullest) sample of message type T.
template <class T>
T sampleOf() {
    for (const proto::Message& m : everySample())
        if (const T* sample = std::get_if<T>(&m)) return *sample;
    throw std::logic_error("sample_messages.hpp has no sample of " + std::string(T::kName));
}

}  // namespace ertvr::test
