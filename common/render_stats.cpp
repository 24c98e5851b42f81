#include "render_stats.hpp"

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace ertvr {

nlohmann::json countersJson(const RenderCounters& n) {
    return {{"samples", n.samples},
            {"samples_skipped_empty", n.samplesSkippedEmpty},
            {"rays_cast", n.raysCast},
            {"rays_terminated_early", n.raysTerminatedEarly},
            {"pixels_skipped_opaque", n.pixelsSkippedOpaque},
            {"gradient_evaluations", n.gradientEvaluations}};
}

void writeJsonFile(const std::filesystem::path& file, const nlohmann::json& stats) {
    std::filesystem::path temp = file;
    std::string name = file.filename().string();
    name.insert(0, 1, '.');
    name += ".partial";
    temp.replace_filename(name);
    {
        std::ofstream out(temp);
        out << stats.dump(2) << '\n';
        if (!out) {
            std::error_code ignored;
            std::filesystem::remove(temp, ignored);
            throw std::runtime_error(file.string() + ": cannot write the stats file");
        }
    }
    std::error_code ec;
    std::filesystem::rename(temp, file, ec);
    if (ec) throw std::runtime_error(file.string() + ": cannot move the stats file into place: " + ec.message());
}

}  // namespace ertvr
