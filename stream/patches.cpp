// Patch driver: partition, per-patch GLS solves with held rims, partition-of-unity blending,
// additive Schwarz passes. See stream.h for the method and its references.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "partition/partition.h"
#include "solve/gls.h"
#include "stream.h"

namespace gls {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

struct PatchResult {
    std::vector<std::uint32_t> vertices;  // global ids, ascending, within the blend rings
    std::vector<double> positions;
    std::vector<double> weights;
    std::int64_t iterations = 0;
    double residual = 0;
    std::uint64_t region = 0;
};

// Per-thread scratch sized to the whole mesh, reset after each patch.
struct Scratch {
    std::vector<std::int32_t> ring;
    std::vector<std::uint32_t> local;
    explicit Scratch(std::uint64_t n) : ring(n, -1), local(n, 0) {}
};

PatchResult solve_patch(const Mesh& mesh, const Adjacency& adjacency, const std::vector<std::uint64_t>& face_offsets,
                        const std::vector<std::uint32_t>& faces, const std::vector<std::uint32_t>& core,
                        const std::vector<std::uint8_t>& held, const std::vector<std::uint8_t>& feature,
                        const std::vector<double>& current, int rings, int blend_rings, const SmoothOptions& options,
                        Scratch& scratch) {
    // Rings 0 (core) .. rings + 1 by breadth-first search.
    std::vector<std::uint32_t> region(core.begin(), core.end());
    for (std::uint32_t v : core) scratch.ring[v] = 0;
    std::size_t frontier_begin = 0;
    for (int r = 1; r <= rings + 1; ++r) {
        const std::size_t frontier_end = region.size();
        for (std::size_t i = frontier_begin; i < frontier_end; ++i) {
            const std::uint32_t v = region[i];
            for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e) {
                const std::uint32_t u = adjacency.neighbours[e];
                if (scratch.ring[u] >= 0) continue;
                scratch.ring[u] = r;
                region.push_back(u);
            }
        }
        frontier_begin = frontier_end;
    }
    std::sort(region.begin(), region.end());
    for (std::size_t i = 0; i < region.size(); ++i) scratch.local[region[i]] = static_cast<std::uint32_t>(i);

    Mesh local;
    local.positions.resize(3 * region.size());
    local.face_offsets.push_back(0);
    Constraints constraints;
    constraints.fixed.resize(region.size());
    constraints.fixed_positions.resize(3 * region.size());
    if (!feature.empty()) constraints.feature.resize(region.size());
    for (std::size_t i = 0; i < region.size(); ++i) {
        const std::uint32_t v = region[i];
        for (int c = 0; c < 3; ++c) {
            local.positions[3 * i + c] = mesh.positions[3 * v + c];
            constraints.fixed_positions[3 * i + c] = current[3 * v + c];
        }
        constraints.fixed[i] = held[v] || scratch.ring[v] >= rings;
        if (!feature.empty()) constraints.feature[i] = feature[v];
        // Faces entirely inside the region, each taken once at its smallest corner.
        for (std::uint64_t k = face_offsets[v]; k < face_offsets[v + 1]; ++k) {
            const std::uint32_t f = faces[k];
            if (k > face_offsets[v] && faces[k - 1] == f) continue;
            bool inside = true, smallest = true;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
                const std::uint32_t u = mesh.face_indices[c];
                inside = inside && scratch.ring[u] >= 0;
                smallest = smallest && u >= v;
            }
            if (!inside || !smallest) continue;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                local.face_indices.push_back(scratch.local[mesh.face_indices[c]]);
            local.face_offsets.push_back(local.face_indices.size());
        }
    }
    SmoothOptions patch_options = options;
    patch_options.smooth_boundaries = false;  // done globally before the patches
    const SmoothResult solved = smooth(local, constraints, patch_options);

    PatchResult result;
    result.iterations = solved.iterations;
    result.residual = solved.residual;
    result.region = region.size();
    for (std::size_t i = 0; i < region.size(); ++i) {
        const std::uint32_t v = region[i];
        const int r = scratch.ring[v];
        if (r <= blend_rings) {
            result.vertices.push_back(v);
            for (int c = 0; c < 3; ++c) result.positions.push_back(solved.positions[3 * i + c]);
            result.weights.push_back(0.5 * (1.0 + std::cos(M_PI * r / (blend_rings + 1.0))));
        }
        scratch.ring[v] = -1;
    }
    return result;
}

}  // namespace

int default_halo_rings(double lambda) {
    if (!(lambda > 0)) return 64;
    return std::max(4, static_cast<int>(std::ceil(4.8 / std::sqrt(lambda))));
}

SmoothResult smooth_patches(const Mesh& mesh, const Constraints& constraints, const PatchOptions& options,
                            PatchReport* report) {
    const std::uint64_t n = mesh.vertex_count();
    if (options.passes < 1) throw Error("passes must be at least 1");
    if (options.patch_vertices < 1) throw Error("patch size must be at least 1 vertex");
    if (!constraints.fixed.empty() && constraints.fixed.size() != n) throw Error("fixed mask size != vertex count");
    if (!constraints.fixed_positions.empty() && constraints.fixed_positions.size() != 3 * n)
        throw Error("fixed positions size != 3 * vertex count");
    const int rings = options.halo_rings > 0 ? options.halo_rings : default_halo_rings(options.smooth.barycenter_weight);
    const int blend_rings = std::max(1, rings / 4);
    PatchReport local_report;
    PatchReport& stats = report ? *report : local_report;
    stats = PatchReport{};
    stats.halo_rings = rings;
    stats.passes = options.passes;
    SmoothResult result;
    if (n == 0) return result;

    auto start = std::chrono::steady_clock::now();
    double lo[3], hi[3];
    for (int c = 0; c < 3; ++c) lo[c] = hi[c] = mesh.positions[c];
    for (std::uint64_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) {
            lo[c] = std::min(lo[c], mesh.positions[3 * v + c]);
            hi[c] = std::max(hi[c], mesh.positions[3 * v + c]);
        }
    SpatialPartition partition(lo, hi, n, options.patch_vertices);
    partition.count(mesh.positions.data(), n);
    const std::uint32_t patches = partition.split();
    std::vector<std::uint32_t> patch_of(n);
    partition.assign(mesh.positions.data(), n, patch_of.data());
    std::vector<std::vector<std::uint32_t>> cores(patches);
    for (std::uint64_t v = 0; v < n; ++v) cores[patch_of[v]].push_back(static_cast<std::uint32_t>(v));
    std::vector<std::uint32_t>().swap(patch_of);
    stats.patches = patches;

    const Adjacency adjacency = build_adjacency(mesh);
    std::vector<std::uint64_t> face_offsets;
    std::vector<std::uint32_t> faces;
    vertex_faces(mesh, face_offsets, faces);

    // Held vertices: the user's, and the boundary curves smoothed globally first.
    std::vector<std::uint8_t> held = constraints.fixed.empty() ? std::vector<std::uint8_t>(n, 0) : constraints.fixed;
    std::vector<double> current = mesh.positions;
    if (!constraints.fixed_positions.empty())
        for (std::uint64_t v = 0; v < n; ++v)
            if (held[v])
                for (int c = 0; c < 3; ++c) current[3 * v + c] = constraints.fixed_positions[3 * v + c];
    if (options.smooth.smooth_boundaries) {
        const BoundaryCurves boundary = smooth_boundary_curves(mesh, adjacency, constraints, options.smooth);
        for (std::uint64_t v = 0; v < n; ++v)
            if (boundary.boundary[v]) {
                held[v] = 1;
                for (int c = 0; c < 3; ++c) current[3 * v + c] = boundary.positions[3 * v + c];
            }
        result.boundary_vertices = boundary.vertices;
        result.boundary_curves = boundary.curves;
    }
    stats.partition_seconds = seconds_since(start);

    SmoothOptions patch_options = options.smooth;
    patch_options.progress = nullptr;  // progress is counted in patches here
    std::uint64_t patches_done = 0;
    std::int64_t iteration_sum = 0;
    for (int pass = 0; pass < options.passes; ++pass) {
        start = std::chrono::steady_clock::now();
        std::vector<PatchResult> solved(patches);
#pragma omp parallel
        {
            Scratch scratch(n);
#pragma omp for schedule(dynamic, 1)
            for (std::int64_t p = 0; p < static_cast<std::int64_t>(patches); ++p)
            {
                solved[p] = solve_patch(mesh, adjacency, face_offsets, faces, cores[p], held, constraints.feature,
                                        current, rings, blend_rings, patch_options, scratch);
                if (options.smooth.progress) {
#pragma omp critical(gls_patch_progress)
                    options.smooth.progress("patches", static_cast<double>(++patches_done) /
                                                           (static_cast<double>(patches) * options.passes));
                }
            }
        }
        stats.solve_seconds += seconds_since(start);
        start = std::chrono::steady_clock::now();
        // Blend in patch order, so the sums do not depend on the thread count.
        std::vector<double> sum(3 * n, 0.0), weight(n, 0.0);
        for (const PatchResult& patch : solved) {
            for (std::size_t i = 0; i < patch.vertices.size(); ++i) {
                const std::uint32_t v = patch.vertices[i];
                weight[v] += patch.weights[i];
                for (int c = 0; c < 3; ++c) sum[3 * v + c] += patch.weights[i] * patch.positions[3 * i + c];
            }
            stats.max_iterations = std::max(stats.max_iterations, patch.iterations);
            stats.max_residual = std::max(stats.max_residual, patch.residual);
            stats.max_patch_vertices = std::max(stats.max_patch_vertices, patch.region);
            iteration_sum += patch.iterations;
        }
        for (std::uint64_t v = 0; v < n; ++v) {
            const bool isolated = adjacency.offsets[v + 1] == adjacency.offsets[v];
            if (held[v] || isolated) continue;  // exactly where they are held
            for (int c = 0; c < 3; ++c) current[3 * v + c] = sum[3 * v + c] / weight[v];
        }
        stats.blend_seconds += seconds_since(start);
    }
    stats.mean_iterations = static_cast<double>(iteration_sum) / (static_cast<double>(patches) * options.passes);
    for (std::uint64_t v = 0; v < n; ++v) {
        const bool isolated = adjacency.offsets[v + 1] == adjacency.offsets[v];
        result.fixed_vertices += isolated || (!constraints.fixed.empty() && constraints.fixed[v]);
        result.feature_vertices += !constraints.feature.empty() && constraints.feature[v] && !held[v] && !isolated;
    }
    result.iterations = stats.max_iterations;
    result.residual = stats.max_residual;
    result.positions = std::move(current);
    return result;
}

}  // namespace gls
