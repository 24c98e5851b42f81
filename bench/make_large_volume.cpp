// Writes the large-volume benchmark's input (bench/large-volume.py compiles and runs this): an
// N x N x N uint8 dataset "/volume" in an HDF5 file, chunked (C x C x C) and optionally
// gzip-compressed, z slab by z slab, so the writer holds one slab (N x N x C bytes), never the volume.
//
// The voxels are a lattice of soft blobs (the product of three 1-D bump profiles, one period every
// N / 8 voxels) with a slow ramp along z: structure at every block, empty space between the blobs for
// the empty-space skipping, and values over the whole uint8 range.
//
//   make_large_volume FILE N CHUNK GZIP_LEVEL
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& what) {
    std::fprintf(stderr, "make_large_volume: %s\n", what.c_str());
    std::exit(1);
}

void check(herr_t rc, const char* what) {
    if (rc < 0) die(std::string(what) + " failed");
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5) die("usage: make_large_volume FILE N CHUNK GZIP_LEVEL");
    const std::string file = argv[1];
    const hsize_t n = std::strtoull(argv[2], nullptr, 10), chunk = std::strtoull(argv[3], nullptr, 10);
    const int gzip = std::atoi(argv[4]);
    if (n < 8 || chunk < 1 || n % chunk != 0) die("N must be at least 8 and a multiple of CHUNK");

    // bump(t) in [0, 1]: one soft blob per period of n / 8 voxels, zero over a third of the period.
    std::vector<float> bump(n);
    const double period = static_cast<double>(n) / 8.0;
    for (hsize_t i = 0; i < n; ++i) {
        const double phase = std::fmod(static_cast<double>(i) + 0.5, period) / period;  // [0, 1)
        const double d = std::abs(phase - 0.5) * 3.0;                                  // 0 at the centre
        bump[i] = static_cast<float>(d < 1.0 ? 0.5 + 0.5 * std::cos(M_PI * d) : 0.0);
    }

    const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    check(f, "H5Fcreate");
    const hsize_t shape[3] = {n, n, n}, chunkShape[3] = {chunk, chunk, chunk};
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    check(H5Pset_chunk(create, 3, chunkShape), "H5Pset_chunk");
    if (gzip > 0) check(H5Pset_deflate(create, static_cast<unsigned>(gzip)), "H5Pset_deflate");
    const hid_t space = H5Screate_simple(3, shape, nullptr);
    const hid_t d = H5Dcreate2(f, "/volume", H5T_STD_U8LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
    check(d, "H5Dcreate2");

    // One z slab of whole chunks at a time: every chunk is written once, complete.
    std::vector<std::uint8_t> slab(n * n * chunk);
    const hsize_t count[3] = {chunk, n, n};
    const hid_t memory = H5Screate_simple(3, count, nullptr);
    for (hsize_t z0 = 0; z0 < n; z0 += chunk) {
        for (hsize_t dz = 0; dz < chunk; ++dz) {
            const hsize_t z = z0 + dz;
            const float ramp = 0.55f + 0.45f * static_cast<float>(z) / static_cast<float>(n - 1);
            const float bz = bump[z] * ramp * 255.0f;
            for (hsize_t y = 0; y < n; ++y) {
                const float byz = bz * bump[y];
                std::uint8_t* row = &slab[(dz * n + y) * n];
                for (hsize_t x = 0; x < n; ++x) row[x] = static_cast<std::uint8_t>(byz * bump[x] + 0.5f);
            }
        }
        const hsize_t start[3] = {z0, 0, 0};
        check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr), "H5Sselect_hyperslab");
        check(H5Dwrite(d, H5T_NATIVE_UINT8, memory, space, H5P_DEFAULT, slab.data()), "H5Dwrite");
        std::fprintf(stderr, "\rmake_large_volume: %llu / %llu slices", static_cast<unsigned long long>(z0 + chunk),
                     static_cast<unsigned long long>(n));
    }
    std::fprintf(stderr, "\n");
    H5Sclose(memory);
    H5Dclose(d);
    H5Sclose(space);
    H5Pclose(create);
    check(H5Fclose(f), "H5Fclose");
    return 0;
}
