#include "sequential_renderer.hpp"

#include <chrono>

namespace ertvr {

Image imageFromSubImage(const SubImage& sub, int width, int height) {
    Image image(width, height);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            float* p = image.at(x, y);
            const bool inside = x >= sub.rect.x0 && x < sub.rect.x1 && y >= sub.rect.y0 && y < sub.rect.y1;
            if (!inside) continue;  // (0, 0, 0, alpha 0)
            const float* s = sub.at(x, y);
            p[0] = s[0];
            p[1] = s[1];
            p[2] = s[2];
            p[3] = 1.0f - s[3];
        }
    return image;
}

SequentialRenderer::SequentialRenderer(const Scene& scene, Volume volume, int threads)
    : scene_(scene),
      dims_(volume.dims),
      spacing_(volume.spacing),
      threads_(threads),
      function_(scene.transfer),
      table_(function_, scene.render.step),
      grid_(volume.dims, scene.render.macrocellSize) {
    const int ghost = scene.render.shading.enabled ? 2 : 1;
    brick_ = Brick::extract(volume, {0, 0, 0}, volume.dims, ghost);
    grid_.computeRanges(brick_, grid_.all());
    grid_.classify(table_, scene.render.emptySpaceSkipping);
    caster_ = std::make_unique<RayCaster>(grid_, table_, scene.render, spacing_);
}

FrameResult SequentialRenderer::render(int viewIndex) const {
    const Box box = volumeBox(dims_, spacing_);
    const Camera camera = Camera::fromView(scene_.camera, scene_.camera.views.at(static_cast<std::size_t>(viewIndex)),
                                           box, scene_.image.width, scene_.image.height);
    const PixelRect rect{0, 0, scene_.image.width, scene_.image.height};
    SubImage sub;
    FrameResult result;
    result.view = viewIndex;
    const auto start = std::chrono::steady_clock::now();
    result.counters = caster_->render(brick_, grid_.all(), camera, rect, nullptr, sub, threads_);
    result.wallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    result.image = imageFromSubImage(sub, scene_.image.width, scene_.image.height);
    return result;
}

}  // namespace ertvr
