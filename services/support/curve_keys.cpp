#include "curve_keys.hpp"

#include <zmq.h>

#include <sys/stat.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ertvr::service {
namespace {

constexpr std::size_t kZ85KeyLength = 40;

bool validZ85Key(const std::string& key) {
    std::uint8_t decoded[32];
    return key.size() == kZ85KeyLength && zmq_z85_decode(decoded, key.c_str()) != nullptr;
}

std::ifstream openKeyFile(const std::filesystem::path& file) {
    std::ifstream in(file);
    if (!in) throw std::runtime_error(file.string() + ": cannot open key file");
    return in;
}

}  // namespace

KeyPair generateKeyPair() {
    char publicKey[41], secretKey[41];
    if (zmq_curve_keypair(publicKey, secretKey) != 0)
        throw std::runtime_error("cannot generate a CURVE key pair: this libzmq has no CURVE support");
    return {publicKey, secretKey};
}

void writeKeyPair(const KeyPair& pair, const std::filesystem::path& keyFile, const std::filesystem::path& publicFile) {
    {
        std::ofstream key(keyFile);
        key << "public " << pair.publicKey << "\nsecret " << pair.secretKey << "\n";
        if (!key) throw std::runtime_error(keyFile.string() + ": cannot write the key pair");
    }
    chmod(keyFile.c_str(), 0600);  // the secret key is for this host's eyes only
    std::ofstream pub(publicFile);
    pub << pair.publicKey << "\n";
    if (!pub) throw std::runtime_error(publicFile.string() + ": cannot write the public key");
}

KeyPair readKeyPair(const std::filesystem::path& file) {
    std::ifstream in = openKeyFile(file);
    KeyPair pair;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
        std::istringstream words(line);
        std::string what, key;
        words >> what >> key;
        if (what.empty() || what[0] == '#') continue;
        if ((what != "public" && what != "secret") || !validZ85Key(key))
            throw std::runtime_error(file.string() + ":" + std::to_string(n) +
                                     ": expected 'public <key>' or 'secret <key>' with a 40-character Z85 key");
        (what == "public" ? pair.publicKey : pair.secretKey) = key;
    }
    if (pair.publicKey.empty() || pair.secretKey.empty())
        throw std::runtime_error(file.string() + ": a key pair file needs both a public and a secret line");
    return pair;
}

std::string readPublicKey(const std::filesystem::path& file) {
    const auto keys = readAllowedKeys(file);
    if (keys.size() != 1) throw std::runtime_error(file.string() + ": expected exactly one public key");
    return *keys.begin();
}

std::set<std::string> readAllowedKeys(const std::filesystem::path& file) {
    std::ifstream in = openKeyFile(file);
    std::set<std::string> keys;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
        std::istringstream words(line);
        std::string key;
        words >> key;
        if (key.empty() || key[0] == '#') continue;
        if (!validZ85Key(key))
            throw std::runtime_error(file.string() + ":" + std::to_string(n) + ": not a 40-character Z85 public key");
        keys.insert(key);
    }
    return keys;
}

}  // namespace ertvr::service
