#include "bench_datasets.hpp"

#include <algorithm>
#include <stdexcept>

namespace ertvr::cli {

const std::vector<Dataset> kDatasets{
    {"hydrogen-256", "deploy/scenes/hydrogen.json", "D3", 256},
    {"hydrogen-512", "deploy/scenes/hydrogen.json", "D3", 512},
    {"ct-head", "deploy/scenes/ct-head.json", "D1", 0},
    {"chest-ct", "deploy/scenes/chest-ct.json", "D2", 0},
    {"big-head", "deploy/scenes/big-head.json", "D4", 0},
};

const Dataset& findDataset(const std::string& name, const std::string& option) {
    const auto found = std::find_if(kDatasets.begin(), kDatasets.end(), [&](const Dataset& d) { return d.name == name; });
    if (found == kDatasets.end()) throw std::invalid_argument(option + ": unknown data set '" + name + "'");
    return *found;
}

Scene ringScene(const Dataset& d, int views) {
    const Scene original = loadScene(d.scene);
    nlohmann::json json = original.echo;
    const double elevation = original.camera.views.front().elevationDeg;
    const double azimuth = original.camera.views.front().azimuthDeg;
    for (const char* key : {"orbit", "look_at", "views", "ring"}) json["camera"].erase(key);
    json["camera"]["ring"] = {{"count", views}, {"elevation", elevation}, {"azimuth_start", azimuth}};
    if (d.size > 0) json["volume"]["size"] = d.size;
    Scene scene = parseScene(json, original.source.parent_path(), original.source.string());
    scene.source = original.source;
    return scene;
}

}  // namespace ertvr::cli
