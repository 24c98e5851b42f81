// Writes HDF5 files through the HDF5 C library, as a simulation or an imaging pipeline would: the
// tests' HDF5 volumes (tests/common/test_volume_hdf5.cpp, tests/services/test_hdf5_render.cpp) and the
// bad files of the bad-input rows (tests/services/make_hdf5_inputs.cpp).
#pragma once

#include "volume.hpp"

#include <hdf5.h>

#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ertvr::test {

struct Hdf5WriteOptions {
    hid_t fileType = H5T_STD_U8LE;            // the type stored in the file
    std::optional<std::array<hsize_t, 3>> chunk;  // chunk shape (z, y, x); contiguous without one
    int gzip = 0;                             // deflate level (chunked only); 0: no filter
    // Written as the attribute "spacing" (x, y, z), or "element_size_um" (z, y, x) when umOrder is set.
    std::optional<std::array<double, 3>> spacing;
    bool umOrder = false;
};

inline void check(herr_t rc, const char* what) {
    if (rc < 0) throw std::runtime_error(std::string("HDF5 test writer: ") + what + " failed");
}

// Creates `dataset` (groups on the way included) of shape `shape` (slowest first) from `values`
// (converted by HDF5 from float to options.fileType).
inline void writeHdf5(const std::filesystem::path& file, const std::string& dataset, const std::vector<hsize_t>& shape,
                      const std::vector<float>& values, const Hdf5WriteOptions& options = {}) {
    const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    check(f, "H5Fcreate");
    const hid_t links = H5Pcreate(H5P_LINK_CREATE);
    check(H5Pset_create_intermediate_group(links, 1), "H5Pset_create_intermediate_group");
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    if (options.chunk) {
        check(H5Pset_chunk(create, 3, options.chunk->data()), "H5Pset_chunk");
        if (options.gzip > 0) check(H5Pset_deflate(create, static_cast<unsigned>(options.gzip)), "H5Pset_deflate");
    }
    const hid_t space = H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr);
    const hid_t d = H5Dcreate2(f, dataset.c_str(), options.fileType, space, links, create, H5P_DEFAULT);
    check(d, "H5Dcreate2");
    check(H5Dwrite(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite");
    if (options.spacing) {
        std::array<double, 3> s = *options.spacing;
        if (options.umOrder) std::swap(s[0], s[2]);
        const hsize_t three = 3;
        const hid_t attrSpace = H5Screate_simple(1, &three, nullptr);
        const hid_t a = H5Acreate2(d, options.umOrder ? "element_size_um" : "spacing", H5T_IEEE_F64LE, attrSpace,
                                   H5P_DEFAULT, H5P_DEFAULT);
        check(H5Awrite(a, H5T_NATIVE_DOUBLE, s.data()), "H5Awrite");
        H5Aclose(a);
        H5Sclose(attrSpace);
    }
    H5Dclose(d);
    H5Sclose(space);
    H5Pclose(create);
    H5Pclose(links);
    check(H5Fclose(f), "H5Fclose");
}

// A volume as a dataset of shape (nz, ny, nx).
inline void writeHdf5(const std::filesystem::path& file, const std::string& dataset, const Volume& volume,
                      const Hdf5WriteOptions& options = {}) {
    writeHdf5(file, dataset,
              {static_cast<hsize_t>(volume.dims[2]), static_cast<hsize_t>(volume.dims[1]),
               static_cast<hsize_t>(volume.dims[0])},
              volume.values, options);
}

}  // namespace ertvr::test
