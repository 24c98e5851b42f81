// Writes the HDF5 files of the HDF5 bad-input rows (bad_input_cases.cmake) into the folder given, with
// the scenes that name them: made through the HDF5 library at test time rather than kept as binary
// files, so what each one holds is readable here.
#include "../common/hdf5_fixtures.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using ertvr::test::Hdf5WriteOptions;
using ertvr::test::writeHdf5;

namespace {

void writeScene(const fs::path& file, const std::string& volume, const std::string& dataset) {
    std::ofstream(file) << R"({"volume": {"file": ")" << volume << R"(", "dataset": ")" << dataset
                        << R"("}, "transfer_function": {"points": [{"value": 1, "color": [1, 1, 1], "opacity": 0.5}]},)"
                        << R"( "camera": {"orbit": {"azimuth": 0}}})"
                        << "\n";
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_hdf5_inputs FOLDER\n");
        return 2;
    }
    try {
        const fs::path dir = argv[1];
        fs::create_directories(dir);
        const std::vector<float> voxels(8 * 8 * 8, 100.0f);
        Hdf5WriteOptions chunked;
        chunked.chunk = std::array<hsize_t, 3>{4, 4, 4};
        chunked.gzip = 6;
        writeHdf5(dir / "volume.h5", "/scans/ct", {8, 8, 8}, voxels, chunked);
        writeScene(dir / "missing-dataset.json", "volume.h5", "/scans/missing");

        Hdf5WriteOptions int32;
        int32.fileType = H5T_STD_I32LE;
        writeHdf5(dir / "int32.h5", "/v", {8, 8, 8}, voxels, int32);
        writeHdf5(dir / "rank2.h5", "/v", {8, 64}, voxels);

        // Contiguous float data cut in half: the file ends inside the dataset.
        Hdf5WriteOptions floats;
        floats.fileType = H5T_IEEE_F32LE;
        writeHdf5(dir / "truncated.h5", "/v", {32, 32, 32}, std::vector<float>(32 * 32 * 32, 1.0f), floats);
        fs::resize_file(dir / "truncated.h5", fs::file_size(dir / "truncated.h5") / 2);
        writeScene(dir / "truncated.json", "truncated.h5", "/v");

        std::ofstream(dir / "not-hdf5.h5") << "plain text, not HDF5\n";
        writeScene(dir / "not-hdf5.json", "not-hdf5.h5", "/v");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "make_hdf5_inputs: %s\n", e.what());
        return 1;
    }
    return 0;
}
