// The PCL part of the paper's point-type feature detection (module libgls-pcl.so, see
// core/module.h; features.cpp has the rest). Papers: M. Pauly, R. Keiser, M. Gross, "Multi-scale
// Feature Extraction on Point-Sampled Surfaces", Eurographics 2003 (surface variation at several
// scales); L. Kobbelt, M. Botsch, U. Schwanecke, H.-P. Seidel, "Feature Sensitive Surface
// Extraction from Volume Data", SIGGRAPH 2001 (normal-cone opening angle at sharp edges).
#include <cmath>
#include <cstdint>
#include <vector>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

// For `count` points (xyz, 3 floats each): varied[p] = 1 where the surface variation exceeds
// `surface_variation` at every radius radius * 2^s, s < scales; sharp[p] = 1 where the finest
// neighbourhood's unoriented normals open wider than acos(cos_limit); variation[p] the finest
// surface variation.
extern "C" void gls_point_features(const float* xyz, std::uint64_t count, double radius, int scales,
                                   double surface_variation, double cos_limit, std::uint8_t* varied,
                                   std::uint8_t* sharp, float* variation) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(count);
    for (std::uint64_t p = 0; p < count; ++p)
        cloud->push_back(pcl::PointXYZ(xyz[3 * p], xyz[3 * p + 1], xyz[3 * p + 2]));
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(cloud);

    // Multi-scale surface variation: a feature keeps a high variation as the scale grows,
    // noise does not.
    for (std::uint64_t p = 0; p < count; ++p) varied[p] = 1;
    pcl::PointCloud<pcl::Normal> finest;
    for (int s = 0; s < std::max(1, scales); ++s) {
        pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimate;
        estimate.setInputCloud(cloud);
        estimate.setSearchMethod(tree);
        estimate.setRadiusSearch(radius * std::ldexp(1.0, s));
        pcl::PointCloud<pcl::Normal> normals;
        estimate.compute(normals);
        for (std::size_t p = 0; p < normals.size(); ++p)
            if (!(normals[p].curvature > surface_variation)) varied[p] = 0;
        if (s == 0) finest = std::move(normals);
    }

    // Normal cone at the finest scale: the widest angle between unoriented neighbour normals.
#pragma omp parallel
    {
        std::vector<int> indices;
        std::vector<float> distances;
#pragma omp for schedule(dynamic, 256)
        for (std::int64_t p = 0; p < static_cast<std::int64_t>(cloud->size()); ++p) {
            sharp[p] = 0;
            const auto& np = finest[p];
            variation[p] = np.curvature;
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
}
