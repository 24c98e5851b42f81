#include "transport.hpp"

namespace ertvr::service {

void TrafficByType::add(proto::MessageType type, std::size_t bytes) {
    Traffic& t = byType.at(static_cast<std::size_t>(type));
    ++t.messages;
    t.bytes += bytes;
}

Traffic TrafficByType::total() const {
    Traffic sum;
    for (const Traffic& t : byType) {
        sum.messages += t.messages;
        sum.bytes += t.bytes;
    }
    return sum;
}

TrafficByType TrafficByType::since(const TrafficByType& before) const {
    TrafficByType d;
    for (std::size_t i = 0; i < byType.size(); ++i) {
        d.byType[i].messages = byType[i].messages - before.byType[i].messages;
        d.byType[i].bytes = byType[i].bytes - before.byType[i].bytes;
    }
    return d;
}

std::vector<proto::TrafficEntry> TrafficByType::entries() const {
    std::vector<proto::TrafficEntry> out;
    for (std::size_t i = 0; i < byType.size(); ++i)
        if (byType[i].messages > 0)
            out.push_back({static_cast<proto::MessageType>(i), byType[i].messages, byType[i].bytes});
    return out;
}

}  // namespace ertvr::service
