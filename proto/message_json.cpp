#include "message_json.hpp"

#include "message_fields.hpp"
#include "render_stats.hpp"

#include <cctype>
#include <string>
#include <type_traits>

namespace ertvr::proto {

namespace {

std::string snakeCase(std::string_view name) {
    std::string out;
    for (char c : name) {
        if (std::isupper(static_cast<unsigned char>(c))) {
            out += '_';
            out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        } else {
            out += c;
        }
    }
    return out;
}

class StatsWriter {
public:
    explicit StatsWriter(const char* trafficKey) : trafficKey_(trafficKey) {}

    template <class T>
    void operator()(std::string_view field, const T& value) {
        if constexpr (std::is_same_v<T, RenderCounters>) {
            out.update(countersJson(value));
        } else if constexpr (std::is_same_v<T, std::vector<TrafficEntry>>) {
            nlohmann::json traffic = nlohmann::json::object();
            for (const TrafficEntry& e : value) traffic[std::string(typeName(e.type))] = {{"messages", e.messages}, {"bytes", e.bytes}};
            out[trafficKey_] = std::move(traffic);
        } else {
            static_assert(std::is_arithmetic_v<T>, "a finish message's stats are numbers, counters and traffic");
            if (field != "frameId") out[snakeCase(field)] = value;
        }
    }

    nlohmann::json out = nlohmann::json::object();

private:
    const char* trafficKey_;
};

template <class M>
nlohmann::json walk(const M& finish, const char* trafficKey) {
    StatsWriter writer(trafficKey);
    fields(writer, finish);
    return std::move(writer.out);
}

}  // namespace

nlohmann::json statsJson(const RendererFinish& finish) { return walk(finish, "sent"); }
nlohmann::json statsJson(const CompositorFinish& finish) { return walk(finish, "received"); }

}  // namespace ertvr::proto
