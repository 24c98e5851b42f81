// One 3-D dataset of an HDF5 file, read through the HDF5 C library (the internal half of
// volume_io's HDF5 support; callers use readVolume and readVolumeRegions).
//
// HDF5 stores a dataset C order, the last dimension fastest: a dataset of shape (nz, ny, nx) is the
// volume of nx x ny x nz voxels, x fastest, as in every other format here. A box is read as one
// hyperslab, so HDF5 reads (and inflates) only the chunks the box touches, or only the box's runs of
// a contiguous dataset. HDF5's own error printing is silenced; every failure throws VolumeError
// naming the file and the dataset, with the reason from HDF5's error stack.
#pragma once

#include "volume.hpp"

#include <filesystem>
#include <memory>
#include <string>

namespace ertvr {

struct VolumeHeader;

class Hdf5Dataset {
public:
    // Opens `dataset` (a path such as "/group/name") of `file`, read-only, and checks it: rank 3, a
    // type of uint8, int16, uint16, float32 (float64 is read converted to float32), dims that fit an
    // int. Spacing comes from the attribute "spacing" (3 numbers, x y z) or, failing that,
    // "element_size_um" (3 numbers, z y x: the ImageJ / ilastik convention); 1 1 1 without either.
    Hdf5Dataset(const std::filesystem::path& file, const std::string& dataset);
    ~Hdf5Dataset();
    Hdf5Dataset(Hdf5Dataset&&) noexcept;
    Hdf5Dataset& operator=(Hdf5Dataset&&) noexcept;

    const VolumeHeader& header() const;
    // Reads the voxels of `box` (inside the volume) into `out`, x fastest, converted to `type` by HDF5.
    void read(const VoxelBox& box, VoxelType type, void* out) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Whether the file starts with the HDF5 signature (at 0, 512, 1024, ... as HDF5 allows a user block).
bool isHdf5File(const std::filesystem::path& file);

}  // namespace ertvr
