// gls stream, staged runs: the driver's passes over a work directory that outlives each
// command, for batch schedulers and clusters (see stream.h).
#include <algorithm>
#include <filesystem>

#include "detail/passes.h"
#include "detail/spill.h"

namespace gls {

using namespace stream_detail;
namespace fs = std::filesystem;

namespace {

Manifest load_pass(const std::string& work_directory, int pass) {
    Manifest manifest = load_manifest(work_directory);
    if (pass < 1 || pass > manifest.passes)
        throw InputError(work_directory + ": pass " + std::to_string(pass) + " does not exist (this run has " +
                         std::to_string(manifest.passes) + ")");
    return manifest;
}

}  // namespace

std::vector<std::uint32_t> shard_patches(const std::vector<std::uint64_t>& sizes, std::uint32_t shard,
                                         std::uint32_t shards) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
    for (std::uint32_t q = 0; q < sizes.size(); ++q) order.emplace_back(sizes[q], q);
    std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) {
        return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    std::vector<std::uint64_t> load(shards, 0);
    std::vector<std::uint32_t> mine;
    for (const auto& [size, q] : order) {
        const auto lightest = static_cast<std::uint32_t>(std::min_element(load.begin(), load.end()) - load.begin());
        load[lightest] += size + 1;
        if (lightest == shard) mine.push_back(q);
    }
    std::sort(mine.begin(), mine.end());
    return mine;
}

std::uint32_t stream_partition(const std::string& input, const std::string& work_directory,
                               const StreamOptions& options) {
    if (input == "-")
        throw InputError("gls partition needs an input file (standard input cannot be read again by later stages)");
    Manifest planned = plan(options);
    planned.input = fs::absolute(input).string();
    std::error_code error;
    planned.input_bytes = fs::file_size(planned.input, error);
    if (error) throw IoError(input + ": cannot open: " + error.message());
    if (fs::exists(work_directory + "/manifest")) {
        planned.input_checksum = file_checksum(planned.input);
        const Manifest found = load_manifest(work_directory);
        check_same_run(found, planned, work_directory);
        return found.settings.patches;
    }
    const WorkDirectory work(work_directory);
    StreamReport report;
    report.memory_budget = resolve_memory_budget(options.memory_budget);
    return partition_work(planned.input, work, options, report, true).settings.patches;
}

void stream_solve(const std::string& work_directory, int pass, std::uint32_t shard, std::uint32_t shards,
                  const StreamOptions& runtime) {
    const Manifest manifest = load_pass(work_directory, pass);
    if (shards < 1 || shard >= shards)
        throw InputError("shard " + std::to_string(shard) + " of " + std::to_string(shards) + " does not exist");
    const WorkDirectory work(work_directory);
    // Shards balanced by patch size (the vertices routed to it).
    std::vector<std::uint64_t> sizes;
    for (std::uint32_t q = 0; q < manifest.settings.patches; ++q)
        sizes.push_back(routed_vertices(work.file("patches"), q));
    StreamReport report;
    solve_pass(manifest, work, pass, shard_patches(sizes, shard, shards),
               WorkBudget(resolve_memory_budget(runtime.memory_budget), manifest.settings.smooth), runtime, report);
}

StreamReport stream_blend(const std::string& work_directory, int pass, const std::string& output,
                          const StreamOptions& runtime) {
    const Manifest manifest = load_pass(work_directory, pass);
    if (!output.empty() && pass != manifest.passes)
        throw InputError(work_directory + ": the output comes from the last pass, " + std::to_string(manifest.passes));
    const WorkDirectory work(work_directory);
    StreamReport report;
    report.memory_budget = resolve_memory_budget(runtime.memory_budget);
    const WorkBudget budget(report.memory_budget, manifest.settings.smooth);
    fill_report(manifest, report);
    blend_pass(manifest, work, pass, budget, runtime, report);
    report.solve_seconds = report.patch_seconds;  // the shards ran elsewhere: their solves added up
    if (output.empty()) return report;
    std::error_code error;
    if (fs::file_size(manifest.input, error) != manifest.input_bytes || error ||
        file_checksum(manifest.input) != manifest.input_checksum)
        throw InputError(manifest.input +
                         ": changed since it was partitioned (size or checksum differ); partition again");
    write_pass(manifest, work, output, budget, runtime, report);
    return report;
}

StreamStatus stream_status(const std::string& work_directory) {
    const Manifest manifest = load_manifest(work_directory);
    StreamStatus status;
    status.patches = manifest.settings.patches;
    status.passes = manifest.passes;
    for (int pass = 1; pass <= manifest.passes; ++pass) {
        std::uint32_t finished = 0;
        const std::string directory = work_directory + "/pass" + std::to_string(pass);
        for (std::uint32_t q = 0; q < manifest.settings.patches; ++q)
            finished += fs::exists(patch_path(directory, q, "res"));
        status.finished.push_back(finished);
        status.blended.push_back(fs::exists(work_directory + "/positions-" + std::to_string(pass) + ".bin"));
    }
    return status;
}

}  // namespace gls
