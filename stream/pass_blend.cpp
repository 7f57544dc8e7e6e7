// gls stream, blend pass: the patch results of a pass merged into one position per vertex,
// in vertex ranges that fit the budget. Results are read in patch order, so the sums (and
// the bits) do not depend on which thread or process solved what.
#include <chrono>
#include <filesystem>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

namespace {

// Refuses a pass with unsolved patches, naming the first few.
void check_complete(const WorkDirectory& work, const std::string& pass_directory, int pass, std::uint32_t patches) {
    std::vector<std::uint32_t> missing;
    for (std::uint32_t q = 0; q < patches; ++q)
        if (!std::filesystem::exists(patch_path(pass_directory, q, "res"))) missing.push_back(q);
    if (missing.empty()) return;
    std::string list;
    for (std::size_t i = 0; i < std::min<std::size_t>(missing.size(), 5); ++i)
        list += (i ? ", " : "") + std::to_string(missing[i]);
    throw InputError(work.path() + ": pass " + std::to_string(pass) +
                     " is incomplete: " + std::to_string(missing.size()) + " of " + std::to_string(patches) +
                     " patches have no result (patch " + list + (missing.size() > 5 ? ", ..." : "") +
                     "); run solve-patches for them first");
}

// Figures of the pass, from the result headers.
void pass_figures(const std::string& pass_directory, std::uint32_t patches, StreamReport& report) {
    std::int64_t iteration_sum = 0;
    report.patch_seconds = 0;
    report.max_iterations = 0;
    report.max_residual = 0;
    report.truncated_vertices = report.feature_vertices = report.fixed_vertices = 0;
    for (std::uint32_t q = 0; q < patches; ++q) {
        ResultHeader header;
        FileReader(patch_path(pass_directory, q, "res")).read_exactly(&header, sizeof header);
        report.max_iterations = std::max(report.max_iterations, header.iterations);
        report.max_residual = std::max(report.max_residual, header.residual);
        report.max_region_vertices = std::max(report.max_region_vertices, header.region);
        report.truncated_vertices += header.truncated;
        report.feature_vertices += header.features;
        report.fixed_vertices += header.fixed;
        iteration_sum += header.iterations;
        report.patch_seconds += header.seconds;
    }
    report.mean_iterations = patches ? static_cast<double>(iteration_sum) / patches : 0.0;
}

}  // namespace

void blend_pass(const Manifest& manifest, const WorkDirectory& work, int pass, const WorkBudget& budget,
                const StreamOptions& options, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    report_progress(options, "blend", 0);
    const std::uint64_t n = manifest.vertices;
    const std::uint32_t patches = manifest.settings.patches;
    const std::string pass_directory = work.file("pass" + std::to_string(pass));
    check_complete(work, pass_directory, pass, patches);
    pass_figures(pass_directory, patches, report);

    const std::uint64_t blend_range = budget.blend_range();
    OutputFile blended(work.file("positions-" + std::to_string(pass) + ".bin"));
    std::vector<std::uint64_t> offsets(patches, sizeof(ResultHeader));  // where each result file is read up to
    // The id of each file's next record (ascending within a file; none left: n), so that a
    // patch is opened only for the ranges it reaches.
    std::vector<std::uint64_t> next_id(patches, 0);
    // Read in blocks (a read per record cost 3-4 s at 100M vertices); a block's records past
    // the range are read again for the next range.
    std::vector<ResultRecord> block(4096);
    for (std::uint64_t first = 0; first < n; first += blend_range) {
        BlendRange range(first, std::min(blend_range, n - first), manifest.settings.blend_rings);
        for (std::uint32_t q = 0; q < patches; ++q) {
            if (next_id[q] >= range.end()) continue;
            FileReader in(patch_path(pass_directory, q, "res"));
            in.seek(offsets[q]);
            for (bool more = true; more;) {
                const std::size_t got =
                    in.read(block.data(), block.size() * sizeof(ResultRecord)) / sizeof(ResultRecord);
                std::size_t k = 0;
                for (; k < got && block[k].id < range.end(); ++k) range.add(block[k]);
                offsets[q] += k * sizeof(ResultRecord);
                more = k == block.size();
                next_id[q] = k < got ? block[k].id : n;
            }
        }
        const std::vector<double>& positions = range.finish();
        blended.write(positions.data(), positions.size() * sizeof(double));
        report_progress(options, "blend", static_cast<double>(range.end()) / n);
    }
    blended.commit();
    report.blend_seconds += seconds_since(start);
}

}  // namespace gls::stream_detail
