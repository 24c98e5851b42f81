// `ertvr keygen`: CURVE key pairs for authenticated, encrypted runs across hosts.
#include "commands.hpp"

#include "curve_keys.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace ertvr::cli {
namespace {

struct KeygenOptions {
    std::string dir;
    std::string name = "service";
};

void run(const KeygenOptions& o) {
    std::filesystem::create_directories(o.dir);
    const std::filesystem::path key = std::filesystem::path(o.dir) / (o.name + ".key");
    const std::filesystem::path pub = std::filesystem::path(o.dir) / (o.name + ".pub");
    if (std::filesystem::exists(key)) throw std::runtime_error(key.string() + ": exists; not overwriting a key pair");
    service::writeKeyPair(service::generateKeyPair(), key, pub);
    std::printf("key pair -> %s (secret: keep it on its hosts), public key -> %s\n", key.string().c_str(),
                pub.string().c_str());
}

}  // namespace

void addKeygenCommand(CLI::App& app) {
    auto options = std::make_shared<KeygenOptions>();
    CLI::App* cmd = app.add_subcommand(
        "keygen", "Write a CURVE key pair (NAME.key) and its public key (NAME.pub); see deploy/README.md");
    cmd->add_option("dir", options->dir, "Folder for the key files")->required();
    cmd->add_option("--name", options->name,
                    "Key name: 'service' (shared by every ertvr-render and ertvr-composite) or e.g. 'launcher'");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
