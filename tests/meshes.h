// Small meshes made by the tests (no binary files in the repository).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "io/ply.h"
#include "tools/synth.h"

namespace test_meshes {

inline gls::Mesh from(std::vector<double> positions, const std::vector<std::vector<std::uint32_t>>& faces) {
    gls::Mesh mesh;
    mesh.positions = std::move(positions);
    mesh.face_offsets.push_back(0);
    for (const auto& f : faces) {
        mesh.face_indices.insert(mesh.face_indices.end(), f.begin(), f.end());
        mesh.face_offsets.push_back(mesh.face_indices.size());
    }
    return mesh;
}

inline gls::Mesh triangle() { return from({0, 0, 0, 1, 0, 0, 0.2, 0.9, 0.1}, {{0, 1, 2}}); }

inline gls::Mesh tetrahedron() {
    return from({0, 0, 0, 1, 0.1, 0, 0.2, 1, 0, 0.3, 0.2, 1.1}, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}});
}

/// A strip of 2 x `columns` vertices, triangulated, with noisy z.
inline gls::Mesh strip(int columns, unsigned seed = 7) {
    std::mt19937 random(seed);
    std::normal_distribution<double> noise(0.0, 0.1);
    std::vector<double> p;
    for (int c = 0; c < columns; ++c)
        for (int r = 0; r < 2; ++r) {
            p.push_back(c);
            p.push_back(r);
            p.push_back(noise(random));
        }
    std::vector<std::vector<std::uint32_t>> faces;
    for (std::uint32_t c = 0; c + 1 < static_cast<std::uint32_t>(columns); ++c) {
        faces.push_back({2 * c, 2 * c + 2, 2 * c + 3});
        faces.push_back({2 * c, 2 * c + 3, 2 * c + 1});
    }
    return from(p, faces);
}

/// A noisy grid of quads and triangles (polygons mixed), `n` x `n` vertices.
inline gls::Mesh mixed_grid(int n, unsigned seed = 3) {
    std::mt19937 random(seed);
    std::normal_distribution<double> noise(0.0, 0.05);
    std::vector<double> p;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            p.push_back(i + noise(random));
            p.push_back(j + noise(random));
            p.push_back(0.3 * std::sin(0.5 * i) + noise(random));
        }
    std::vector<std::vector<std::uint32_t>> faces;
    auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * n + i); };
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            if ((i + j) % 3 == 0) {
                faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
            } else {
                faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
                faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
            }
        }
    return from(p, faces);
}

/// Non-manifold: three triangles on one edge (a fin), a bow-tie vertex, an isolated vertex,
/// a degenerate face with a repeated corner, and a second component.
inline gls::Mesh non_manifold() {
    return from(
        {0,   0, 0, 1, 0,   0,   0.5, 1, 0.1, 0.5, -1,  0.05, 0.5, 0.1, 1,  // fin 0-1 with 2, 3, 4
         1.5, 1, 0, 2, 0.1, 0.2,                                            // bow-tie at 1: 1, 5, 6
         9,   9, 9,                                                         // isolated 7
         3,   0, 0, 4, 0,   0.1, 3.5, 1, 0,   3.5, 0.3, 0.8},               // tetra 8-11
        {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {1, 5, 6}, {1, 6, 6}, {8, 10, 9}, {8, 9, 11}, {9, 10, 11}, {10, 8, 11}});
}

/// `pages` triangles on the edge 0-1, each with its own third corner: with 300 the edge's
/// face count passes what Adjacency::edge_faces holds (255), so products walk the faces.
inline gls::Mesh book(std::uint32_t pages) {
    std::vector<double> p = {0, 0, 0, 1, 0, 0};
    std::vector<std::vector<std::uint32_t>> faces;
    for (std::uint32_t k = 0; k < pages; ++k) {
        const double angle = 2 * M_PI * k / pages;
        p.insert(p.end(), {0.5 + 0.01 * std::sin(3.0 * k), std::cos(angle), std::sin(angle)});
        faces.push_back({0, 1, 2 + k});
    }
    return from(p, faces);
}

/// A synthetic noisy scan with its ground truth.
inline gls::SynthMeshes synthetic(gls::SynthShape shape, std::uint64_t vertices, double noise = 0.3) {
    gls::SynthOptions o;
    o.shape = shape;
    o.vertices = vertices;
    o.noise = noise;
    return gls::make_synthetic(o);
}

}  // namespace test_meshes
