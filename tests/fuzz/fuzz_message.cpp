// libFuzzer harness for the decoder of one message type: the input is the body and the harness puts
// a valid 8-byte header of that type in front, so every execution reaches that type's reader and
// checks. Anything decode accepts must survive the round trip of message_round_trip.hpp.
//
// One executable serves every type: it is run through a link named fuzz_proto_<type>
// (fuzz_proto_setup, fuzz_proto_subimage, ...; the names of proto::typeName), which picks the type.
#include "message_round_trip.hpp"
#include "messages.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace {

using namespace ertvr::proto;

MessageType gType = MessageType::Setup;

std::vector<std::uint8_t> withHeader(const std::uint8_t* body, std::size_t size) {
    const auto type = static_cast<std::uint16_t>(gType);
    std::vector<std::uint8_t> message = {
        static_cast<std::uint8_t>(kMagic),       static_cast<std::uint8_t>(kMagic >> 8),
        static_cast<std::uint8_t>(kMagic >> 16), static_cast<std::uint8_t>(kMagic >> 24),
        static_cast<std::uint8_t>(kVersion),     static_cast<std::uint8_t>(kVersion >> 8),
        static_cast<std::uint8_t>(type),         static_cast<std::uint8_t>(type >> 8)};
    message.insert(message.end(), body, body + size);
    return message;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** argv) {
    const std::string_view self = (*argv)[0];
    const std::string_view name = self.substr(self.find_last_of('/') + 1);
    constexpr std::string_view prefix = "fuzz_proto_";
    for (std::size_t t = 1; t <= std::variant_size_v<Message>; ++t)
        if (name.substr(0, prefix.size()) == prefix && name.substr(prefix.size()) == typeName(static_cast<MessageType>(t))) {
            gType = static_cast<MessageType>(t);
            return 0;
        }
    std::fprintf(stderr, "%s: run this through a link named fuzz_proto_<message type>, e.g. fuzz_proto_setup\n",
                 std::string(self).c_str());
    std::exit(2);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::vector<std::uint8_t> message = withHeader(data, size);
    Message decoded;
    try {
        decoded = decode(message.data(), message.size());
    } catch (const ProtocolError&) {
        return 0;
    }
    if (typeOf(decoded) != gType) {
        std::fprintf(stderr, "decode returned a %s for a %s header\n", std::string(typeName(typeOf(decoded))).c_str(),
                     std::string(typeName(gType)).c_str());
        std::abort();
    }
    ertvr::fuzz::checkRoundTrip(decoded);
    return 0;
}
