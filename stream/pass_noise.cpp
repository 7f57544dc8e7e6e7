// gls stream, noise pass: the scan's noise from the sampled core vertices of every patch,
// each fitted over its 2-ring (inside the patch's halo), merged in vertex order.
#include <algorithm>
#include <chrono>

#include "../core/geometry.h"
#include "detail/passes.h"

namespace gls::stream_detail {

NoiseEstimate noise_pass(const WorkDirectory& work, const Settings& settings, const InputScan& scan,
                         const StreamOptions& options, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    report_progress(options, "noise", 0);
    const std::uint64_t stride = noise_sample_stride(scan.vertices);
    const std::string patch_directory = work.file("patches");
    std::vector<std::vector<std::pair<std::uint32_t, double>>> samples(settings.patches);
    std::uint64_t done = 0;
    FirstError error;
#pragma omp parallel for schedule(dynamic, 1)
    for (std::int64_t q = 0; q < static_cast<std::int64_t>(settings.patches); ++q)
        error.run([&] {
            const PatchInput patch = load_patch(patch_directory, static_cast<std::uint32_t>(q));
            std::vector<std::uint8_t> sampled(patch.vertices.size(), 0);
            for (std::uint32_t i = 0; i < patch.vertices.size(); ++i)
                sampled[i] = (patch.vertices[i].flags & home_flag) && patch.vertices[i].id % stride == 0;
            const VertexFaces incidence = noise_incidence(patch.mesh, sampled);
            for (std::uint32_t i = 0; i < patch.vertices.size(); ++i)
                if (sampled[i]) samples[q].emplace_back(patch.vertices[i].id, noise_residual(patch.mesh, incidence, i));
#pragma omp critical(gls_noise_progress)
            report_progress(options, "noise", static_cast<double>(++done) / settings.patches);
        });
    error.rethrow();
    std::vector<std::pair<std::uint32_t, double>> merged;
    for (auto& patch_samples : samples) merged.insert(merged.end(), patch_samples.begin(), patch_samples.end());
    std::sort(merged.begin(), merged.end());
    std::vector<double> residuals;
    for (const auto& sample : merged) residuals.push_back(sample.second);
    NoiseEstimate estimate;
    estimate.sigma = noise_from_residuals(std::move(residuals));
    estimate.h = scan.sides.denoised_mean(estimate.sigma);
    report.noise_h = estimate.sigma_h();
    report.boundary_seconds += seconds_since(start);
    return estimate;
}

}  // namespace gls::stream_detail
