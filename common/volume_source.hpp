// Turns a scene's volume section into a Volume: reads the file or runs the generator, then applies
// the scene's spacing override and value range mapping.
#pragma once

#include "scene.hpp"
#include "volume.hpp"

namespace ertvr {

Volume loadVolume(const VolumeSpec& spec);

}  // namespace ertvr
