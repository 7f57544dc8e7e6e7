// Automatic feature detection. Papers: M. Pauly, R. Keiser, M. Gross, "Multi-scale Feature
// Extraction on Point-Sampled Surfaces", Eurographics 2003 (surface variation at several
// scales); L. Kobbelt, M. Botsch, U. Schwanecke, H.-P. Seidel, "Feature Sensitive Surface
// Extraction from Volume Data", SIGGRAPH 2001 (normal-cone opening angle at sharp edges).
// PCL's headers stay in this file.
#include <cmath>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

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
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<std::uint32_t> vertex_of_point;
    cloud->reserve(count);
    for (std::uint64_t v = 0; v < n; ++v)
        if (used[v]) {
            cloud->push_back(pcl::PointXYZ(static_cast<float>(mesh.positions[3 * v] - center[0]),
                                           static_cast<float>(mesh.positions[3 * v + 1] - center[1]),
                                           static_cast<float>(mesh.positions[3 * v + 2] - center[2])));
            vertex_of_point.push_back(static_cast<std::uint32_t>(v));
        }
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(cloud);

    // Multi-scale surface variation: a feature keeps a high variation as the scale grows,
    // noise does not.
    std::vector<std::uint8_t> varied(cloud->size(), 1);
    pcl::PointCloud<pcl::Normal> finest;
    for (int s = 0; s < std::max(1, options.scales); ++s) {
        pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimate;
        estimate.setInputCloud(cloud);
        estimate.setSearchMethod(tree);
        estimate.setRadiusSearch(options.radius * h * std::ldexp(1.0, s));
        pcl::PointCloud<pcl::Normal> normals;
        estimate.compute(normals);
        for (std::size_t p = 0; p < normals.size(); ++p)
            if (!(normals[p].curvature > options.surface_variation)) varied[p] = 0;
        if (s == 0) finest = std::move(normals);
    }

    // Normal cone at the finest scale: the widest angle between unoriented neighbour normals.
    const double cos_limit = std::cos(options.normal_cone_degrees * M_PI / 180.0);
    const double radius = options.radius * h;
    std::vector<std::uint8_t> sharp(cloud->size(), 0);
#pragma omp parallel
    {
        std::vector<int> indices;
        std::vector<float> distances;
#pragma omp for schedule(dynamic, 256)
        for (std::int64_t p = 0; p < static_cast<std::int64_t>(cloud->size()); ++p) {
            const auto& np = finest[p];
            if (!std::isfinite(np.normal_x)) continue;
            tree->radiusSearch((*cloud)[p], radius, indices, distances);
            for (int q : indices) {
                const auto& nq = finest[q];
                if (!std::isfinite(nq.normal_x)) continue;
                const double dot = np.normal_x * nq.normal_x + np.normal_y * nq.normal_y + np.normal_z * nq.normal_z;
                if (std::fabs(dot) < cos_limit) {
                    sharp[p] = 1;
                    break;
                }
            }
        }
    }
    // The tests mark a band as wide as their radius; keep its crest: candidates whose finest
    // surface variation is the largest in their 1-ring.
    std::vector<double> score(n, -1.0);
    for (std::size_t p = 0; p < cloud->size(); ++p)
        if (varied[p] || sharp[p]) score[vertex_of_point[p]] = std::max(0.0f, finest[p].curvature);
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
