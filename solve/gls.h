// gls solve: Global Laplacian Smoothing of one mesh or one patch.
//
// Z. Ji, L. Liu, G. Wang, "A Global Laplacian Smoothing Approach with Feature Preservation",
// CAD/CG 2005. The smoothed positions X' minimise
//     |L X'|^2 + omega^2 sum_{k in features} |x'_k - x_k|^2
//              + lambda^2 sum_{faces t} |sum_{i in t} x'_i - sum_{i in t} x_i|^2
// with hard-constrained (fixed) vertices eliminated. The normal equations
//     (L^T L + omega^2 C^T C + lambda^2 Z^T Z) X' = omega^2 C^T X_F + lambda^2 Z^T Z X
// are assembled directly (no A^T A product of triplets) and solved either by
// Jacobi-preconditioned conjugate gradients (three right-hand sides in one pass over the
// matrix, warm-started from the input) or by a sparse Cholesky factorisation (the reference).
//
// Polygons: a k-gon's barycenter constraint is its k-corner sum (no fan triangulation), and its
// edges are the k sides. Open boundaries are first smoothed as curves (a 1-D GLS per loop,
// edge-center constraints lambda*(x_a + x_b), corners weighted by omega) and then held fixed.
// Vertices without neighbours stay where they are. A patch solve is this same call on the
// patch's submesh with its rim marked fixed.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "../io/ply.h"

namespace gls {

enum class LaplacianWeights : std::uint8_t {
    uniform,      ///< w_ij = 1 / deg(i) (the paper's default)
    cotangent,    ///< (cot a_ij + cot b_ij), negative values clamped to 0, normalised to sum 1
    edge_length,  ///< 1 / |x_i - x_j|, normalised to sum 1
};

enum class SolverKind : std::uint8_t { conjugate_gradient, direct };

struct SmoothOptions {
    double barycenter_weight = 0.05;  ///< lambda: larger keeps more detail (paper: 0.03-0.3)
    double feature_weight = 5.0;      ///< omega: 5 almost interpolates feature vertices, 1 lets them drift
    LaplacianWeights weights = LaplacianWeights::uniform;
    SolverKind solver = SolverKind::conjugate_gradient;
    double tolerance = 1e-7;          ///< CG stop: |b - M X'|_F <= tolerance * |b|_F (positions centred)
    std::int64_t max_iterations = 10000;  ///< CG iteration cap; reaching it is reported, not thrown
    bool smooth_boundaries = true;    ///< smooth open boundary loops as curves first, then fix them
};

/// Per-vertex flags; an empty vector means "none".
struct Constraints {
    std::vector<std::uint8_t> feature;  ///< feature vertices (soft, weight omega)
    std::vector<std::uint8_t> fixed;    ///< hard constraints: these keep their input positions
};

struct SmoothResult {
    std::vector<double> positions;        ///< 3 * vertex count, smoothed
    std::uint64_t feature_vertices = 0;
    std::uint64_t fixed_vertices = 0;     ///< hard-constrained, including isolated vertices
    std::uint64_t boundary_vertices = 0;  ///< smoothed as curves, then held fixed
    std::uint64_t boundary_curves = 0;
    std::int64_t iterations = 0;          ///< CG iterations of the surface solve (0 for direct)
    double residual = 0;                  ///< final relative residual of the surface solve
    double assemble_seconds = 0;
    double solve_seconds = 0;
};

/// Smooths `mesh` (positions 3n, faces of >= 3 corners, or 2-corner edges for curves).
/// Throws gls::Error if lambda = 0 leaves a connected component with no feature and no fixed
/// vertex (the system is singular: that component would collapse to a point).
SmoothResult smooth(const Mesh& mesh, const Constraints& constraints, const SmoothOptions& options);

/// Automatic feature detection (the paper's point-type step), robust to noise because every
/// test runs at neighbourhood radii several mean edge lengths h wide, above the noise.
/// Multi-scale surface variation (Pauly, Keiser, Gross 2003): sigma = l0 / (l0 + l1 + l2) of
/// the neighbourhood covariance, from PCL's normal estimation; and a normal-cone test
/// (sharp edges, Kobbelt et al. 2001): the widest angle between neighbourhood normals.
struct FeatureOptions {
    double radius = 4.0;              ///< finest neighbourhood radius, in mean edge lengths h
    int scales = 2;                   ///< radii radius * 2^s, s < scales; sigma must be high at all
    double surface_variation = 0.05;  ///< sigma threshold (0 flat .. 1/3 isotropic)
    double normal_cone_degrees = 40;  ///< sharp edge if neighbourhood normals open wider than this
};
/// Returns a per-vertex feature mask (vertices in no face are never features).
std::vector<std::uint8_t> detect_features(const Mesh& mesh, const FeatureOptions& options = {});

/// Mean length of the mesh's distinct edges (0 for a mesh without edges).
double mean_edge_length(const Mesh& mesh);

// --- Building blocks, exposed for patch solvers and tests --------------------------------

/// Square sparse matrix in compressed rows, columns sorted within each row.
struct SparseMatrix {
    std::uint64_t rows = 0;
    std::vector<std::uint64_t> row_offsets;  ///< rows + 1
    std::vector<std::int32_t> columns;
    std::vector<double> values;
};

/// 1-ring graph of a mesh: `neighbours[offsets[v] .. offsets[v+1])` sorted and deduplicated;
/// `edge_faces` counts the face sides along each (v, neighbour) entry (1 = boundary edge).
struct Adjacency {
    std::vector<std::uint64_t> offsets;
    std::vector<std::uint32_t> neighbours;
    std::vector<std::uint32_t> edge_faces;
};
Adjacency build_adjacency(const Mesh& mesh);

/// Umbrella Laplacian L (n x n): row i is e_i - sum_j w_ij e_j with sum_j w_ij = 1; an
/// isolated vertex has a zero row.
SparseMatrix laplacian(const Mesh& mesh, const Adjacency& adjacency, LaplacianWeights weights);

/// The GLS normal equations over the free vertices. `rhs` is 3 * unknowns (x y z interleaved).
struct GlsSystem {
    SparseMatrix matrix;
    std::vector<double> rhs;
    std::vector<std::int64_t> unknown_of_vertex;  ///< -1 for fixed vertices
    std::vector<std::uint32_t> vertex_of_unknown;
};

/// Assembles the system. `data` are the noisy positions x (used by feature and barycenter
/// terms); `fixed_values` give the positions of fixed vertices (3n, may equal `data`);
/// `feature` and `fixed` are per-vertex flags (empty = none).
GlsSystem assemble_system(const Mesh& mesh, const Adjacency& adjacency, const SparseMatrix& laplacian,
                          const std::vector<double>& data, const std::vector<double>& fixed_values,
                          const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                          const SmoothOptions& options);

struct SolveReport {
    std::int64_t iterations = 0;
    double residual = 0;  ///< |b - M x|_F / |b|_F at the end
};

/// Jacobi-preconditioned CG for 3 right-hand sides at once. `x` (3 * rows) holds the start on
/// entry and the solution on return. Deterministic for any thread count.
SolveReport solve_cg(const SparseMatrix& matrix, const std::vector<double>& rhs, std::vector<double>& x,
                     double tolerance, std::int64_t max_iterations);

/// Sparse Cholesky (LDL^T, AMD ordering) of the same system; throws gls::Error if the matrix
/// is not positive definite.
SolveReport solve_direct(const SparseMatrix& matrix, const std::vector<double>& rhs, std::vector<double>& x);

/// y = M x for 3 interleaved columns.
void multiply(const SparseMatrix& matrix, const std::vector<double>& x, std::vector<double>& y);

/// Open boundary of a mesh as curves: each side used by exactly one face becomes a 2-corner
/// "face" of the returned mesh over the same vertex numbering.
Mesh boundary_curves(const Mesh& mesh, const Adjacency& adjacency);

}  // namespace gls
