// Sharp creases, found on filtered face normals and then smoothed as curves like the open
// boundary, so that an edge keeps its sharpness and loses its noise. Papers: Y. Zheng, H. Fu,
// O. K.-C. Au, C.-L. Tai, "Bilateral Normal Filtering for Mesh Denoising", IEEE TVCG 2011 (the
// normal filter, here with a local spatial scale), whose piecewise-flat normals make the
// dihedral-angle test of a side robust to noise.
#include <algorithm>
#include <cmath>

#include "core/geometry.h"
#include "gls.h"

namespace gls {
namespace {

// Faces sharing a vertex with each face (the face itself included), in ascending order.
struct FaceRings {
    std::vector<std::uint64_t> offsets;
    std::vector<std::uint32_t> faces;
};

FaceRings face_rings(const Mesh& mesh, const VertexFaces& incidence) {
    FaceRings rings;
    const std::uint64_t m = mesh.face_count();
    rings.offsets.assign(m + 1, 0);
    std::vector<std::vector<std::uint32_t>> lists(m);
#pragma omp parallel for schedule(dynamic, 1024)
    for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
        std::vector<std::uint32_t>& list = lists[f];
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
            const std::uint32_t v = mesh.face_indices[c];
            list.insert(list.end(), incidence.faces.begin() + static_cast<std::ptrdiff_t>(incidence.offsets[v]),
                        incidence.faces.begin() + static_cast<std::ptrdiff_t>(incidence.offsets[v + 1]));
        }
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    for (std::uint64_t f = 0; f < m; ++f) rings.offsets[f + 1] = rings.offsets[f] + lists[f].size();
    rings.faces.reserve(rings.offsets[m]);
    for (auto& list : lists) {
        rings.faces.insert(rings.faces.end(), list.begin(), list.end());
        std::vector<std::uint32_t>().swap(list);
    }
    return rings;
}

struct FaceGeometry {
    std::vector<double> normals, centroids, areas;  // 3m, 3m, m
};

FaceGeometry face_geometry(const Mesh& mesh) {
    const std::uint64_t m = mesh.face_count();
    FaceGeometry g;
    g.normals.assign(3 * m, 0.0);
    g.centroids.assign(3 * m, 0.0);
    g.areas.assign(m, 0.0);
    std::vector<const double*> corners;
    for (std::uint64_t f = 0; f < m; ++f) {
        corners.clear();
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            corners.push_back(&mesh.positions[3 * static_cast<std::uint64_t>(mesh.face_indices[c])]);
        add_face_normal(corners.data(), corners.size(), &g.normals[3 * f]);
        const double* n = &g.normals[3 * f];
        g.areas[f] = 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (const double* p : corners)
            for (int c = 0; c < 3; ++c) g.centroids[3 * f + c] += p[c] / static_cast<double>(corners.size());
    }
    normalize_normals(g.normals.data(), m);
    return g;
}

double distance2(const double* a, const double* b) {
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
}

// A crease side with its two faces.
struct Side {
    std::uint32_t a, b, f, g;
};

// Sides shared by exactly two faces (a < b), ascending.
std::vector<Side> interior_sides(const Mesh& mesh) {
    std::vector<Side> all;
    all.reserve(mesh.face_indices.size());
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        for (std::uint64_t c = begin; c < end; ++c) {
            std::uint32_t a = mesh.face_indices[c], b = mesh.face_indices[c + 1 < end ? c + 1 : begin];
            if (a > b) std::swap(a, b);
            if (a != b) all.push_back({a, b, static_cast<std::uint32_t>(f), 0});
        }
    }
    std::sort(all.begin(), all.end(), [](const Side& x, const Side& y) {
        return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.f < y.f;
    });
    std::vector<Side> sides;
    for (std::size_t i = 0; i < all.size();) {
        std::size_t j = i;
        while (j < all.size() && all[j].a == all[i].a && all[j].b == all[i].b) ++j;
        if (j - i == 2) sides.push_back({all[i].a, all[i].b, all[i].f, all[i + 1].f});
        i = j;
    }
    return sides;
}

}  // namespace

int crease_rings(const CreaseOptions& options) {
    // The filter reaches one face ring per iteration (plus the spatial scale's ring), the run
    // test min_sides more rings along the crease.
    return options.filter_iterations + 2 + options.min_sides;
}

std::vector<double> filter_face_normals(const Mesh& mesh, const CreaseOptions& options) {
    const std::uint64_t m = mesh.face_count();
    const FaceGeometry geometry = face_geometry(mesh);
    const FaceRings rings = face_rings(mesh, vertex_faces(mesh));
    // Spatial weights A_g W_s(|c_f - c_g|) do not change between iterations; sigma_s is the
    // face's own mean distance to its ring's centroids (Zheng et al. use the mesh's mean, which
    // a patch cannot know; the local one gives a patch the whole mesh's bits).
    std::vector<double> spatial(rings.faces.size());
#pragma omp parallel for schedule(dynamic, 1024)
    for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
        const double* cf = &geometry.centroids[3 * f];
        double mean = 0;
        std::uint64_t count = 0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k)
            if (rings.faces[k] != f) {
                mean += std::sqrt(distance2(cf, &geometry.centroids[3 * std::uint64_t{rings.faces[k]}]));
                ++count;
            }
        const double sigma = count ? mean / static_cast<double>(count) : 1.0;
        for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k) {
            const std::uint32_t g = rings.faces[k];
            const double d2 = distance2(cf, &geometry.centroids[3 * std::uint64_t{g}]);
            spatial[k] = geometry.areas[g] * (sigma > 0 ? std::exp(-d2 / (2 * sigma * sigma)) : 1.0);
        }
    }
    std::vector<double> normals = geometry.normals, next(3 * m);
    const double range = 2 * options.normal_sigma * options.normal_sigma;
    for (int iteration = 0; iteration < options.filter_iterations; ++iteration) {
#pragma omp parallel for schedule(dynamic, 1024)
        for (std::int64_t f = 0; f < static_cast<std::int64_t>(m); ++f) {
            const double* nf = &normals[3 * f];
            double sum[3] = {0, 0, 0};
            for (std::uint64_t k = rings.offsets[f]; k < rings.offsets[f + 1]; ++k) {
                const double* ng = &normals[3 * std::uint64_t{rings.faces[k]}];
                const double w = spatial[k] * std::exp(-distance2(nf, ng) / range);
                for (int c = 0; c < 3; ++c) sum[c] += w * ng[c];
            }
            for (int c = 0; c < 3; ++c) next[3 * f + c] = sum[c];
        }
        normalize_normals(next.data(), m);
        normals.swap(next);
    }
    return normals;
}

Creases find_creases(const Mesh& mesh, const CreaseOptions& options) {
    Creases result;
    if (mesh.face_count() == 0) return result;
    result.face_normals = filter_face_normals(mesh, options);
    const std::vector<double>& normals = result.face_normals;
    const double cos_limit = std::cos(options.angle_degrees * M_PI / 180.0);
    std::vector<Side> creases;
    for (const Side& side : interior_sides(mesh)) {
        const double* nf = &normals[3 * std::uint64_t{side.f}];
        const double* ng = &normals[3 * std::uint64_t{side.g}];
        if (nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] < cos_limit) creases.push_back(side);
    }
    // The crease graph, to drop short runs (the filter's false creases on curved organic
    // surfaces are short and broken; a part's edges run on).
    const std::uint64_t n = mesh.vertex_count();
    std::vector<std::uint64_t> offsets(n + 1, 0);
    for (const Side& s : creases) ++offsets[s.a + 1], ++offsets[s.b + 1];
    for (std::uint64_t v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
    std::vector<std::uint32_t> next(offsets[n]);
    std::vector<std::uint64_t> fill(offsets.begin(), offsets.end() - 1);
    for (const Side& s : creases) next[fill[s.a]++] = s.b, next[fill[s.b]++] = s.a;
    auto degree = [&](std::uint32_t v) { return offsets[v + 1] - offsets[v]; };
    // Sides along the run from `from` through `to` onwards, up to `limit`, through vertices
    // where the crease neither ends nor branches.
    auto run = [&](std::uint32_t from, std::uint32_t to, int limit) {
        int sides = 0;
        const std::uint32_t start = from;
        while (sides < limit && degree(to) == 2 && to != start) {
            const std::uint32_t after = next[offsets[to]] == from ? next[offsets[to] + 1] : next[offsets[to]];
            from = to;
            to = after;
            ++sides;
        }
        return sides;
    };
    for (const Side& s : creases) {
        const int length = 1 + run(s.a, s.b, options.min_sides) + run(s.b, s.a, options.min_sides);
        if (length < options.min_sides) continue;
        result.sides.push_back(s.a);
        result.sides.push_back(s.b);
    }
    return result;
}

std::vector<double> crease_weights(const Adjacency& adjacency, const Creases& creases, std::vector<double> weights) {
    const std::uint64_t n = adjacency.offsets.size() - 1;
    if (weights.empty()) {
        weights.resize(adjacency.neighbours.size());
        for (std::uint64_t v = 0; v < n; ++v)
            for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
                weights[e] = 1.0 / static_cast<double>(adjacency.offsets[v + 1] - adjacency.offsets[v]);
    }
    std::vector<std::uint8_t> on_crease(adjacency.neighbours.size(), 0);
    std::vector<std::uint32_t> degree(n, 0);
    for (std::uint64_t k = 0; k < creases.side_count(); ++k) {
        const std::uint32_t a = creases.sides[2 * k], b = creases.sides[2 * k + 1];
        on_crease[adjacency.entry(a, b)] = on_crease[adjacency.entry(b, a)] = 1;
        ++degree[a];
        ++degree[b];
    }
    for (std::uint64_t v = 0; v < n; ++v) {
        if (degree[v] < 2) continue;
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
            weights[e] = on_crease[e] ? 1.0 / degree[v] : 0.0;
    }
    return weights;
}

}  // namespace gls
