// Writes the generated part of the fuzz seed corpus into DIR (tests/fuzz/run.sh passes a scratch
// folder on every run, so seeds follow the protocol as it changes; tests/fuzz/corpus holds a
// committed copy next to the hand-collected real headers and scenes):
//   DIR/proto_<type>/   message bodies (no header) of that type, as encode writes them
//   DIR/proto_decode/   the same messages whole, header included
//   DIR/volume_nrrd/, DIR/volume_nifti/   small volumes written by ertvr's own writers
//   DIR/volume_raw/     the raw harness's 22-byte layout followed by a file of that layout
// The messages are the shared samples of tests/proto/sample_messages.hpp, every one of them (seed
// <type>-<n> is the n-th sample of that type). Fails when a message type has no sample, so a new type
// gets seeds (and, by run.sh, a harness).
#include "messages.hpp"
#include "sample_messages.hpp"  // tests/proto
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

void writeMessages(const fs::path& dir) {
    const std::vector<Message> messages = test::everySample();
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
                                     "; add one to tests/proto/sample_messages.hpp");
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
