// The finish messages' stats, as the stats file shows them: every field under its snake_case name.
#include "message_json.hpp"

#include <catch2/catch.hpp>

using namespace ertvr::proto;

TEST_CASE("A renderer's finish reaches the stats with every field, the counters flattened and the traffic by type") {
    RendererFinish f;
    f.frameId = 7;
    f.rank = 3;
    f.counters.samples = 1000;
    f.counters.gradientEvaluations = 11;
    f.renderMs = 12.5;
    f.blocksCulled = 4;
    f.bytesSent = 123456;
    f.traffic = {{MessageType::Subimage, 9, 4096}, {MessageType::TransparencyRequest, 5, 145}};
    f.idleMs = 0.25;
    const nlohmann::json j = statsJson(f);
    CHECK(j.at("rank") == 3);
    CHECK(j.at("samples") == 1000);
    CHECK(j.at("gradient_evaluations") == 11);
    CHECK(j.at("render_ms") == 12.5);
    CHECK(j.at("blocks_culled") == 4);
    CHECK(j.at("bytes_sent") == 123456);
    CHECK(j.at("idle_ms") == 0.25);
    CHECK(j.at("sent").at("subimage") == nlohmann::json{{"messages", 9}, {"bytes", 4096}});
    CHECK(j.at("sent").at("transparency_request").at("messages") == 5);
    CHECK_FALSE(j.contains("frame_id"));
    CHECK_FALSE(j.contains("counters"));
    // 6 counters, sent, and the 12 other fields but the frame id.
    CHECK(j.size() == 6 + 1 + 12);
}

TEST_CASE("A compositor's finish reaches the stats with its traffic as received") {
    CompositorFinish f;
    f.rank = 1;
    f.requestsHeld = 17;
    f.stalenessCount = 2;
    f.traffic = {{MessageType::Subimage, 40, 1 << 20}};
    const nlohmann::json j = statsJson(f);
    CHECK(j.at("requests_held") == 17);
    CHECK(j.at("staleness_count") == 2);
    CHECK(j.at("transparency_requests_served") == 0);
    CHECK(j.at("received").at("subimage").at("bytes") == 1 << 20);
    CHECK_FALSE(j.contains("sent"));
    CHECK(j.size() == 13);  // 12 fields but the frame id and traffic, and received
}
