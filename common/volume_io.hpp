// Reading and writing volume files: raw, NRRD (attached or detached header; raw or gzip encoding),
// NIfTI-1 (.nii, .nii.gz) and, for reading, one 3-D dataset of an HDF5 file (volume_hdf5.hpp).
// Types uint8, int16, uint16, float32.
//
// Every failure throws VolumeError whose message names the file, the field and what was expected;
// a file whose size does not match its header is an error, never a short read.
#pragma once

#include "volume.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr {

class VolumeError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

enum class VolumeFormat { Auto, Raw, Nrrd, Nifti, Hdf5 };

// How a headerless raw file is laid out (given in the scene file).
struct RawLayout {
    std::array<int, 3> dims{0, 0, 0};
    VoxelType type = VoxelType::UInt8;
    bool bigEndian = false;
    std::uint64_t headerBytes = 0;  // bytes to skip before the data
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
};

// Detects the format from the extension (.nrrd, .nhdr, .nii, .nii.gz, .raw, .h5, .hdf5) and, where
// that is not conclusive, from the first bytes (the "NRRD" magic, a 348-byte NIfTI header, a gzip
// stream, the HDF5 signature).
VolumeFormat detectVolumeFormat(const std::filesystem::path& file);

// Reads a volume. `raw` is required for VolumeFormat::Raw and `dataset` (the path of a dataset, such
// as "/group/name") for VolumeFormat::Hdf5; each is ignored otherwise.
Volume readVolume(const std::filesystem::path& file, VolumeFormat format = VolumeFormat::Auto,
                  const std::optional<RawLayout>& raw = std::nullopt, const std::string& dataset = {});

// What a volume file's header says about its voxels.
struct VolumeHeader {
    std::array<int, 3> dims{};
    std::array<double, 3> spacing{1, 1, 1};
    VoxelType type = VoxelType::Float32;
};

// Reads only the header (for raw: takes the layout) and checks the data size against it as readVolume
// would, without reading the data; a gzip stream's decompressed size is checked only when it is read.
VolumeHeader readVolumeHeader(const std::filesystem::path& file, VolumeFormat format = VolumeFormat::Auto,
                              const std::optional<RawLayout>& raw = std::nullopt, const std::string& dataset = {});

// Reads the voxels of each box (boxes may overlap): result[i] has dims boxes[i].dims(), the file's
// spacing and exactly the values readVolume gives for those voxels. Holds the boxes plus about one z
// slice, never the whole volume: uncompressed raw and NRRD data are read run by run where the boxes
// lie; gzip NRRD and NIfTI are streamed once, slice by slice into every box that covers the slice, with
// readVolume's size and corruption checks; an HDF5 dataset is read one hyperslab per box (HDF5 reads
// only the chunks the box touches). A box that is empty or reaches outside the volume is an error
// naming it.
std::vector<Volume> readVolumeRegions(const std::filesystem::path& file, VolumeFormat format,
                                      const std::optional<RawLayout>& raw, const std::vector<VoxelBox>& boxes,
                                      const std::string& dataset = {});
// The same voxels in the file's type (float when a rescale the file asks for makes a value that is
// not one of that type): what the renderers read, a quarter of the memory of floats for uint8 data.
// readVolumeRegions converts these to floats.
std::vector<VoxelRegion> readVoxelRegions(const std::filesystem::path& file, VolumeFormat format,
                                          const std::optional<RawLayout>& raw, const std::vector<VoxelBox>& boxes,
                                          const std::string& dataset = {});
// The same, each box handed to sink (its index in boxes, its voxels) as soon as it is read, so a reader
// holds one box at a time (raw, uncompressed NRRD, HDF5) or the boxes across the current z slice (gzip
// NRRD and NIfTI, streamed once; a box is handed on after its last slice, before the stream's end is
// checked, so a caller must drop what it made when this throws).
using RegionSink = std::function<void(std::size_t, VoxelRegion&&)>;
void readVoxelRegions(const std::filesystem::path& file, VolumeFormat format, const std::optional<RawLayout>& raw,
                      const std::vector<VoxelBox>& boxes, const std::string& dataset, const RegionSink& sink);

struct NrrdWriteOptions {
    VoxelType type = VoxelType::Float32;
    bool gzip = false;
    bool detached = false;  // write FILE.nhdr + FILE.raw(.gz) instead of one .nrrd file
};
// Writes `volume` as NRRD, converting the values to options.type (rounded and clamped).
void writeNrrd(const Volume& volume, const std::filesystem::path& file, const NrrdWriteOptions& options = {});

// Writes `volume` as single-file NIfTI-1; gzip-compressed when the name ends in .nii.gz.
void writeNifti(const Volume& volume, const std::filesystem::path& file, VoxelType type = VoxelType::Float32);

// The summary `ertvr info` prints.
struct VolumeSummary {
    float min = 0, max = 0;
    double mean = 0;
    std::array<std::uint64_t, 16> histogram{};  // 16 equal bins over [min, max]
};
VolumeSummary summarizeVolume(const Volume& volume);
// The same summary of a file's volume without holding it as floats: integer voxels are counted value
// by value, z slab by z slab (64 MiB at most, gzip streams in one pass); float files are read whole.
VolumeSummary summarizeVolumeFile(const std::filesystem::path& file, VolumeFormat format = VolumeFormat::Auto,
                                  const std::optional<RawLayout>& raw = std::nullopt, const std::string& dataset = {});

}  // namespace ertvr
