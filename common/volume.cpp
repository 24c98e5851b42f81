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

VoxelRegion::VoxelRegion(Volume&& volume)
    : dims(volume.dims), spacing(volume.spacing), sourceType(volume.sourceType), values(std::move(volume.values)) {}

Volume toVolume(VoxelRegion&& region) {
    Volume volume;
    volume.dims = region.dims;
    volume.spacing = region.spacing;
    volume.sourceType = region.sourceType;
    if (auto* floats = std::get_if<std::vector<float>>(&region.values)) {
        volume.values = std::move(*floats);
    } else {
        std::visit([&](const auto& stored) { volume.values.assign(stored.begin(), stored.end()); }, region.values);
    }
    region = VoxelRegion();
    return volume;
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
