// The property both protocol harnesses check on every message decode accepts: encode accepts it too
// (the two apply the same rules), and decoding that encoding gives a message that encodes to the
// same bytes. A violation aborts, which libFuzzer reports as a crash with the input.
#pragma once

#include "messages.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ertvr::fuzz {

inline void checkRoundTrip(const proto::Message& decoded) {
    // Not caught: a ProtocolError here means encode refuses what decode accepted.
    const std::vector<std::uint8_t> encoded = proto::encode(decoded);
    const proto::Message again = proto::decode(encoded.data(), encoded.size());
    if (proto::encode(again) == encoded) return;
    std::fprintf(stderr, "%s: decode(encode(m)) encodes to other bytes than m\n",
                 std::string(proto::typeName(proto::typeOf(decoded))).c_str());
    std::abort();
}

}  // namespace ertvr::fuzz
