// The shared sample messages (sample_messages.hpp), walked over every alternative of proto::Message:
// each type has a sample, its samples between them set every field away from its default, and every
// sample survives the round trip field for field, while its encoding one byte short is refused with
// an error that names the message. A type added to the protocol without a sample, or a field added
// without a sample that sets it, fails here.
#include "message_compare.hpp"
#include "sample_messages.hpp"

#include <catch2/catch.hpp>

#include <cstddef>
#include <string>
#include <utility>
#include <variant>
#include <vector>

using namespace ertvr::proto;
using ertvr::test::differences;
using ertvr::test::everySample;
using ertvr::test::fieldValues;
using Catch::Matchers::StartsWith;

namespace {

constexpr std::size_t kHeaderBytes = 8;

// Calls check.template operator()<T>() for every alternative T of Message, in MessageType order.
template <class Check, std::size_t... I>
void forEachType(Check&& check, std::index_sequence<I...>) {
    (check.template operator()<std::variant_alternative_t<I, Message>>(), ...);
}
template <class Check>
void forEachType(Check&& check) {
    forEachType(check, std::make_index_sequence<std::variant_size_v<Message>>{});
}

template <class T>
std::vector<T> samplesOf() {
    std::vector<T> out;
    for (const Message& m : everySample())
        if (const T* sample = std::get_if<T>(&m)) out.push_back(*sample);
    return out;
}

}  // namespace

TEST_CASE("every message type has a sample, and its samples set every field away from its default", "[proto]") {
    int types = 0;
    forEachType([&]<class T>() {
        ++types;
        INFO("message " << T::kName);
        CHECK(typeName(T::kType) == T::kName);
        CHECK(Message(T{}).index() + 1 == static_cast<std::size_t>(T::kType));
        const std::vector<T> samples = samplesOf<T>();
        CHECK_FALSE(samples.empty());
        if (samples.empty()) return;
        const auto defaults = fieldValues(T{});
        for (std::size_t f = 0; f < defaults.size(); ++f) {
            bool set = false;
            for (const T& sample : samples) set = set || fieldValues(sample).at(f).second != defaults[f].second;
            INFO("field " << defaults[f].first << " is " << defaults[f].second << " in every sample");
            CHECK(set);
        }
    });
    CHECK(types == static_cast<int>(std::variant_size_v<Message>));
    // In MessageType order, as make_corpus numbers its seeds.
    const std::vector<Message> samples = everySample();
    for (std::size_t i = 1; i < samples.size(); ++i) CHECK(samples[i - 1].index() <= samples[i].index());
}

TEST_CASE("every sample message survives a round trip field for field", "[proto]") {
    for (const Message& sample : everySample()) {
        const std::string name(typeName(typeOf(sample)));
        INFO("message " << name);
        const std::vector<std::uint8_t> bytes = encode(sample);
        const Message back = decode(bytes.data(), bytes.size());
        CHECK(differences(sample, back) == "");
        CHECK(encode(back) == bytes);
    }
}

TEST_CASE("every sample message one byte short is refused, naming the message", "[proto]") {
    for (const Message& sample : everySample()) {
        const std::string name(typeName(typeOf(sample)));
        INFO("message " << name);
        const std::vector<std::uint8_t> bytes = encode(sample);
        REQUIRE(bytes.size() >= kHeaderBytes);
        // A message without fields (shutdown) is its header alone: one byte short there is no type to name.
        if (bytes.size() == kHeaderBytes)
            CHECK_THROWS_WITH(decode(bytes.data(), bytes.size() - 1), StartsWith("message of 7 bytes is shorter than the 8-byte header"));
        else
            CHECK_THROWS_WITH(decode(bytes.data(), bytes.size() - 1), StartsWith(name + ": "));
    }
}
