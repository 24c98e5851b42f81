// libFuzzer harness for the raw reader: the input's first 22 bytes are the layout a scene gives
// (dims 3 x i32, type u8 mod 4, big-endian u8 & 1, header bytes u64, all little-endian), the rest
// is the file, read through volume_file_check.hpp's check. The dims and header bytes take any value
// the RawLayout struct can hold, beyond what the scene parser allows.
#include "volume_file_check.hpp"

#include <cstdint>
#include <cstring>

namespace {

constexpr std::size_t kLayoutBytes = 22;

template <typename T>
T little(const std::uint8_t* bytes) {
    std::uint64_t value = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) value |= std::uint64_t(bytes[i]) << (8 * i);
    return static_cast<T>(value);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < kLayoutBytes) return 0;
    ertvr::RawLayout layout;
    for (int a = 0; a < 3; ++a) layout.dims[a] = little<std::int32_t>(data + 4 * a);
    layout.type = static_cast<ertvr::VoxelType>(data[12] % 4);
    layout.bigEndian = (data[13] & 1) != 0;
    layout.headerBytes = little<std::uint64_t>(data + 14);
    const auto file = ertvr::fuzz::fuzzFolder().write("input.raw", data + kLayoutBytes, size - kLayoutBytes);
    ertvr::fuzz::checkVolumeFile(file, ertvr::VolumeFormat::Raw, layout);
    return 0;
}
