// A frame's finish messages as the stats file shows them (docs/stats.md): every field but the frame
// id under its name in snake_case, walked from message_fields.hpp, so a field added to a finish
// message reaches the stats without another list. The counters are flattened in (countersJson); the
// traffic is an object by message type, {"messages", "bytes"} each, under "sent" (a renderer's) or
// "received" (a compositor's).
#pragma once

#include "messages.hpp"

#include <nlohmann/json.hpp>

namespace ertvr::proto {

nlohmann::json statsJson(const RendererFinish& finish);
nlohmann::json statsJson(const CompositorFinish& finish);

}  // namespace ertvr::proto
