// The ready schedule's --ready-wait, in process through SimulatedCluster as `ertvr simulate` runs it:
// with a wait longer than any reply takes, every block's transparency is exact and N is the sequential
// N; with no wait at all, renderers force their front-most block whenever no reply is in, rendering
// with transparency that is only an upper bound: N may grow, the image stays within the ERT bound,
// and each (block, tile) still gets one reply.
#include "sim_fixture.hpp"

#include "simulated_cluster.hpp"

using namespace ertvr;
using namespace ertvr::test::simfix;

namespace {

launcher::Frame simulateFrame(const Scene& scene, int readyWaitMs) {
    sim::VirtualNetwork network(sim::NetworkModel{}, sim::CostModel{});
    sim::SimulatedCluster cluster(network, 3, 2, service::LogLevel::Error);
    service::Logger log("launcher", service::LogLevel::Error);
    launcher::Options d;
    d.frame.schedule = proto::Schedule::Ready;
    d.frame.readyWaitMs = static_cast<std::uint32_t>(readyWaitMs);
    d.blocks = {4, 4, 3};
    d.tiles = {6, 5};
    launcher::Frame frame;
    {
        launcher::Launcher launcher(scene, {cluster.rendererEndpoints(), cluster.compositorEndpoints()}, d, log,
                                          cluster.launcherTransport());
        frame = launcher.render(0);
    }
    cluster.finish();
    CHECK(cluster.failures().empty());
    return frame;
}

std::uint64_t blocksDone(const nlohmann::json& frame) {
    return sumOver(frame, "renderers", "blocks_rendered") + sumOver(frame, "renderers", "blocks_culled");
}

}  // namespace

TEST_CASE("ready-wait: waiting long enough renders every block exact, with the sequential N", "[simulation][ready-wait]") {
    const Scene scene = noiseScene();
    const FrameResult seq = sequential(scene, 0);
    const launcher::Frame f = simulateFrame(scene, 1000);
    CHECK(statsOf(f).at("blocks_stale").get<std::uint64_t>() == 0);
    CHECK(statsOf(f).at("blocks_exact").get<std::uint64_t>() == blocksDone(statsOf(f)));
    // One request per piece, each served once.
    CHECK(sumOver(statsOf(f), "renderers", "transparency_requests") ==
          sumOver(statsOf(f), "compositors", "transparency_requests_served"));
    CHECK(statsOf(f).at("staleness_mean").get<double>() == Approx(0.0).margin(1e-6));
    CHECK(static_cast<double>(f.samples) == Approx(static_cast<double>(seq.counters.samples)).epsilon(1e-3));
    CHECK(maxDifference(f.image, seq.image) <= bound(proto::ErtMode::Global));
}

TEST_CASE("ready-wait 0 forces blocks: stale transparency, more requests, the same pieces, the image within the bound",
          "[simulation][ready-wait]") {
    const Scene scene = noiseScene();
    const FrameResult seq = sequential(scene, 0);
    const launcher::Frame waited = simulateFrame(scene, 1000);
    const launcher::Frame forced = simulateFrame(scene, 0);
    const std::uint64_t pieces = sumOver(statsOf(waited), "renderers", "transparency_requests");
    CHECK(statsOf(forced).at("blocks_stale").get<std::uint64_t>() > 0);
    CHECK(statsOf(forced).at("blocks_exact").get<std::uint64_t>() + statsOf(forced).at("blocks_stale").get<std::uint64_t>() ==
          blocksDone(statsOf(forced)));
    CHECK(blocksDone(statsOf(forced)) == blocksDone(statsOf(waited)));
    // The forced blocks' pieces were asked for twice, but each was answered once.
    CHECK(sumOver(statsOf(forced), "renderers", "transparency_requests") > pieces);
    CHECK(sumOver(statsOf(forced), "compositors", "transparency_requests_served") == pieces);
    // Forced transparency is never below the exact one: no sample is lost, and none is darker.
    CHECK(statsOf(forced).at("staleness_mean").get<double>() >= -1e-6);
    CHECK(static_cast<double>(forced.samples) >= 0.999 * static_cast<double>(waited.samples));
    CHECK(maxDifference(forced.image, seq.image) <= bound(proto::ErtMode::Global));
}

TEST_CASE("ready-wait: the same forced run twice gives the same image, N and traffic", "[simulation][ready-wait]") {
    const Scene scene = noiseScene();
    const launcher::Frame a = simulateFrame(scene, 0), b = simulateFrame(scene, 0);
    CHECK(maxDifference(a.image, b.image) == 0.0);
    CHECK(a.samples == b.samples);
    CHECK(sumOver(statsOf(a), "renderers", "transparency_requests") == sumOver(statsOf(b), "renderers", "transparency_requests"));
    CHECK(statsOf(a).at("blocks_stale") == statsOf(b).at("blocks_stale"));
    CHECK(a.wallMs == b.wallMs);
}
