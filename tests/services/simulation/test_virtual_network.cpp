// The discrete-event clock: what a message and a piece of work cost in virtual time, by the models'
// own arithmetic, and that a simulated transport carries the protocol's messages between processes.
#include "simulated_transport.hpp"
#include "virtual_network.hpp"

#include <catch2/catch.hpp>

#include <thread>

using namespace ertvr;
using namespace ertvr::sim;

namespace {

// 1 us latency and 1 GB/s: a message of B bytes takes 1000 + B ns on each interface.
const NetworkModel kNetwork{1, 1};
const CostModel kCosts{10, 100, 1};  // ns per sample, per ray, per composited pixel

Envelope bytes(std::size_t n) { return {0, "", std::vector<std::uint8_t>(n, 7)}; }

}  // namespace

TEST_CASE("a message arrives after latency plus size over bandwidth", "[simulation]") {
    VirtualNetwork net(kNetwork, kCosts);
    const int a = net.addNode("a"), b = net.addNode("b");
    net.enter(a);
    SimTime arrived = -1;
    std::size_t size = 0;
    std::thread receiver([&] {
        net.enter(b);
        const auto e = net.receive(b, 1'000'000);
        arrived = net.now(b);
        size = e ? e->bytes.size() : 0;
        net.leave(b);
    });
    net.post(a, b, bytes(5000));
    REQUIRE(net.awaitOthers(a));
    receiver.join();
    CHECK(size == 5000);
    CHECK(arrived == 1000 + 5000);  // cut through: the latency, then the bytes at the receiver's rate
    CHECK(net.stats(b).messagesIn == 1);
    CHECK(net.stats(a).bytesOut == 5000);
}

TEST_CASE("a receiver that gets two messages at once takes them one after the other", "[simulation]") {
    VirtualNetwork net(kNetwork, kCosts);
    const int a = net.addNode("a"), b = net.addNode("b"), c = net.addNode("c");
    net.enter(a);
    std::vector<SimTime> arrivals;
    std::thread receiver([&] {
        net.enter(c);
        for (int i = 0; i < 2; ++i)
            if (net.receive(c, 1'000'000)) arrivals.push_back(net.now(c));
        net.leave(c);
    });
    std::thread otherSender([&] {
        net.enter(b);
        net.post(b, c, bytes(4000));
        net.leave(b);
    });
    net.post(a, c, bytes(4000));  // both at time 0
    REQUIRE(net.awaitOthers(a));
    receiver.join();
    otherSender.join();
    REQUIRE(arrivals.size() == 2);
    CHECK(arrivals[0] == 1000 + 4000);
    CHECK(arrivals[1] == 1000 + 4000 + 4000);  // waited for the first to finish at c's interface
    CHECK(net.stats(c).contentionMs == Approx(4000 / 1e6));
}

TEST_CASE("work is charged by the cost model, and processes sharing one core take turns", "[simulation]") {
    const service::WorkDone work{1000, 10, 0};  // 10 * 1000 + 100 * 10 = 11000 ns
    CHECK(kCosts.chargeNs(work) == 11000);
    for (int cores : {0, 1}) {
        VirtualNetwork net(kNetwork, kCosts, cores);
        const int a = net.addNode("a"), b = net.addNode("b");
        net.enter(a);
        SimTime bDone = -1;
        std::thread other([&] {
            net.enter(b);
            net.charge(b, work);
            bDone = net.now(b);
            net.leave(b);
        });
        net.charge(a, work);
        const SimTime aDone = net.now(a);
        REQUIRE(net.awaitOthers(a));
        other.join();
        CHECK(aDone == 11000);  // the first to ask gets the core (a ran first, at time 0)
        CHECK(bDone == (cores == 1 ? 22000 : 11000));
        CHECK(net.stats(b).busyMs == Approx(0.011));
    }
}

TEST_CASE("a receive with nothing to come times out on the virtual clock", "[simulation]") {
    VirtualNetwork net(kNetwork, kCosts);
    const int a = net.addNode("a");
    net.enter(a);
    CHECK_FALSE(net.receive(a, 250'000).has_value());
    CHECK(net.now(a) == 250'000);
    CHECK(net.stats(a).idleMs == Approx(0.25));
}

TEST_CASE("simulated transports carry protocol messages, a reply reaching the DEALER that asked", "[simulation]") {
    VirtualNetwork net(kNetwork, kCosts);
    const int a = net.addNode("sim://a"), b = net.addNode("sim://b");
    net.enter(a);
    SimulatedTransport client(net, a);
    std::thread server([&] {
        net.enter(b);
        SimulatedTransport transport(net, b);
        std::string bound;
        const int router = transport.bindRouter("sim://b", bound);
        if (auto in = transport.receive(std::chrono::milliseconds(100)))
            if (const auto* r = std::get_if<proto::TransparencyRequest>(&in->message))
                transport.sendTo(router, in->peer,
                                 proto::TransparencyReply{r->frameId, r->blockId, {{r->pieces[0].tileId, r->pieces[0].rect, true}},
                                                          {0.5f, 0.25f}});
        net.leave(b);
    });
    const int dealer = client.connectDealer("sim://b");
    CHECK_THROWS_WITH(client.connectDealer("sim://nobody"), Catch::Contains("no simulated process at sim://nobody"));
    client.send(dealer, proto::TransparencyRequest{3, 4, false, {{5, PixelRect{0, 0, 2, 1}}}});
    const auto reply = client.receive(std::chrono::milliseconds(100));
    REQUIRE(reply);
    CHECK(reply->socket == dealer);
    const auto* r = std::get_if<proto::TransparencyReply>(&reply->message);
    REQUIRE(r);
    CHECK(r->blockId == 4);
    CHECK(r->transparency == std::vector<float>{0.5f, 0.25f});
    CHECK(client.sent().total().messages == 1);
    CHECK(client.sent().total().bytes == proto::encode(proto::TransparencyRequest{3, 4, false, {{5, PixelRect{0, 0, 2, 1}}}}).size());
    REQUIRE(net.awaitOthers(a));
    server.join();
}

TEST_CASE("each end of a message pays the model's CPU per message, on its own clock", "[simulation]") {
    // 300 ns per message: the request leaves a at 300 and arrives at 300 + 1000 + its bytes; b pays
    // 300 to take it and 300 to send the reply, which a pays 300 to take.
    CostModel costs = kCosts;
    costs.messageNs = 300;
    CHECK(costs.chargeNs({0, 0, 0, 2}) == 600);
    VirtualNetwork net(kNetwork, costs);
    const int a = net.addNode("sim://a"), b = net.addNode("sim://b");
    net.enter(a);
    SimulatedTransport client(net, a);
    const proto::TransparencyRequest request{3, 4, false, {{5, PixelRect{0, 0, 1, 1}}}};
    const proto::TransparencyReply replyMessage{3, 4, {{5, PixelRect{0, 0, 1, 1}, true}}, {0.5f}};
    const auto requestBytes = static_cast<SimTime>(proto::encode(request).size());
    const auto replyBytes = static_cast<SimTime>(proto::encode(replyMessage).size());
    SimTime served = -1;
    std::thread server([&] {
        net.enter(b);
        SimulatedTransport transport(net, b);
        std::string bound;
        const int router = transport.bindRouter("sim://b", bound);
        if (auto in = transport.receive(std::chrono::milliseconds(100))) {
            served = net.now(b);
            transport.sendTo(router, in->peer, replyMessage);
        }
        net.leave(b);
    });
    client.send(client.connectDealer("sim://b"), request);
    REQUIRE(client.receive(std::chrono::milliseconds(100)));
    const SimTime requestIn = 300 + 1000 + requestBytes;
    CHECK(served == requestIn + 300);
    CHECK(net.now(a) == requestIn + 300 + 300 + 1000 + replyBytes + 300);
    CHECK(net.stats(a).busyMs == Approx(600 / 1e6));
    REQUIRE(net.awaitOthers(a));
    server.join();
    CHECK(net.stats(b).busyMs == Approx(600 / 1e6));
}

TEST_CASE("a cost model is parsed from three or four values", "[simulation]") {
    const CostModel three = CostModel::parse("1,2,3", "--cost");
    CHECK(three.sampleNs == 1);
    CHECK(three.pixelNs == 3);
    CHECK(three.messageNs == 0);
    CHECK(CostModel::parse("1,2,3,1500", "--cost").messageNs == 1500);
    for (const char* bad : {"1,2", "1,2,3,", "1,2,3,x", "1,2,3,4,5", "1,-2,3", "1,2,3,-4", "1,2,3,4x"})
        CHECK_THROWS_WITH(CostModel::parse(bad, "--cost"),
                          Catch::Contains("--cost: expected SAMPLE_NS,RAY_NS,PIXEL_NS[,MESSAGE_NS]") && Catch::Contains(bad));
}

TEST_CASE("a DEALER's send waits at the high-water mark until its peer takes a message", "[simulation]") {
    // a sends 5 messages of about 1000 bytes to b, which spends 10 us on each, then one to c. With a
    // mark of 2 the third send waits for b's first take (when the first arrives, at 2 us), the fourth
    // and fifth for each later take, 10 us apart, and so c hears from a that much later; without a
    // mark all six go at once. b gets the same five either way.
    const service::WorkDone tenMicroseconds{1000, 0, 0};
    for (const std::size_t mark : {std::size_t{0}, std::size_t{2}}) {
        INFO("mark " << mark);
        VirtualNetwork net(kNetwork, kCosts, 0, mark);
        const int a = net.addNode("a"), b = net.addNode("b"), c = net.addNode("c");
        net.enter(a);
        std::vector<std::size_t> sizes;
        SimTime cHeard = -1;
        std::thread other([&] {
            net.enter(c);
            if (net.receive(c, 1'000'000)) cHeard = net.now(c);
            net.leave(c);
        });
        std::thread receiver([&] {
            net.enter(b);
            for (int i = 0; i < 5; ++i)
                if (auto e = net.receive(b, 1'000'000)) {
                    sizes.push_back(e->bytes.size());
                    net.charge(b, tenMicroseconds);
                }
            net.leave(b);
        });
        for (std::size_t i = 1; i <= 5; ++i) CHECK(net.post(a, b, bytes(1000 + i), AtMark::Wait));
        const SimTime posted = net.now(a);
        CHECK(net.post(a, c, bytes(10), AtMark::Wait));
        REQUIRE(net.awaitOthers(a));
        receiver.join();
        other.join();
        CHECK(sizes == std::vector<std::size_t>{1001, 1002, 1003, 1004, 1005});
        CHECK(net.stats(a).messagesOut == 6);
        // c's message leaves once a's interface has sent the fifth (its 1005 bytes from 22001 ns with
        // the mark; all 5015 bytes from 0 without), then takes 1000 ns of latency and 10 of bytes.
        CHECK(cHeard == (mark == 0 ? 5015 : 22001 + 1005) + 1010);
        if (mark == 0) {
            CHECK(posted == 0);
            CHECK(net.stats(a).hwmWaits == 0);
        } else {
            // First arrival at 1000 + 1001 ns; b then takes one every 10 us.
            CHECK(posted == 2001 + 2 * 10'000);
            CHECK(net.stats(a).hwmWaits == 3);
            CHECK(net.stats(a).hwmWaitMs == Approx(posted / 1e6));
        }
        CHECK(net.stats(b).peerQueueMax == (mark == 0 ? 5 : 2));
    }
}

TEST_CASE("a DEALER's send that may not wait gives up at the high-water mark, and a ROUTER's never waits", "[simulation]") {
    VirtualNetwork net(kNetwork, kCosts, 0, 2);
    const int a = net.addNode("a"), b = net.addNode("b");
    net.enter(a);
    std::thread idle([&] {
        net.enter(b);
        net.leave(b);
    });
    CHECK(net.post(a, b, bytes(10), AtMark::GiveUp));
    CHECK(net.post(a, b, bytes(10), AtMark::GiveUp));
    CHECK_FALSE(net.post(a, b, bytes(10), AtMark::GiveUp));
    CHECK(net.post(a, b, bytes(10)));  // unbounded, as from a ROUTER
    CHECK(net.stats(a).messagesOut == 3);
    CHECK(net.stats(a).hwmWaits == 0);
    REQUIRE(net.awaitOthers(a));
    idle.join();
}
