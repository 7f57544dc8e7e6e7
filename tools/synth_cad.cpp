// CAD-style test parts (see synth_cad.h).
#include "synth_cad.h"

#include <algorithm>
#include <cmath>

namespace gls {
namespace {

struct Builder {
    CadMesh mesh;
    std::vector<double> normal_sums;

    std::uint32_t vertex(double x, double y, double z) {
        mesh.positions.insert(mesh.positions.end(), {x, y, z});
        normal_sums.insert(normal_sums.end(), {0, 0, 0});
        return static_cast<std::uint32_t>(mesh.positions.size() / 3 - 1);
    }
    // Adds triangle a b c, flipped if need be so that its normal points along `outward`.
    void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, const double outward[3]) {
        const double* p = &mesh.positions[3 * std::size_t{a}];
        const double* q = &mesh.positions[3 * std::size_t{b}];
        const double* r = &mesh.positions[3 * std::size_t{c}];
        const double u[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
        const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        if (n[0] * outward[0] + n[1] * outward[1] + n[2] * outward[2] < 0) std::swap(b, c);
        mesh.triangles.insert(mesh.triangles.end(), {a, b, c});
        // The face's unit normal counts once per corner: on an edge the mean bisects the faces.
        for (std::uint32_t corner : {a, b, c})
            for (int k = 0; k < 3; ++k) normal_sums[3 * std::size_t{corner} + k] += outward[k];
    }
    void quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d, const double outward[3]) {
        triangle(a, b, c, outward);
        triangle(a, c, d, outward);
    }
    CadMesh finish() {
        mesh.normals = normal_sums;
        for (std::size_t v = 0; v < mesh.normals.size(); v += 3) {
            double* n = &mesh.normals[v];
            const double length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            for (int k = 0; k < 3; ++k) n[k] = length > 0 ? n[k] / length : 0.0;
        }
        return std::move(mesh);
    }
};

constexpr double up[3] = {0, 0, 1}, down[3] = {0, 0, -1};

}  // namespace

CadMesh mesh_plate(std::uint64_t target_vertices) {
    constexpr int cells_x = 3, cells_y = 2;
    constexpr double radius = 0.3, thickness = 0.5;
    constexpr int cells = cells_x * cells_y, grid = (cells_x + 1) * (cells_y + 1);
    // Circle points per hole, a multiple of 4 so that each quadrant fans to one corner.
    const std::uint64_t per_hole = std::max<std::uint64_t>(
        8, (target_vertices > 2 * std::uint64_t{grid} ? target_vertices - 2 * std::uint64_t{grid} : 0) /
               (2 * std::uint64_t{cells}));
    const int segments = static_cast<int>(std::max<std::uint64_t>(8, per_hole / 4 * 4));
    Builder b;
    std::uint32_t corner[2][cells_y + 1][cells_x + 1];
    for (int level = 0; level < 2; ++level)
        for (int j = 0; j <= cells_y; ++j)
            for (int i = 0; i <= cells_x; ++i) corner[level][j][i] = b.vertex(i, j, level * thickness);
    for (int j = 0; j < cells_y; ++j)
        for (int i = 0; i < cells_x; ++i) {
            const double cx = i + 0.5, cy = j + 0.5;
            std::vector<std::uint32_t> ring[2];
            for (int level = 0; level < 2; ++level)
                for (int k = 0; k < segments; ++k) {
                    const double angle = 2 * M_PI * (k + 0.5) / segments;
                    ring[level].push_back(
                        b.vertex(cx + radius * std::cos(angle), cy + radius * std::sin(angle), level * thickness));
                }
            for (int level = 0; level < 2; ++level) {
                const double* outward = level ? up : down;
                // The cell's corners in the order of the quadrants they face: 45, 135, 225, 315 degrees.
                const std::uint32_t corners[4] = {corner[level][j + 1][i + 1], corner[level][j + 1][i],
                                                  corner[level][j][i], corner[level][j][i + 1]};
                for (int k = 0; k < segments; ++k) {
                    const int next = (k + 1) % segments, q = 4 * k / segments, q_next = 4 * next / segments;
                    b.triangle(ring[level][k], corners[q], ring[level][next], outward);
                    if (q_next != q) b.triangle(ring[level][next], corners[q], corners[q_next], outward);
                }
            }
            for (int k = 0; k < segments; ++k) {
                const int next = (k + 1) % segments;
                const double angle = 2 * M_PI * (k + 1.0) / segments;
                const double inward[3] = {-std::cos(angle), -std::sin(angle), 0};  // into the hole: out of the part
                b.quad(ring[0][k], ring[0][next], ring[1][next], ring[1][k], inward);
            }
        }
    // The outer walls: one quad per cell side along the rim.
    auto wall = [&](int i0, int j0, int i1, int j1, const double outward[3]) {
        b.quad(corner[0][j0][i0], corner[0][j1][i1], corner[1][j1][i1], corner[1][j0][i0], outward);
    };
    const double south[3] = {0, -1, 0}, north[3] = {0, 1, 0}, west[3] = {-1, 0, 0}, east[3] = {1, 0, 0};
    for (int i = 0; i < cells_x; ++i) {
        wall(i, 0, i + 1, 0, south);
        wall(i, cells_y, i + 1, cells_y, north);
    }
    for (int j = 0; j < cells_y; ++j) {
        wall(0, j, 0, j + 1, west);
        wall(cells_x, j, cells_x, j + 1, east);
    }
    return b.finish();
}

CadMesh mesh_cylinder(std::uint64_t target_vertices) {
    const int segments =
        static_cast<int>(std::max<std::uint64_t>(8, target_vertices > 2 ? (target_vertices - 2) / 2 : 0));
    Builder b;
    std::vector<std::uint32_t> ring[2];
    std::uint32_t centre[2];
    for (int level = 0; level < 2; ++level) {
        centre[level] = b.vertex(0, 0, 2.0 * level - 1.0);
        for (int k = 0; k < segments; ++k) {
            const double angle = 2 * M_PI * k / segments;
            ring[level].push_back(b.vertex(std::cos(angle), std::sin(angle), 2.0 * level - 1.0));
        }
    }
    for (int k = 0; k < segments; ++k) {
        const int next = (k + 1) % segments;
        b.triangle(centre[0], ring[0][k], ring[0][next], down);
        b.triangle(centre[1], ring[1][k], ring[1][next], up);
        const double angle = 2 * M_PI * (k + 0.5) / segments;
        const double outward[3] = {std::cos(angle), std::sin(angle), 0};
        b.quad(ring[0][k], ring[0][next], ring[1][next], ring[1][k], outward);
    }
    return b.finish();
}

}  // namespace gls
