// The viewer page's files (services/ertvr/viewer/), embedded in the binary at build time by
// embed_viewer.cmake, so `ertvr serve` needs no install folder and the page no build step.
#pragma once

#include <cstddef>
#include <string_view>

namespace ertvr::cli {

struct ViewerAsset {
    std::string_view path;  // "/index.html", "/viewer.js", ...
    std::string_view contentType;
    const unsigned char* data;
    std::size_t size;
};

// The asset served at `path` ("/" is "/index.html"), or null.
const ViewerAsset* findViewerAsset(std::string_view path);

}  // namespace ertvr::cli
