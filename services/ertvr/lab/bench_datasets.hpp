// The data sets the benchmarks run (`ertvr bench`, with and without --simulate), each with the
// paper's data set it stands for, and the ring of viewpoints the paper averages over.
#pragma once

#include "scene.hpp"

#include <string>
#include <vector>

namespace ertvr::cli {

struct Dataset {
    std::string name, scene, paper;
    int size = 0;  // generated volumes: overrides the scene's size
};

extern const std::vector<Dataset> kDatasets;

// The data set named `name`; throws std::invalid_argument naming `option` for an unknown one.
const Dataset& findDataset(const std::string& name, const std::string& option);

// The scene with its camera replaced by a ring of `views` viewpoints at the first view's elevation,
// as the paper rotates the viewpoint around the object.
Scene ringScene(const Dataset& d, int views);

}  // namespace ertvr::cli
