// ZeroMQ CURVE keys: authenticated, encrypted transport between hosts.
//
// Every service of a deployment shares one service key pair: it is the server key of every service's
// ROUTER socket and the client key a renderer presents to the compositors and to the other renderers.
// The launcher has a key pair of its own. A service admits only the client public keys listed in its
// allowed file (checked by a ZAP handler), so a peer without an allowed key gets no frame and no pixel.
#pragma once

#include <filesystem>
#include <set>
#include <string>

namespace ertvr::service {

struct CurveKeys {
    std::string publicKey, secretKey;  // this process's pair, Z85 (40 characters each)
    std::string serverKey;             // Z85 public key of the services this process connects to
    std::set<std::string> allowed;     // Z85 public keys of the clients admitted by this process's ROUTER
};

struct KeyPair {
    std::string publicKey, secretKey;
};

KeyPair generateKeyPair();
// Key pair file: "public <Z85>" and "secret <Z85>" lines. Public key file: one Z85 key. Allowed file:
// one Z85 key per line ('#' starts a comment). Each throws std::runtime_error naming the file and line.
void writeKeyPair(const KeyPair& pair, const std::filesystem::path& keyFile, const std::filesystem::path& publicFile);
KeyPair readKeyPair(const std::filesystem::path& file);
std::string readPublicKey(const std::filesystem::path& file);
std::set<std::string> readAllowedKeys(const std::filesystem::path& file);

}  // namespace ertvr::service
