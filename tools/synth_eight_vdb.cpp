// "8" shape: the zero level set of min(torus(x + 1), torus(x - 1)), sampled into a narrow-band
// OpenVDB level set and meshed with openvdb::tools::volumeToMesh (dual contouring of the band).
// Part of module libgls-vdb.so (see core/module.h).
#include <cmath>
#include <cstdint>
#include <vector>

#include <openvdb/openvdb.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>

namespace gls {
namespace {

double torus_distance(double x, double y, double z) {
    const double ring = std::sqrt(x * x + y * y) - 1.0;
    return std::sqrt(ring * ring + z * z) - 0.4;
}

double eight_distance(double x, double y, double z) {
    return std::min(torus_distance(x + 1.0, y, z), torus_distance(x - 1.0, y, z));
}

// mesh_eight() of synth_eight.h.
void mesh_eight_vdb(std::uint64_t target_vertices, std::vector<double>& positions, std::vector<double>& normals,
                    std::vector<std::uint32_t>& triangles) {
    openvdb::initialize();
    // Area of two fused tori is about 2 * 4 pi^2 * 1 * 0.4; the mesher puts about one vertex
    // per voxel of surface.
    const double area = 2 * 4 * M_PI * M_PI * 0.4 * 0.68;
    const double voxel = std::sqrt(area / static_cast<double>(target_vertices));
    const float band = 3.0f * static_cast<float>(voxel);
    auto grid = openvdb::FloatGrid::create(band);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    auto accessor = grid->getAccessor();
    const int nx = static_cast<int>(std::ceil(2.5 / voxel)) + 4;
    const int ny = static_cast<int>(std::ceil(1.5 / voxel)) + 4;
    const int nz = static_cast<int>(std::ceil(0.45 / voxel)) + 4;
    for (int i = -nx; i <= nx; ++i)
        for (int j = -ny; j <= ny; ++j)
            for (int k = -nz; k <= nz; ++k) {
                const double d = eight_distance(i * voxel, j * voxel, k * voxel);
                if (std::fabs(d) < band) accessor.setValue(openvdb::Coord(i, j, k), static_cast<float>(d));
            }
    openvdb::tools::signedFloodFill(grid->tree());

    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);

    positions.resize(3 * points.size());
    normals.resize(3 * points.size());
    const double e = 1e-6;
    for (std::size_t v = 0; v < points.size(); ++v) {
        const double x = points[v][0], y = points[v][1], z = points[v][2];
        double g[3] = {eight_distance(x + e, y, z) - eight_distance(x - e, y, z),
                       eight_distance(x, y + e, z) - eight_distance(x, y - e, z),
                       eight_distance(x, y, z + e) - eight_distance(x, y, z - e)};
        const double length = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        for (int c = 0; c < 3; ++c) {
            positions[3 * v + c] = points[v][c];
            normals[3 * v + c] = length > 0 ? g[c] / length : 0.0;
        }
    }
    triangles.clear();
    triangles.reserve(3 * (tris.size() + 2 * quads.size()));
    auto push = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        triangles.push_back(a);
        triangles.push_back(b);
        triangles.push_back(c);
    };
    for (const auto& t : tris) push(t[0], t[1], t[2]);
    for (const auto& q : quads) {
        push(q[0], q[1], q[2]);
        push(q[0], q[2], q[3]);
    }
    // Orient outward: compare the first triangles' normals with the implicit's gradient.
    double agreement = 0;
    for (std::size_t f = 0; f < triangles.size() / 3; ++f) {
        const double* a = &positions[3 * std::size_t{triangles[3 * f]}];
        const double* b = &positions[3 * std::size_t{triangles[3 * f + 1]}];
        const double* c = &positions[3 * std::size_t{triangles[3 * f + 2]}];
        const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        const double* g = &normals[3 * std::size_t{triangles[3 * f]}];
        agreement += n[0] * g[0] + n[1] * g[1] + n[2] * g[2];
    }
    if (agreement < 0)
        for (std::size_t f = 0; f < triangles.size() / 3; ++f) std::swap(triangles[3 * f + 1], triangles[3 * f + 2]);
}

}  // namespace
}  // namespace gls

extern "C" void gls_mesh_eight(std::uint64_t target_vertices, std::vector<double>* positions,
                               std::vector<double>* normals, std::vector<std::uint32_t>* triangles) {
    gls::mesh_eight_vdb(target_vertices, *positions, *normals, *triangles);
}
