// libFuzzer harness for proto::decode on whole messages, header included: the magic, version and
// type checks and the dispatch (the per-type harnesses of fuzz_message.cpp spend their time inside
// one decoder instead). Anything decode accepts must survive the round trip of message_round_trip.hpp.
#include "message_round_trip.hpp"
#include "messages.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    ertvr::proto::Message decoded;
    try {
        decoded = ertvr::proto::decode(data, size);
    } catch (const ertvr::proto::ProtocolError&) {
        return 0;
    }
    ertvr::fuzz::checkRoundTrip(decoded);
    return 0;
}
