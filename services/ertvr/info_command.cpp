// `ertvr info`: what a volume file holds.
#include "commands.hpp"

#include "volume_io.hpp"

#include <cstdio>
#include <memory>

namespace ertvr::cli {
namespace {

struct InfoOptions {
    std::string file;
    std::string dims, type = "uint8", endian = "little", dataset;
    std::uint64_t headerBytes = 0;
};

void run(const InfoOptions& o) {
    std::optional<RawLayout> raw;
    VolumeFormat format = VolumeFormat::Auto;
    if (!o.dims.empty()) {
        RawLayout layout;
        layout.dims = parseDims(o.dims, "--dims");
        layout.type = o.type == "int16"     ? VoxelType::Int16
                      : o.type == "uint16"  ? VoxelType::UInt16
                      : o.type == "float32" ? VoxelType::Float32
                                            : VoxelType::UInt8;
        layout.bigEndian = o.endian == "big";
        layout.headerBytes = o.headerBytes;
        raw = layout;
        format = VolumeFormat::Raw;
    }
    // The summary without the volume as floats in memory, so info works on volumes larger than it.
    const VolumeHeader v = readVolumeHeader(o.file, format, raw, o.dataset);
    const VolumeSummary s = summarizeVolumeFile(o.file, format, raw, o.dataset);
    const std::uint64_t voxels = static_cast<std::uint64_t>(v.dims[0]) * static_cast<std::uint64_t>(v.dims[1]) *
                                 static_cast<std::uint64_t>(v.dims[2]);
    std::printf("file:    %s\n", o.file.c_str());
    if (!o.dataset.empty()) std::printf("dataset: %s\n", o.dataset.c_str());
    std::printf("dims:    %d x %d x %d (%llu voxels)\n", v.dims[0], v.dims[1], v.dims[2], static_cast<unsigned long long>(voxels));
    std::printf("type:    %s\n", std::string(toString(v.type)).c_str());
    std::printf("spacing: %g x %g x %g\n", v.spacing[0], v.spacing[1], v.spacing[2]);
    std::printf("range:   [%g, %g], mean %g\n", s.min, s.max, s.mean);
    std::printf("histogram (16 bins over the range):\n");
    const double width = (static_cast<double>(s.max) - s.min) / 16.0;
    for (int b = 0; b < 16; ++b)
        std::printf("  [%10.4g, %10.4g)  %llu\n", s.min + b * width, s.min + (b + 1) * width,
                    static_cast<unsigned long long>(s.histogram[b]));
}

}  // namespace

void addInfoCommand(CLI::App& app) {
    auto options = std::make_shared<InfoOptions>();
    CLI::App* cmd = app.add_subcommand("info", "Print a volume file's dims, type, spacing, value range and histogram");
    cmd->add_option("file", options->file, "Volume file: NRRD (.nrrd/.nhdr), NIfTI-1 (.nii/.nii.gz), HDF5 (.h5/.hdf5) or raw")
        ->required();
    cmd->add_option("--dataset", options->dataset, "HDF5 files: the path of the volume's dataset, such as /group/name");
    cmd->add_option("--dims", options->dims, "Raw files: dimensions AxBxC (reads the file as raw)");
    cmd->add_option("--type", options->type, "Raw files: voxel type")
        ->check(CLI::IsMember({"uint8", "int16", "uint16", "float32"}));
    cmd->add_option("--endian", options->endian, "Raw files: byte order")->check(CLI::IsMember({"little", "big"}));
    cmd->add_option("--header-bytes", options->headerBytes, "Raw files: bytes to skip before the data");
    cmd->callback([options] { run(*options); });
}

}  // namespace ertvr::cli
