// The cluster sources that are not a LocalCluster: a cluster file (with its dns:// entries) and the
// simulation's services.
#include "cluster.hpp"

#include "simulated_cluster.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <set>
#include <stdexcept>

namespace ertvr::launcher {

namespace {

// "dns://NAME:PORT": every address NAME resolves to, as tcp:// endpoints in sorted order, so that a
// scaled compose service or a Kubernetes headless service is found by its name.
std::vector<std::string> expandEndpoint(const std::string& file, const std::string& entry) {
    if (entry.rfind("dns://", 0) != 0) return {entry};
    const std::string hostPort = entry.substr(6);
    const auto colon = hostPort.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == hostPort.size())
        throw std::runtime_error(file + ": " + entry + ": expected dns://NAME:PORT");
    const std::string host = hostPort.substr(0, colon), port = hostPort.substr(colon + 1);
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (const int rc = getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0)
        throw std::runtime_error(file + ": " + entry + ": cannot resolve " + host + ": " + gai_strerror(rc));
    std::set<std::string> endpoints;
    for (addrinfo* a = found; a; a = a->ai_next) {
        char text[INET6_ADDRSTRLEN] = {};
        const void* address = a->ai_family == AF_INET ? static_cast<const void*>(&reinterpret_cast<sockaddr_in*>(a->ai_addr)->sin_addr)
                                                      : static_cast<const void*>(&reinterpret_cast<sockaddr_in6*>(a->ai_addr)->sin6_addr);
        inet_ntop(a->ai_family, address, text, sizeof text);
        endpoints.insert(a->ai_family == AF_INET6 ? "tcp://[" + std::string(text) + "]:" + port
                                                  : "tcp://" + std::string(text) + ":" + port);
    }
    freeaddrinfo(found);
    return {endpoints.begin(), endpoints.end()};
}

}  // namespace

ClusterEndpoints readClusterFile(const std::string& file) {
    std::ifstream in(file);
    if (!in) throw std::runtime_error(file + ": cannot open cluster file");
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error(file + ": invalid JSON: " + e.what());
    }
    ClusterEndpoints endpoints;
    for (const char* key : {"renderers", "compositors"}) {
        if (!json.is_object() || !json.contains(key) || !json[key].is_array() || json[key].empty())
            throw std::runtime_error(file + ": " + key + ": expected a non-empty array of endpoints");
        for (const auto& e : json[key]) {
            if (!e.is_string()) throw std::runtime_error(file + ": " + key + ": expected endpoint strings, got " + e.dump());
            auto& list = std::string(key) == "renderers" ? endpoints.renderers : endpoints.compositors;
            for (const std::string& endpoint : expandEndpoint(file, e.get<std::string>())) list.push_back(endpoint);
        }
    }
    for (const auto& [key, value] : json.items())
        if (key != "renderers" && key != "compositors" && key != "description")
            throw std::runtime_error(file + ": unknown key '" + key + "'");
    return endpoints;
}

ClusterEndpoints simulatedEndpoints(const sim::SimulatedCluster& cluster) {
    return {cluster.rendererEndpoints(), cluster.compositorEndpoints()};
}

}  // namespace ertvr::launcher
