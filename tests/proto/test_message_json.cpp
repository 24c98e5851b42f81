// The finish messages' stats, as the stats file shows them: every field under its snake_case name.
// The messages are the shared samples (sample_messages.hpp), every field away from its default.
#include "message_json.hpp"
#include "sample_messages.hpp"

#include <catch2/catch.hpp>

#include <string>

using namespace ertvr::proto;
using ertvr::test::sampleOf;

TEST_CASE("A renderer's finish reaches the stats with every field, the counters flattened and the traffic by type") {
    const RendererFinish f = sampleOf<RendererFinish>();
    REQUIRE(f.traffic.size() == 2);
    const nlohmann::json j = statsJson(f);
    CHECK(j.at("rank") == f.rank);
    CHECK(j.at("samples") == f.counters.samples);
    CHECK(j.at("gradient_evaluations") == f.counters.gradientEvaluations);
    CHECK(j.at("render_ms") == f.renderMs);
    CHECK(j.at("blocks_culled") == f.blocksCulled);
    CHECK(j.at("bytes_sent") == f.bytesSent);
    CHECK(j.at("idle_ms") == f.idleMs);
    CHECK(j.at("sent").at(std::string(typeName(f.traffic[0].type))) ==
          nlohmann::json{{"messages", f.traffic[0].messages}, {"bytes", f.traffic[0].bytes}});
    CHECK(j.at("sent").at(std::string(typeName(f.traffic[1].type))).at("messages") == f.traffic[1].messages);
    CHECK_FALSE(j.contains("frame_id"));
    CHECK_FALSE(j.contains("counters"));
    // 6 counters, sent, and the 12 other fields but the frame id.
    CHECK(j.size() == 6 + 1 + 12);
}

TEST_CASE("A compositor's finish reaches the stats with its traffic as received") {
    const CompositorFinish f = sampleOf<CompositorFinish>();
    REQUIRE(f.traffic.size() == 1);
    const nlohmann::json j = statsJson(f);
    CHECK(j.at("requests_held") == f.requestsHeld);
    CHECK(j.at("staleness_count") == f.stalenessCount);
    CHECK(j.at("transparency_requests_served") == f.transparencyRequestsServed);
    CHECK(j.at("received").at(std::string(typeName(f.traffic[0].type))).at("bytes") == f.traffic[0].bytes);
    CHECK_FALSE(j.contains("sent"));
    CHECK(j.size() == 13);  // 12 fields but the frame id and traffic, and received
}
