// libFuzzer harness for the NRRD reader: the input is an NRRD file (attached data, or a detached
// header that names data.raw or data.raw.gz beside it), read through volume_file_check.hpp's check.
// The file has no extension, so format detection from its first bytes runs too.
#include "volume_file_check.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto file = ertvr::fuzz::fuzzFolder().write("input", data, size);
    try {
        ertvr::detectVolumeFormat(file);
    } catch (const ertvr::VolumeError&) {
    }
    ertvr::fuzz::checkVolumeFile(file, ertvr::VolumeFormat::Nrrd);
    return 0;
}
