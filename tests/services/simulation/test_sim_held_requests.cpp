// Held requests, in process: under the ready schedule every renderer asks for each (block, tile) at
// the frame's start with holdUntilReady; a compositor answers a held request once the block is ready
// for the tile, and a renderer that stops waiting (--ready-wait) asks again to be answered at once,
// which replaces the held request. Whichever way, each (block, tile) gets exactly one reply.
#include "sim_fixture.hpp"

#include <map>
#include <tuple>

using namespace ertvr;
using namespace ertvr::test::simfix;

namespace {

struct PieceTraffic {
    int held = 0, immediate = 0, replies = 0, exactReplies = 0;
};

// By (renderer, block, tile): what that renderer asked for and was answered, from its transport.
std::map<std::tuple<int, std::uint32_t, std::uint32_t>, PieceTraffic> pieceTraffic(Simulation& s, int renderers) {
    std::map<std::tuple<int, std::uint32_t, std::uint32_t>, PieceTraffic> out;
    for (int r = 0; r < renderers; ++r) {
        for (const proto::TransparencyRequest& q : s.cluster().renderer(r).sentOf<proto::TransparencyRequest>())
            for (const proto::TilePiece& piece : q.pieces) {
                PieceTraffic& p = out[{r, q.blockId, piece.tileId}];
                ++(q.holdUntilReady ? p.held : p.immediate);
                CHECK(p.held == 1);  // the held request comes first, once
            }
        for (const proto::TransparencyReply& a : s.cluster().renderer(r).receivedOf<proto::TransparencyReply>())
            for (const proto::TransparencyReply::Piece& piece : a.pieces) {
                PieceTraffic& p = out[{r, a.blockId, piece.tileId}];
                ++p.replies;
                p.exactReplies += piece.exact;
            }
    }
    return out;
}

}  // namespace

TEST_CASE("held requests: each (block, tile) gets one reply, answered when ready or replaced by an immediate request",
          "[simulation][held]") {
    const Scene scene = noiseScene();
    const FrameResult seq = sequential(scene, 0);
    for (const int readyWaitMs : {1000, 0}) {
        INFO("--ready-wait " << readyWaitMs);
        Config config;
        config.frame.readyWaitMs = readyWaitMs;
        Simulation s(scene, config);
        const launcher::Frame frame = s.render(0);
        const auto traffic = pieceTraffic(s, config.renderers);
        REQUIRE(!traffic.empty());
        int replaced = 0, wrongReplies = 0, notHeld = 0, exact = 0;
        for (const auto& [key, p] : traffic) {
            wrongReplies += p.replies != 1;
            notHeld += p.held != 1;
            replaced += p.immediate;
            exact += p.exactReplies;
            CHECK(p.immediate <= 1);  // forced once per block: never a second immediate request
        }
        CHECK(wrongReplies == 0);
        CHECK(notHeld == 0);
        // The compositors' side: as many pieces answered as asked for, and served as many; a reply
        // holds one block's pieces for one renderer, so there are fewer replies than pieces.
        std::size_t repliesSent = 0, piecesSent = 0;
        for (int c = 0; c < config.compositors; ++c)
            for (const proto::TransparencyReply& a : s.cluster().compositor(c).sentOf<proto::TransparencyReply>()) {
                ++repliesSent;
                piecesSent += a.pieces.size();
            }
        CHECK(piecesSent == traffic.size());
        CHECK(repliesSent < piecesSent);
        CHECK(sumOver(statsOf(frame), "compositors", "transparency_requests_served") == traffic.size());
        CHECK(sumOver(statsOf(frame), "renderers", "transparency_requests") == traffic.size() + static_cast<std::size_t>(replaced));
        if (readyWaitMs == 1000) {
            // Nobody stops waiting: no request replaced, every reply exact, the sequential N.
            CHECK(replaced == 0);
            CHECK(exact == static_cast<int>(traffic.size()));
            CHECK(statsOf(frame).at("blocks_stale").get<std::uint64_t>() == 0);
            CHECK(static_cast<double>(frame.samples) == Approx(static_cast<double>(seq.counters.samples)).epsilon(1e-3));
        } else {
            // Renderers force their front-most block at once whenever no reply is in: some held
            // requests are replaced, and their reply is the transparency as it stood.
            CHECK(replaced > 0);
            CHECK(static_cast<double>(frame.samples) >= 0.999 * static_cast<double>(seq.counters.samples));
        }
        CHECK(maxDifference(frame.image, seq.image) <= bound(config.frame.ert));
        CHECK(s.stop().empty());
    }
}
