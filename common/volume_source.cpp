#include "volume_source.hpp"

#include <algorithm>

namespace ertvr {

Volume loadVolume(const VolumeSpec& spec) {
    Volume volume = spec.generator ? generateVolume(*spec.generator) : readVolume(*spec.file, spec.format, spec.raw);
    if (spec.spacing) volume.spacing = *spec.spacing;
    if (spec.range) {
        const float lo = static_cast<float>((*spec.range)[0]);
        const float scale = static_cast<float>(1.0 / ((*spec.range)[1] - (*spec.range)[0]));
        for (float& v : volume.values) v = std::clamp((v - lo) * scale, 0.0f, 1.0f);
    }
    return volume;
}

}  // namespace ertvr
