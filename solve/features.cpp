// Automatic feature detection, the paper's point-type step: the neighbourhood tests run in
// module libgls-pcl.so (features_pcl.cpp, which cites the papers), loaded on first use.
#include <algorithm>
#include <cmath>

#include "core/module.h"
#include "gls.h"

namespace gls {

double mean_edge_length(const Mesh& mesh) {
    const Adjacency adjacency = build_adjacency(mesh);
    double total = 0;
    std::uint64_t edges = 0;
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e) {
            const std::uint32_t w = adjacency.neighbours[e];
            if (w < v) continue;
            double d2 = 0;
            for (int c = 0; c < 3; ++c) {
                const double d = mesh.positions[3 * v + c] - mesh.positions[3 * w + c];
                d2 += d * d;
            }
            total += std::sqrt(d2);
            ++edges;
        }
    return edges ? total / static_cast<double>(edges) : 0.0;
}

std::vector<std::uint8_t> detect_features(const Mesh& mesh, const FeatureOptions& options) {
    const std::uint64_t n = mesh.vertex_count();
    std::vector<std::uint8_t> feature(n, 0);
    const double h = mean_edge_length(mesh);
    if (n == 0 || h <= 0) return feature;

    std::vector<std::uint8_t> used(n, 0);
    for (std::uint32_t v : mesh.face_indices) used[v] = 1;
    // PCL works in float: centre the cloud so that float keeps the scan's detail.
    double center[3] = {0, 0, 0};
    std::uint64_t count = 0;
    for (std::uint64_t v = 0; v < n; ++v)
        if (used[v]) {
            for (int c = 0; c < 3; ++c) center[c] += mesh.positions[3 * v + c];
            ++count;
        }
    for (double& c : center) c /= static_cast<double>(count);
    std::vector<float> cloud;
    std::vector<std::uint32_t> vertex_of_point;
    cloud.reserve(3 * count);
    for (std::uint64_t v = 0; v < n; ++v)
        if (used[v]) {
            for (int c = 0; c < 3; ++c) cloud.push_back(static_cast<float>(mesh.positions[3 * v + c] - center[c]));
            vertex_of_point.push_back(static_cast<std::uint32_t>(v));
        }
    using PointFeatures =
        void (*)(const float*, std::uint64_t, double, int, double, double, std::uint8_t*, std::uint8_t*, float*);
    static const auto point_features = reinterpret_cast<PointFeatures>(
        module_function("pcl", "gls_point_features", "the paper's point features (PCL), --features pinned-auto"));
    std::vector<std::uint8_t> varied(count), sharp(count);
    std::vector<float> variation(count);
    point_features(cloud.data(), count, options.radius * h, options.scales, options.surface_variation,
                   std::cos(options.normal_cone_degrees * M_PI / 180.0), varied.data(), sharp.data(), variation.data());
    // The tests mark a band as wide as their radius; keep its crest: candidates whose finest
    // surface variation is the largest in their 1-ring.
    std::vector<double> score(n, -1.0);
    for (std::size_t p = 0; p < count; ++p)
        if (varied[p] || sharp[p]) score[vertex_of_point[p]] = std::max(0.0f, variation[p]);
    const Adjacency adjacency = build_adjacency(mesh);
    for (std::uint64_t v = 0; v < n; ++v) {
        if (score[v] < 0) continue;
        bool crest = true;
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1] && crest; ++e)
            crest = score[adjacency.neighbours[e]] <= score[v];
        feature[v] = crest;
    }
    return feature;
}

}  // namespace gls
