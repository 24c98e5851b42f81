// `ertvr resample`: trilinear resampling to new dimensions over the same box (how the big head,
// like the paper's D4, is made from the CT head).
#include "commands.hpp"

#include "volume_io.hpp"
#include "volume_resample.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace ertvr::cli {
namespace {

struct ResampleOptions {
    std::string in, out, dims, dataset;
    bool gzip = false;
};

void run(const ResampleOptions& o) {
    // Checked before the (slow) resampling, so a wrong name costs nothing and writes nothing.
    if (std::filesystem::path(o.out).extension() != ".nrrd")
        throw std::invalid_argument("out: expected a file name ending in .nrrd, got '" + o.out + "'");
    const std::array<int, 3> dims = parseDims(o.dims, "--dims");
    const Volume in = readVolume(o.in, VolumeFormat::Auto, std::nullopt, o.dataset);
    const Volume out = resampleTrilinear(in, dims);
    writeNrrd(out, o.out, {in.sourceType, o.gzip, false});
    std::printf("%s: %d x %d x %d %s, spacing %g x %g x %g\n", o.out.c_str(), dims[0], dims[1], dims[2],
                std::string(toString(in.sourceType)).c_str(), out.spacing[0], out.spacing[1], out.spacing[2]);
}

}  // namespace

void addResampleCommand(CLI::App& app) {
    auto options = std::make_shared<ResampleOptions>();
    CLI::App* cmd = app.add_subcommand("resample", "Resample a volume trilinearly to new dimensions; writes NRRD");
    cmd->add_option("in", options->in, "Input volume file")->required();
    cmd->add_option("--dataset", options->dataset, "HDF5 input: the path of the volume's dataset, such as /group/name");
    cmd->add_option("out", options->out, "Output NRRD file (.nrrd)")->required();
    cmd->add_option("--dims", options->dims, "New dimensions AxBxC")->required();
    cmd->add_flag("--gzip", options->gzip, "Compress the data (gzip encoding)");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
