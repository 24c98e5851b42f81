// Writes the generated part of the fuzz seed corpus into DIR (tests/fuzz/run.sh passes a scratch
// folder on every run, so seeds follow the protocol as it changes; tests/fuzz/corpus holds a
// committed copy next to the hand-collected real headers and scenes):
//   DIR/proto_<type>/   message bodies (no header) of that type, as encode writes them
//   DIR/proto_decode/   the same messages whole, header included
//   DIR/volume_nrrd/, DIR/volume_nifti/   small volumes written by ertvr's own writers
//   DIR/volume_raw/     the raw harness's 22-byte layout followed by a file of that layout
// Fails when a message type has no sample, so a new type gets seeds (and, by run.sh, a harness).
#include "messages.hpp"
#include "volume_io.hpp"

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ertvr;
using namespace ertvr::proto;
using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kHeaderBytes = 8;

void writeBytes(const fs::path& file, const void* data, std::size_t size) {
    fs::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) throw std::runtime_error("cannot write " + file.string());
}

std::vector<float> ramp(std::size_t n) {
    std::vector<float> values(n);
    for (std::size_t i = 0; i < n; ++i) values[i] = static_cast<float>(i % 17) / 16.0f;
    return values;
}

Setup cyclicSetup(Role role) {
    Setup s;
    s.role = role;
    s.rank = 1;
    s.sceneJson = R"({"volume":{"generator":"hydrogen","size":[32,32,32]}})";
    s.sceneDir = "/scenes";
    s.volumeDims = {32, 32, 32};
    s.spacing = {1.0, 1.0, 1.5};
    s.cellSize = 8;
    s.blockCounts = {2, 2, 1};
    s.tileCounts = {2, 1};
    s.imageWidth = 64;
    s.imageHeight = 48;
    s.renderers = 2;
    s.compositors = 2;
    s.blockOwner = {0, 1, 1, 0};
    s.tileOwner = {0, 1};
    if (role == Role::Renderer) s.compositorEndpoints = {"tcp://10.0.0.1:5555", "ipc:///tmp/ertvr-cp1"};
    s.frame.ert = ErtMode::Local;
    s.threads = 2;
    s.frame.prefetch = true;
    s.frame.schedule = Schedule::Paper;  // not FrameOptions' default: the committed corpus was made with it
    s.shipBlocks = role == Role::Renderer;
    return s;
}

Setup srclbSetup() {
    Setup s = cyclicSetup(Role::Renderer);
    s.frame.method = Method::Srclb;
    s.compositors = 0;
    s.blockOwner.clear();
    s.tileOwner.clear();
    s.compositorEndpoints.clear();
    s.peerEndpoints = {"tcp://a:1", "tcp://b:2"};
    s.marginCells = 2;
    return s;
}

std::vector<Message> samples() {
    const PixelRect rect{2, 3, 5, 5};  // 3 x 2 pixels
    ViewSpec orbit;
    orbit.azimuthDeg = 30;
    orbit.elevationDeg = -15;
    orbit.distance = 250;
    ViewSpec lookAt;
    lookAt.kind = ViewSpec::Kind::LookAt;
    lookAt.eye = {100, -50, 20};
    lookAt.center = {16, 16, 16};
    std::vector<Message> out;
    out.push_back(cyclicSetup(Role::Renderer));
    out.push_back(cyclicSetup(Role::Compositor));
    out.push_back(srclbSetup());
    out.push_back(Ready{Role::Compositor, 1, 123456789, 0, {}});
    out.push_back(Ready{Role::Renderer, 0, 987654321, 2, {{0, {{0, 0, 0}, {4, 4, 2}}}, {6, {{8, 8, 8}, {8, 8, 8}}}}});
    out.push_back(FrameStart{7, orbit, {}});
    out.push_back(FrameStart{8, lookAt, {10, 20, 16}});
    out.push_back(TransparencyRequest{7, 3, 1, rect});
    out.push_back(TransparencyReply{7, 3, 1, rect, ramp(6)});
    for (const PixelEncoding encoding : {PixelEncoding::Float32, PixelEncoding::Half, PixelEncoding::Unorm8}) {
        Subimage m{7, 3, 1, false, rect, encoding, ramp(24)};
        out.push_back(m);
    }
    out.push_back(Subimage{7, 4, 1, true, PixelRect{}, PixelEncoding::Float32, {}});
    RendererFinish rf;
    rf.frameId = 7;
    rf.rank = 1;
    rf.counters.samples = 1000;
    rf.counters.raysCast = 64;
    rf.renderMs = 12.5;
    rf.blocksRendered = 2;
    rf.traffic = {{MessageType::Subimage, 4, 4096}, {MessageType::TransparencyRequest, 2, 72}};
    rf.cpuMs = 20.25;
    out.push_back(rf);
    out.push_back(TileResult{7, 1, rect, ramp(24)});
    CompositorFinish cf;
    cf.frameId = 7;
    cf.rank = 0;
    cf.subimagesComposited = 4;
    cf.traffic = {{MessageType::Subimage, 4, 4096}};
    cf.cpuMs = 3.5;
    out.push_back(cf);
    out.push_back(Error{2, "renderer 1: cannot read /data/ct-head.nhdr"});
    out.push_back(Shutdown{});
    out.push_back(SwapPiece{7, 0, rect, ramp(24)});
    out.push_back(SwapPiece{7, -1, PixelRect{}, {}});
    out.push_back(BlockData{1, {0, 0, 8}, {2, 3, 10}, VoxelType::Float32, ramp(12)});
    out.push_back(BlockData{1, {0, 0, 8}, {2, 3, 10}, VoxelType::UInt8, std::vector<std::uint8_t>(12, 7)});
    out.push_back(Heartbeat{"5e1f0a2c@render-host"});
    out.push_back(Release{"5e1f0a2c@render-host"});
    out.push_back(Occupancy{{{{0, 0, 0}, {4, 4, 2}}, {{4, 0, 0}, {4, 0, 0}}, {{0, 4, 2}, {3, 8, 4}}}});
    out.push_back(Restyle{R"({"transfer_function": {"points": [{"value": 1, "color": [1, 0, 0], "opacity": 0.1}]}})", 32, 16});
    out.push_back(SetupProgress{1, 3, 8});
    out.push_back(TileBatch{7, {{1, rect, ramp(24)}, {2, PixelRect{}, {}}}});
    return out;
}

void writeMessages(const fs::path& dir) {
    const std::vector<Message> messages = samples();
    std::vector<int> perType(std::variant_size_v<Message>, 0);
    for (const Message& m : messages) {
        const Bytes bytes = encode(m);
        const std::string name(typeName(typeOf(m)));
        const std::string seed = name + "-" + std::to_string(perType[m.index()]++);
        writeBytes(dir / ("proto_" + name) / seed, bytes.data() + kHeaderBytes, bytes.size() - kHeaderBytes);
        writeBytes(dir / "proto_decode" / seed, bytes.data(), bytes.size());
    }
    for (std::size_t i = 0; i < perType.size(); ++i)
        if (perType[i] == 0)
            throw std::runtime_error("no sample of message type " +
                                     std::string(typeName(static_cast<MessageType>(i + 1))) +
                                     "; add one to make_corpus.cpp");
}

Volume smallVolume(std::array<int, 3> dims, std::array<double, 3> spacing) {
    Volume v(dims, spacing);
    for (std::size_t i = 0; i < v.values.size(); ++i) v.values[i] = static_cast<float>((i * 37) % 200);
    return v;
}

void writeVolumes(const fs::path& dir) {
    fs::create_directories(dir / "volume_nrrd");
    fs::create_directories(dir / "volume_nifti");
    const Volume v = smallVolume({4, 3, 2}, {1.0, 0.5, 2.0});
    writeNrrd(v, dir / "volume_nrrd" / "uint8-raw.nrrd", {VoxelType::UInt8, false, false});
    writeNrrd(v, dir / "volume_nrrd" / "int16-gzip.nrrd", {VoxelType::Int16, true, false});
    writeNrrd(v, dir / "volume_nrrd" / "float-raw.nrrd", {VoxelType::Float32, false, false});
    writeNrrd(smallVolume({1, 1, 1}, {1, 1, 1}), dir / "volume_nrrd" / "one-voxel.nrrd");
    writeNifti(v, dir / "volume_nifti" / "uint16.nii", VoxelType::UInt16);
    writeNifti(v, dir / "volume_nifti" / "float.nii", VoxelType::Float32);
    writeNifti(v, dir / "volume_nifti" / "int16.nii.gz", VoxelType::Int16);
    // Detached headers naming the harness folder's data.raw and data.raw.gz (64 bytes of data).
    const std::string detached[][2] = {
        {"detached-uint8.nhdr",
         "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nspacings: 1 1 2\nencoding: raw\ndata file: data.raw\n"},
        {"detached-int16-big.nhdr",
         "NRRD0005\ntype: short\ndimension: 3\nsizes: 4 4 2\nspace directions: (0.5,0,0) (0,0.5,0) (0,0,1)\n"
         "endian: big\nencoding: raw\nbyte skip: 0\ndata file: data.raw\n"},
        {"detached-gzip-skip.nhdr",
         "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 4\nencoding: gzip\nbyte skip: 48\ndatafile: ./data.raw.gz\n"},
        {"detached-lineskip.nhdr",
         "NRRD0003\ntype: uchar\ndimension: 3\nsizes: 4 4 3\nencoding: raw\nline skip: 0\nbyteskip: 16\n"
         "# a comment\nkey:=value\ndata file: data.raw\n"},
    };
    for (const auto& [name, text] : detached) writeBytes(dir / "volume_nrrd" / name, text.data(), text.size());
}

// The raw harness's layout: dims 3 x i32, type u8, big-endian u8, header bytes u64, little-endian.
void writeRaw(const fs::path& file, std::array<int, 3> dims, VoxelType type, bool bigEndian, std::uint64_t headerBytes) {
    Bytes bytes;
    auto little = [&](std::uint64_t value, int n) {
        for (int i = 0; i < n; ++i) bytes.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
    };
    for (const int d : dims) little(static_cast<std::uint32_t>(d), 4);
    bytes.push_back(static_cast<std::uint8_t>(type));
    bytes.push_back(bigEndian ? 1 : 0);
    little(headerBytes, 8);
    const std::size_t data = headerBytes + std::size_t(dims[0]) * dims[1] * dims[2] * voxelSize(type);
    for (std::size_t i = 0; i < data; ++i) bytes.push_back(static_cast<std::uint8_t>(i * 7));
    writeBytes(file, bytes.data(), bytes.size());
}

void writeRawInputs(const fs::path& dir) {
    writeRaw(dir / "volume_raw" / "uint8", {4, 3, 2}, VoxelType::UInt8, false, 0);
    writeRaw(dir / "volume_raw" / "int16-big-header", {3, 2, 2}, VoxelType::Int16, true, 16);
    writeRaw(dir / "volume_raw" / "uint16", {2, 2, 2}, VoxelType::UInt16, false, 0);
    writeRaw(dir / "volume_raw" / "float", {2, 2, 1}, VoxelType::Float32, false, 4);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
        return 2;
    }
    try {
        const fs::path dir = argv[1];
        writeMessages(dir);
        writeVolumes(dir);
        writeRawInputs(dir);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz_make_corpus: %s\n", e.what());
        return 1;
    }
    return 0;
}
