#include "volume.hpp"

namespace ertvr {

std::string_view toString(VoxelType type) {
    switch (type) {
        case VoxelType::UInt8: return "uint8";
        case VoxelType::Int16: return "int16";
        case VoxelType::UInt16: return "uint16";
        case VoxelType::Float32: return "float32";
    }
    return "unknown";
}

std::size_t voxelSize(VoxelType type) {
    switch (type) {
        case VoxelType::UInt8: return 1;
        case VoxelType::Int16:
        case VoxelType::UInt16: return 2;
        case VoxelType::Float32: return 4;
    }
    return 0;
}

}  // namespace ertvr
