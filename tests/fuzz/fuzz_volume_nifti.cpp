// libFuzzer harness for the NIfTI-1 reader: the input is a .nii file, plain or gzip-compressed,
// read through volume_file_check.hpp's check. The file has no extension, so format detection from
// its first bytes (including the look inside a gzip stream) runs too.
#include "volume_file_check.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto file = ertvr::fuzz::fuzzFolder().write("input", data, size);
    try {
        ertvr::detectVolumeFormat(file);
    } catch (const ertvr::VolumeError&) {
    }
    ertvr::fuzz::checkVolumeFile(file, ertvr::VolumeFormat::Nifti);
    return 0;
}
