// What the three volume-reader harnesses share: a private folder where each input becomes a file
// (the readers take paths), with data files that detached NRRD headers in the corpus name, and the
// check run on every input.
//
// The check: readVolumeHeader either throws VolumeError or gives a plausible header. When the header
// describes a small volume, readVolume either throws VolumeError or gives exactly those dims and
// spacing with finite values, and then readVolumeRegions must cut a box out of the same file with
// the same values (the two take different paths through the reader: whole slices and runs).
#pragma once

#include "volume_io.hpp"

#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <system_error>

namespace ertvr::fuzz {

inline void require(bool ok, const char* what) {
    if (ok) return;
    std::fprintf(stderr, "volume reader: %s\n", what);
    std::abort();
}

inline void writeBytes(const std::filesystem::path& file, const void* data, std::size_t size) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    require(out.good(), "cannot write the input file");
}

// A folder of the process's own, in memory when /dev/shm exists, removed at exit. It holds
// data.raw (64 bytes: 4x4x4 uint8, 4x4x2 int16, ...) and data.raw.gz (the same bytes, gzip) for the
// corpus's detached NRRD headers to name.
class FuzzFolder {
public:
    FuzzFolder() {
        namespace fs = std::filesystem;
        std::error_code ec;
        const fs::path base = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
        path_ = base / ("ertvr-fuzz-" + std::to_string(::getpid()));
        fs::create_directories(path_);
        unsigned char raw[64];
        for (int i = 0; i < 64; ++i) raw[i] = static_cast<unsigned char>(i * 3);
        writeBytes(path_ / "data.raw", raw, sizeof raw);
        gzFile gz = gzopen((path_ / "data.raw.gz").c_str(), "wb");
        require(gz && gzwrite(gz, raw, sizeof raw) == static_cast<int>(sizeof raw) && gzclose(gz) == Z_OK, "cannot write data.raw.gz");
    }
    ~FuzzFolder() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    FuzzFolder(const FuzzFolder&) = delete;
    FuzzFolder& operator=(const FuzzFolder&) = delete;

    // Writes the input as `name` in the folder.
    std::filesystem::path write(const std::string& name, const std::uint8_t* data, std::size_t size) const {
        const std::filesystem::path file = path_ / name;
        writeBytes(file, data, size);
        return file;
    }

private:
    std::filesystem::path path_;
};

inline const FuzzFolder& fuzzFolder() {
    static const FuzzFolder folder;
    return folder;
}

// Volumes up to this many voxels are read whole; a header may describe far more than the input holds.
constexpr std::uint64_t kMaxReadVoxels = std::uint64_t(1) << 22;

inline void checkVolumeFile(const std::filesystem::path& file, VolumeFormat format,
                            const std::optional<RawLayout>& raw = std::nullopt) {
    VolumeHeader header;
    try {
        header = readVolumeHeader(file, format, raw);
    } catch (const VolumeError&) {
        return;
    }
    std::uint64_t voxels = 1;
    for (int a = 0; a < 3; ++a) {
        require(header.dims[a] >= 1, "the header has a dimension < 1");
        require(std::isfinite(header.spacing[a]) && header.spacing[a] > 0, "the header has a spacing that is not > 0");
        voxels *= static_cast<std::uint64_t>(header.dims[a]);
    }
    if (voxels > kMaxReadVoxels) return;

    Volume whole;
    try {
        whole = readVolume(file, format, raw);
    } catch (const VolumeError&) {
        return;
    }
    require(whole.dims == header.dims, "readVolume's dims differ from readVolumeHeader's");
    require(whole.spacing == header.spacing, "readVolume's spacing differs from readVolumeHeader's");
    require(whole.values.size() == voxels, "readVolume holds another number of values than its dims");
    for (const float v : whole.values) require(std::isfinite(v), "readVolume let a non-finite value through");

    // The upper half of every axis (the whole axis when it is one voxel).
    VoxelBox box;
    for (int a = 0; a < 3; ++a) {
        box.lo[a] = header.dims[a] / 2;
        box.hi[a] = header.dims[a];
    }
    const Volume region = readVolumeRegions(file, format, raw, {box}).front();  // not caught: must not fail now
    require(region.dims == box.dims(), "readVolumeRegions gave a region of other dims than the box");
    for (int k = box.lo[2]; k < box.hi[2]; ++k)
        for (int j = box.lo[1]; j < box.hi[1]; ++j)
            for (int i = box.lo[0]; i < box.hi[0]; ++i)
                require(region.at(i - box.lo[0], j - box.lo[1], k - box.lo[2]) == whole.at(i, j, k),
                        "readVolumeRegions and readVolume disagree on a voxel");
}

}  // namespace ertvr::fuzz
