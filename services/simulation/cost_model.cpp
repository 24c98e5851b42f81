#include "cost_model.hpp"

#include "block_grid.hpp"
#include "camera.hpp"
#include "process_stats.hpp"
#include "ray_caster.hpp"
#include "sequential_renderer.hpp"
#include "tile_compositor.hpp"
#include "transfer_function.hpp"
#include "volume_source.hpp"
#include "zmq_transport.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <thread>

namespace ertvr::sim {

std::int64_t CostModel::chargeNs(const service::WorkDone& work) const {
    return std::llround(sampleNs * static_cast<double>(work.samples) + rayNs * static_cast<double>(work.rays) +
                        pixelNs * static_cast<double>(work.pixelsComposited) +
                        messageNs * static_cast<double>(work.messages));
}

CostModel CostModel::parse(const std::string& text, const std::string& option) {
    CostModel model;
    char rest = 0;
    const int read = std::sscanf(text.c_str(), "%lf,%lf,%lf,%lf%c", &model.sampleNs, &model.rayNs, &model.pixelNs,
                                 &model.messageNs, &rest);
    const auto bad = [](double v) { return !std::isfinite(v) || v < 0; };
    // Three values and a fourth that failed to parse leave a comma behind: count them.
    const bool fourGiven = std::count(text.begin(), text.end(), ',') == 3;
    if ((read != 3 && read != 4) || (read == 3 && fourGiven) || bad(model.sampleNs) || bad(model.rayNs) ||
        bad(model.pixelNs) || bad(model.messageNs))
        throw std::invalid_argument(option + ": expected SAMPLE_NS,RAY_NS,PIXEL_NS[,MESSAGE_NS] (each >= 0), got '" +
                                    text + "'");
    return model;
}

std::string CostModel::describe() const {
    char text[160];
    std::snprintf(text, sizeof text, "%.2f ns per sample, %.1f ns per ray, %.2f ns per composited pixel, %.0f ns per message",
                  sampleNs, rayNs, pixelNs, messageNs);
    return text;
}

namespace {

double threadCpuNs() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

}  // namespace

Calibration calibrate(const Scene& scene, std::array<int, 3> blocks, int repeats) {
    const SequentialRenderer whole(scene, loadVolume(scene.volume), 1);
    const TransferFunction function(scene.transfer);
    const TransferTable table(function, scene.render.step);
    const RayCaster caster(whole.grid(), table, scene.render, whole.spacing());
    const CellGeometry geometry(whole.volumeDims(), scene.render.macrocellSize);
    const BlockGrid grid(geometry, whole.spacing(), blocks);
    const Camera camera = Camera::fromView(scene.camera, scene.camera.views.at(0),
                                           volumeBox(whole.volumeDims(), whole.spacing()), scene.image.width,
                                           scene.image.height);

    // One (samples, rays, ns) per block on screen, the fastest of `repeats` renders.
    struct Timed {
        double samples, rays, ns;
    };
    std::vector<Timed> timed;
    std::vector<SubImage> subimages(static_cast<std::size_t>(grid.count()));
    const std::vector<int> order = grid.frontToBack(camera);
    std::vector<PixelRect> footprints;
    for (int id : order) {
        const PixelRect rect = grid.footprint(id, camera);
        footprints.push_back(rect);
        if (rect.isEmpty()) continue;
        double best = std::numeric_limits<double>::infinity();
        RenderCounters counters;
        for (int i = 0; i < std::max(1, repeats); ++i) {
            const double before = threadCpuNs();
            counters = caster.render(whole.brick(), grid.block(id).cells, camera, rect, nullptr,
                                     subimages[static_cast<std::size_t>(id)], 1);
            best = std::min(best, threadCpuNs() - before);
        }
        if (counters.raysCast > 0)
            timed.push_back({static_cast<double>(counters.samples), static_cast<double>(counters.raysCast), best});
    }
    if (timed.empty()) throw std::runtime_error("calibration: no block of the scene is on screen at view 0");

    // Least squares of ns = a * samples + b * rays (normal equations), with b >= 0.
    double ss = 0, sr = 0, rr = 0, st = 0, rt = 0, total = 0, samples = 0;
    for (const Timed& t : timed) {
        ss += t.samples * t.samples;
        sr += t.samples * t.rays;
        rr += t.rays * t.rays;
        st += t.samples * t.ns;
        rt += t.rays * t.ns;
        total += t.ns;
        samples += t.samples;
    }
    Calibration result;
    CostModel& model = result.model;
    const double det = ss * rr - sr * sr;
    model.sampleNs = det > 0 ? (st * rr - rt * sr) / det : 0;
    model.rayNs = det > 0 ? (ss * rt - sr * st) / det : 0;
    if (model.rayNs < 0 || model.sampleNs <= 0) {
        model.rayNs = 0;
        model.sampleNs = samples > 0 ? total / samples : 0;
    }
    double fittedTotal = 0, weightedSquares = 0;
    for (const Timed& t : timed) {
        const double fitted = model.sampleNs * t.samples + model.rayNs * t.rays;
        fittedTotal += fitted;
        weightedSquares += (fitted - t.ns) * (fitted - t.ns) / t.ns;  // t.ns * ((fitted - t.ns) / t.ns)^2
    }
    result.blockRenders = static_cast<int>(timed.size());
    result.fitErrorTotal = (fittedTotal - total) / total;
    result.fitErrorWeighted = std::sqrt(weightedSquares / total);
    result.measuredMs = total / 1e6;

    // Compositing: the same subimages, front to back, into one tile holding the whole image.
    const PixelRect image{0, 0, scene.image.width, scene.image.height};
    double bestPixelNs = std::numeric_limits<double>::infinity();
    for (int i = 0; i < std::max(1, repeats); ++i) {
        TileCompositor tile(0, image, order, footprints);
        double pixels = 0;
        const double before = threadCpuNs();
        for (int id : order) {
            const SubImage& sub = subimages[static_cast<std::size_t>(id)];
            tile.accept(id, sub.rect, sub.pixels.data());
            pixels += static_cast<double>(sub.rect.area());
        }
        if (pixels > 0) bestPixelNs = std::min(bestPixelNs, (threadCpuNs() - before) / pixels);
    }
    model.pixelNs = std::isfinite(bestPixelNs) ? bestPixelNs : 0;
    return result;
}

double calibrateMessageNs(int messages, int repeats) {
    const service::Logger log("ertvr-calibrate", service::LogLevel::Warn);
    service::ZmqTransport server(log), client(log);
    std::string bound;
    (void)server.bindRouter("tcp://127.0.0.1:*", bound);
    const int dealer = client.connectDealer(bound);
    const PixelRect rect{0, 0, 16, 16};
    const std::vector<proto::Message> piece{
        proto::TransparencyRequest{1, 2, true, {{3, rect}}},
        proto::TransparencyReply{1, 2, {{3, rect, true}}, std::vector<float>(256, 0.5f)},
        proto::Subimage{1, 2, false, proto::PixelEncoding::Float32, {{3, rect}}, std::vector<float>(4 * 256, 0.25f)},
    };
    const auto exchange = [&](int count) {
        std::thread sender([&] {
            for (int i = 0; i < count; ++i) client.send(dealer, piece[static_cast<std::size_t>(i) % piece.size()]);
        });
        int received = 0;
        while (received < count && server.receive(std::chrono::seconds(10))) ++received;
        sender.join();
        if (received < count)
            throw std::runtime_error("message calibration: " + std::to_string(received) + " of " + std::to_string(count) +
                                     " messages arrived over loopback within 10 s of each other");
    };
    exchange(100);  // the connection's handshake and first allocations
    double best = std::numeric_limits<double>::infinity();
    for (int r = 0; r < std::max(1, repeats); ++r) {
        const double before = service::cpuMilliseconds();
        exchange(messages);
        best = std::min(best, (service::cpuMilliseconds() - before) * 1e6 / (2.0 * messages));
    }
    return best;
}

}  // namespace ertvr::sim
