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

#include "../core/error.h"
#include "../core/geometry.h"
#include "../core/mesh.h"

namespace gls {

enum class LaplacianWeights : std::uint8_t {
    uniform,      ///< w_ij = 1 / deg(i) (the paper's default)
    cotangent,    ///< (cot a_ij + cot b_ij), negative values clamped to 0, normalised to sum 1
    edge_length,  ///< 1 / |x_i - x_j|, normalised to sum 1
    /// Cotangent weights of the positions after presmoothing_steps explicit cotangent steps
    /// x_i <- (x_i + sum_j w_ij x_j) / 2: noise of a few tenths of h bends a long thin
    /// triangle's angles less once the surface is a little smoother (bench/irregular.cpp).
    smoothed_cotangent,
    /// uniform, or smoothed_cotangent on an irregular mesh (more than irregular_thin_share of
    /// its faces thin); see resolve_weights().
    automatic,
};
/// Explicit smoothing steps before smoothed_cotangent's weights are taken: 2 measured best on
/// the CAD-style plate and cylinder of `gls synth` (more steps round their rims).
inline constexpr int presmoothing_steps = 2;
/// The weighting `requested` stands for on a mesh with `thin_faces` thin faces of `faces`:
/// automatic becomes uniform (the paper's, best on scans: under 5% thin faces) or, above
/// irregular_thin_share, smoothed_cotangent; any other kind is itself. Out of core the counts
/// are the whole scan's, so every patch uses the same kind.
LaplacianWeights resolve_weights(LaplacianWeights requested, std::uint64_t thin_faces, std::uint64_t faces);
/// The weighting's name in options and reports: uniform, cotangent, edge, smoothed-cotangent, auto.
const char* weights_name(LaplacianWeights kind);
/// The weighting named `name` (as weights_name() gives); throws gls::InputError naming the choices.
LaplacianWeights weights_from_name(const std::string& name);

enum class SolverKind : std::uint8_t { conjugate_gradient, direct };
/// CG preconditioner: Jacobi (the diagonal, matrix free) or incomplete Cholesky IC(0) of the
/// assembled matrix (about 5x fewer iterations at lambda 0.01, for a setup of a few Jacobi
/// solves' worth); automatic picks IC(0) below lambda 0.02, where Jacobi needs hundreds.
enum class Preconditioner : std::uint8_t { automatic, jacobi, incomplete_cholesky };
struct SmoothOptions;
/// Whether the CG solve of `options` uses IC(0) (automatic: lambda < 0.02; the solve still
/// keeps Jacobi where a fan's hub would make the assembled matrix too large).
bool uses_incomplete_cholesky(const SmoothOptions& options);
/// The preconditioner's name in options and reports: auto, jacobi, ic.
const char* preconditioner_name(Preconditioner kind);
/// The preconditioner named `name`; throws gls::InputError naming the choices.
Preconditioner preconditioner_from_name(const std::string& name);

/// The smallest lambda at which the barycenter term still holds a mesh in place: below it,
/// lambda^2 vanishes against the Laplacian's entries in double precision (at 1e-12 the solve
/// puts vertices thousands of units away, at 1e-200 it underflows to 0 and collapses the
/// mesh), so every connected component then needs a feature or fixed vertex, as at lambda = 0.
constexpr double min_barycenter_weight = 1e-4;
/// The least lambda of a direct solve of curves (2-corner faces: held boundaries and fan rims,
/// smooth_curves()): there lambda^2 = 1e-10 still holds a loop with nothing held in double
/// precision (condition about 2e11), and a fan rim's noise can be hundreds of times its spacing.
constexpr double min_curve_weight = 1e-5;
/// The stage that choose_curve_weight() and smooth_rim_curves() give SmoothOptions::progress.
constexpr const char* rims_stage = "smoothing the fans' rims";
/// A solve that ends, before the iteration cap, with a true relative residual above this (or
/// 100 x the tolerance, if larger) has not solved the system: smooth() throws rather than
/// return its positions. At the cap the result is returned, for the caller to warn.
constexpr double unsolved_residual = 1e-3;

/// Sharp creases. A side is a candidate where its two faces' filtered normals open wider than
/// angle_degrees, and strong where, over flank_rings face rings, the raw geometry agrees: the
/// two flanks' area-weighted raw normals open wider than flank_angle_degrees and each flank is
/// flat (flat_share of its area has filtered normals within flat_degrees of the flank's mean).
/// A run of candidates is kept where at least strong_share of the min_sides around each side
/// are strong (hysteresis, as in edge detection). On a curved organic surface the filter makes
/// facets whose seams are candidates, but their flanks are not flat; a part's flat flanks are.
/// The filter's first guided_iterations weigh neighbours by their guides, the mean normals of
/// each face's most consistent ring (Zhang et al. 2015): without them 1 in 20 of the faces
/// touching a noisy cube's edges took the other flank's normal, and the faces touching an edge
/// made a fifth of the cube's error.
/// Near creases the GLS system gains rows that make each face's sides orthogonal to its
/// filtered normal (the vertex update of Sun et al. 2007, solved globally with the GLS rows),
/// and a crease vertex's umbrella runs along the crease only: the edge is denoised by both
/// flanks' planes and not rounded by the umbrella.
/// Away from creases, the same rows are added where the filtered normals can be trusted: faces
/// whose filtered normal is within trust_degrees of every face's in its ring, over trust_rings
/// face rings. On flat flanks and on finely meshed smooth surfaces the filtered normal field
/// varies by a degree or two from face to face and is closer to the truth than the umbrella
/// alone gets; on a coarse or detailed organic mesh the filter leaves facets whose seams fail
/// the test, so GLS keeps its own result there.
struct CreaseOptions {
    double angle_degrees = 40;        ///< dihedral angle between filtered face normals
    int filter_iterations = 20;       ///< bilateral normal filter iterations (Zheng et al. 2011)
    int guided_iterations = 2;        ///< of them, the first whose range kernel compares guides (Zhang et al. 2015)
    double normal_sigma = 0.35;       ///< sigma_r of the filter, on unit normals
    int flank_rings = 3;              ///< how far the raw-geometry checks read, in face rings
    double flank_angle_degrees = 50;  ///< the raw flanks' normals must open wider than this
    double flat_degrees = 6;          ///< a flank face is flat within this of the flank's normal
    double flat_share = 0.9;          ///< area share of each flank that must be flat
    int min_sides = 5;                ///< shorter runs are dropped
    double strong_share = 0.5;        ///< share of a run's sides that must be strong
    double normal_weight = 1.0;       ///< mu: weight of a side-orthogonal-to-normal row, against L's 1
    double trust_degrees = 4;         ///< a face's filtered normal is trusted within this of its ring's
    int trust_rings = 3;              ///< ... over this many face rings (0: only near creases)
    double trusted_weight = 0.5;      ///< mu_t: the rows' weight on trusted faces away from creases
};
/// How many vertex rings around a side its crease test reads: a patch whose halo is at least
/// this plus one finds its core's creases as the whole mesh does.
int crease_rings(const CreaseOptions& options);
/// Face normals after options.filter_iterations of normal filtering, bilateral with the first
/// options.guided_iterations guided (3 per face).
std::vector<double> filter_face_normals(const Mesh& mesh, const CreaseOptions& options);
struct Creases {
    std::vector<std::uint32_t> sides;         ///< crease sides, two vertices each (a < b), ascending
    std::vector<double> face_normals;         ///< filtered, 3 per face
    std::vector<std::uint8_t> trusted_faces;  ///< 1 per face whose filtered normal is trusted
    std::uint64_t side_count() const { return sides.size() / 2; }
    std::uint64_t trusted_count() const;
};
/// `progress(stage, share done)` is called as the normal filter goes (empty: silent).
using Progress = std::function<void(const char* stage, double fraction)>;
Creases find_creases(const Mesh& mesh, const CreaseOptions& options, const Progress& progress = {});

struct SmoothOptions {
    double barycenter_weight = 0.05;  ///< lambda: larger keeps more detail (paper: 0.03-0.3)
    double feature_weight = 5.0;      ///< omega: 5 almost interpolates feature vertices, 1 lets them drift
    LaplacianWeights weights = LaplacianWeights::automatic;  ///< w_ij of the umbrella L
    SolverKind solver = SolverKind::conjugate_gradient;
    double tolerance = 1e-9;              ///< CG stop: |b - M X'|_F <= tolerance * |b|_F (positions centred);
                                          ///< 1e-9 keeps real scans within 1e-5..4e-5 h of the direct solve
    std::int64_t max_iterations = 10000;  ///< CG iteration cap; reaching it is reported, not thrown
    Preconditioner preconditioner = Preconditioner::automatic;
    bool smooth_boundaries = true;  ///< smooth open boundary loops as curves first, then fix them
    /// On a CAD fan (irregular_triangulation()), smooth the outlines of its fanned faces
    /// (fan_rims(): hole rims, cap edges, and the corners the fans meet at) as curves first, then fix them, as
    /// boundaries. GLS otherwise widens a part's holes and moves even a clean part (issue 13).
    bool smooth_fan_rims = true;
    bool smooth_creases = false;  ///< keep sharp creases sharp (CreaseOptions)
    CreaseOptions creases;
    /// Called now and then during long solves with the stage running and how far it is
    /// (0..1), one call at a time; empty = silent.
    std::function<void(const char* stage, double fraction)> progress;
};

/// The SmoothOptions fields a smoothed result depends on, listed once for everything that
/// records or compares them (a staged run's manifest and its check that a rerun uses the same
/// options, the run report): visit(key, what, field) with the key files use and the words
/// messages use. The solver is left out: out of core always uses CG.
template <typename Options, typename Visit>
void for_each_smoothing_field(Options& options, Visit&& visit) {
    visit("lambda", "lambda", options.barycenter_weight);
    visit("omega", "omega", options.feature_weight);
    visit("weights", "weighting", options.weights);
    visit("tolerance", "tolerance", options.tolerance);
    visit("max_iterations", "iteration limit", options.max_iterations);
    visit("preconditioner", "preconditioner", options.preconditioner);
    visit("smooth_boundaries", "boundary handling", options.smooth_boundaries);
    visit("smooth_fan_rims", "fan rim handling", options.smooth_fan_rims);
    visit("creases", "crease handling", options.smooth_creases);
    visit("crease_angle", "crease angle", options.creases.angle_degrees);
    visit("crease_filter_iterations", "crease filter iterations", options.creases.filter_iterations);
    visit("crease_guided_iterations", "crease guided iterations", options.creases.guided_iterations);
    visit("crease_normal_sigma", "crease filter sigma", options.creases.normal_sigma);
    visit("crease_flank_rings", "crease flank rings", options.creases.flank_rings);
    visit("crease_flank_angle", "crease flank angle", options.creases.flank_angle_degrees);
    visit("crease_flat_degrees", "crease flatness angle", options.creases.flat_degrees);
    visit("crease_flat_share", "crease flatness share", options.creases.flat_share);
    visit("crease_min_sides", "shortest crease", options.creases.min_sides);
    visit("crease_strong_share", "crease strong share", options.creases.strong_share);
    visit("crease_normal_weight", "crease row weight", options.creases.normal_weight);
    visit("crease_trust_degrees", "normal trust angle", options.creases.trust_degrees);
    visit("crease_trust_rings", "normal trust rings", options.creases.trust_rings);
    visit("crease_trusted_weight", "trusted row weight", options.creases.trusted_weight);
}

/// Per-vertex flags; an empty vector means "none".
struct Constraints {
    std::vector<std::uint8_t> feature;    ///< feature vertices (soft, weight omega)
    std::vector<std::uint8_t> fixed;      ///< hard constraints: held, eliminated from the unknowns
    std::vector<double> fixed_positions;  ///< 3n: where fixed vertices are held; empty = their input positions
    /// Per-vertex weight (>= 0) of the data terms, the paper's future work: a face's barycenter
    /// row is weighted by the mean of its corners', a feature row by its vertex's. Empty = 1.
    /// Scanner confidence normalised to a mean of 1 keeps lambda's meaning.
    std::vector<double> confidence;
};

struct SmoothResult {
    std::vector<double> positions;  ///< 3 * vertex count, smoothed
    std::uint64_t feature_vertices = 0;
    std::uint64_t fixed_vertices = 0;     ///< hard-constrained, including isolated vertices
    std::uint64_t boundary_vertices = 0;  ///< on open boundaries, smoothed as curves, then held fixed
    std::uint64_t rim_vertices = 0;       ///< on fan rims only (smooth_fan_rims), the same
    std::uint64_t boundary_curves = 0;    ///< the curves of both
    double rim_lambda = 0;                ///< the curves' lambda where there are rims (choose_curve_weight())
    std::uint64_t crease_sides = 0;       ///< sides found sharp (SmoothOptions::smooth_creases)
    std::uint64_t trusted_faces = 0;      ///< faces given normal rows away from creases (the same)
    double crease_seconds = 0;            ///< finding the creases
    double boundary_seconds = 0;          ///< smoothing the open boundaries and fan rims as curves
    std::int64_t iterations = 0;          ///< CG iterations of the surface solve (0 for direct)
    double residual = 0;                  ///< final relative residual of the surface solve
    double assemble_seconds = 0;
    double solve_seconds = 0;
};

/// Smooths `mesh` (positions 3n, faces of >= 3 corners, or 2-corner edges for curves).
/// Throws gls::Error if lambda < min_barycenter_weight leaves a connected component with no
/// feature and no fixed vertex (the system is singular: that component would collapse to a
/// point), and if the solve ends before the iteration cap with a true relative residual above
/// unsolved_residual, or with positions that are not finite.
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
/// A vertex that passes either test is a feature if its surface variation is the largest in
/// its 1-ring (the crest of the band the tests mark). Returns a per-vertex mask (vertices in
/// no face are never features).
std::vector<std::uint8_t> detect_features(const Mesh& mesh, const FeatureOptions& options = {});

/// Mean length of the mesh's distinct edges (0 for a mesh without edges).
double mean_edge_length(const Mesh& mesh);

struct Adjacency;

/// Scanner noise: the standard deviation of each vertex's offset from the smooth surface,
/// estimated from local fits (a plane by PCA over the vertex's 2-ring, then a quadric height
/// field over it, the vertex itself left out). Each residual is divided by sqrt(1 + q), q the
/// fit's own variance at the vertex in units of the noise's, so the estimate needs no
/// calibration; the median of |r| (x 1.4826) makes it robust to edges and outliers. A sample of
/// at most about noise_samples vertices (every k-th vertex by index) is fitted.
constexpr std::uint64_t noise_samples = 20000;
/// The stride of that sample for a mesh of `vertices` vertices.
std::uint64_t noise_sample_stride(std::uint64_t vertices);
/// The second step of a noise fit's 2-ring does not cross a vertex of more faces than this: a
/// CAD fan's hub (thousands of faces) would put most of the part in every fit near it, and a
/// scan has no such vertex.
constexpr std::uint64_t noise_crossed_faces = 64;
/// The scaled residual of vertex `v` (model units), or NaN when its 2-ring (two steps across
/// faces, from `incidence`: vertex_faces(mesh) or noise_incidence()) has fewer than 10 vertices
/// or is degenerate.
/// Depends only on the 2-ring, so a mesh holding it gives the bits the whole mesh gives: every
/// face of v, and of each vertex of v's faces either all its faces or more than
/// noise_crossed_faces of them, numbered in the same order.
double noise_residual(const Mesh& mesh, const VertexFaces& incidence, std::uint32_t v);
/// The part of vertex_faces(mesh) that noise_residual() reads for the vertices flagged in
/// `sampled`: the lists of the samples and of their faces' corners (the others empty).
VertexFaces noise_incidence(const Mesh& mesh, const std::vector<std::uint8_t>& sampled);
/// The noise's standard deviation (model units) from residuals (NaN ones skipped); 0 if none.
double noise_from_residuals(std::vector<double> residuals);
/// The lengths of the face sides, each side counted once per face (in the order the
/// out-of-core read pass streams them, so both give the same bits).
struct SideLengths {
    double sum = 0, sum_squares = 0;
    std::uint64_t count = 0;
    void add(double length) {
        sum += length;
        sum_squares += length * length;
        ++count;
    }
    /// The mean side length with the noise's lengthening taken out: noise of `sigma` (model
    /// units) across a side adds about 2 sigma^2 to its square. The unit h of the noise.
    double denoised_mean(double sigma) const;
};
SideLengths face_side_lengths(const Mesh& mesh);
struct NoiseEstimate {
    double sigma = 0;  ///< model units
    double h = 0;      ///< SideLengths::denoised_mean(sigma)
    /// The noise in units of h.
    double sigma_h() const { return h > 0 ? sigma / h : 0.0; }
};
NoiseEstimate estimate_noise(const Mesh& mesh);

/// How choose_barycenter_weight() searches: a geometric grid of lambdas.
struct LambdaOptions {
    double smallest = 0.02;         ///< below it CG needs about 1/lambda iterations and out-of-core halos widen
    double largest = 0.5;           ///< above it GLS barely smooths
    int candidates = 9;             ///< grid points from smallest to largest, geometric
    double tolerance = 1e-4;        ///< CG stop for the risk's solves, relative to the noise's size
    bool smooth_boundaries = true;  ///< as SmoothOptions::smooth_boundaries: curves first, then held
    Progress progress;              ///< ("choosing lambda", share of the candidates done) after each one
    std::vector<double> grid() const;
};

struct LambdaChoice {
    double lambda = 0;  ///< the grid's best, refined by a parabola through it and its neighbours
    std::vector<double> candidates;
    /// Per candidate: the estimated mean squared error along the normals, in h^2 (h = noise.h);
    /// NaN for candidates below the best's lower neighbour, which the search skips.
    std::vector<double> risk_h2;
    std::uint64_t sample_vertices = 0;  ///< vertices the risk was summed over (those in a face)
};

/// The barycenter weight for smooth_curves() on `curves` (2-corner faces; other vertices are
/// ignored), up to options.barycenter_weight: the least of the generalized cross-validation
/// score N |x^ - v|^2 / (N - tr H)^2 (Craven & Wahba 1979) over geometric candidates at most a
/// factor 2.2 apart, refined by a parabola. It needs no noise estimate: a CAD fan's rims
/// (smooth_held_curves()), whose noise can be hundreds of times their spacing, want far less
/// than the surface's lambda (noise 0.3 h on `gls synth plate`: about 0.0003 against 0.05).
/// A loop with nothing held (no curve end, junction or fixed vertex) is solved at no less than
/// its own floor, 10 (1 - cos(2 pi / N)) for N vertices, which keeps it within about 0.25% of
/// its size, at every candidate and in smooth_rim_curves(); the grid starts at
/// min_curve_weight, or at the least floor where every curve is such a loop. The score sums
/// over the vertices on a curve that are not fixed. Deterministic; each candidate costs two
/// direct solves of the curves, and then calls options.progress (rims_stage, share done), if
/// set. `ids`: the vertices'
/// numbers in the whole mesh, which seed the trace's probe (empty: their indices), so that
/// curves gathered out of core choose what the whole mesh's do.
double choose_curve_weight(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                           const std::vector<std::uint32_t>& ids = {});

/// The barycenter weight lambda for a scan whose noise estimate is `noise_h` (estimate_noise(),
/// in mean edge lengths): lambda = noise_lambda_scale / noise_h within [0.05, 1] (`--lambda
/// auto`, the run's default). Lighter noise is smoothed less, so fine detail survives; from
/// 0.18 h up it is the paper's 0.05, as before (and no smaller, so that CG's iteration count and
/// the out-of-core halo stay those of 0.05). Measured by bench/lambda_noise.py on 8 meshes of
/// ../shared/data with noise of 0.02-0.5 h along the normals and in random directions (96
/// cases), where the best lambda falls from about 1 at 0.02 h to 0.05-0.2 at 0.5 h, more for
/// detailed meshes than for smooth ones at the same estimate: the scale is the largest at which
/// no case ends with a larger normal error or distance to the clean surface than with 0.05.
/// Meshes with more than irregular_thin_share thin faces (CAD fans, whose noise estimate says
/// nothing) keep 0.05: pass the counts of thin faces and of faces.
double barycenter_weight_for_noise(double noise_h, std::uint64_t thin_faces = 0, std::uint64_t faces = 0);
constexpr double noise_lambda_scale = 0.009;

/// The barycenter weight lambda (`--lambda sure`) that minimises Stein's unbiased estimate of
/// plain GLS's mean squared error along the normals (Stein 1981), given the noise estimate
/// `noise` and the weighting `weights` (automatic is resolved from the mesh); the hat matrix's
/// trace from random signs (Hutchinson 1989). Two CG solves over the whole mesh per candidate
/// (to a looser tolerance than the smoothing's), from the largest lambda down: on a 1M-vertex
/// torus 7.5x one plain solve (21.9 s against 2.9 s) and about 120 bytes per vertex. Features,
/// fixed vertices and confidence are left out of the choice. On a mesh of more than
/// irregular_thin_share thin faces (a CAD fan, where the estimate says nothing about the
/// noise), on one without faces and where a risk is not finite it is SmoothOptions' default,
/// with `risk_h2` empty; with sigma 0, the least smoothing (`largest`). Throws InputError for a
/// grid that is not 0 < smallest <= largest with a candidate, SolverError where a solve does not
/// converge. Deterministic for any thread count.
LambdaChoice choose_barycenter_weight(const Mesh& mesh, const NoiseEstimate& noise, LaplacianWeights weights,
                                      const LambdaOptions& options = {});

// --- Building blocks, exposed for patch solvers and tests --------------------------------

/// The first step of smooth(): the curves it holds, smoothed by a 1-D GLS with curve ends and
/// junctions held. They are open boundary loops (sides used by one face;
/// SmoothOptions::smooth_boundaries) and, where holds_fan_rims(), the outlines of fanned faces
/// (fan_rims()). `positions` (3n) are the input's except on the curves; `boundary` marks
/// the curves' vertices (all zero, positions empty if none).
struct BoundaryCurves {
    std::vector<double> positions;
    std::vector<std::uint8_t> boundary;
    std::uint64_t vertices = 0;
    std::uint64_t rim_vertices = 0;  ///< of `vertices`, those on fan rims and no open boundary
    std::uint64_t curves = 0;
    std::int64_t iterations = 0;
    double lambda = 0;  ///< the barycenter weight the curves were smoothed with
};
BoundaryCurves smooth_held_curves(const Mesh& mesh, const Adjacency& adjacency, const Constraints& constraints,
                                  const SmoothOptions& options);
/// Whether smooth() holds fan rims on a mesh with `thin_faces` of `faces`: on a CAD fan
/// (irregular_triangulation()) with SmoothOptions::smooth_fan_rims.
inline bool holds_fan_rims(const SmoothOptions& options, std::uint64_t thin_faces, std::uint64_t faces) {
    return options.smooth_fan_rims && irregular_triangulation(thin_faces, faces);
}
/// The same solve on curves given as 2-corner faces (e.g. only a scan's boundary vertices,
/// gathered out of core); `constraints` refer to `curves`' vertices.
BoundaryCurves smooth_curves(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options);
/// smooth_curves() for curves with fan rims: at choose_curve_weight()'s lambda (`ids` as its),
/// loops with nothing held at no less than their floors, solved directly; the fans' `corners`
/// (FanRims::corners, vertices of `curves`) that lie on no curve held where they are and
/// counted among the curves' vertices.
BoundaryCurves smooth_rim_curves(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                                 const std::vector<std::uint32_t>& ids, const std::vector<std::uint32_t>& corners);

/// Square sparse matrix in compressed rows, columns sorted within each row.
struct SparseMatrix {
    std::uint64_t rows = 0;
    std::vector<std::uint64_t> row_offsets;  ///< rows + 1
    std::vector<std::int32_t> columns;
    std::vector<double> values;
};

/// 1-ring graph of a mesh: `neighbours[offsets[v] .. offsets[v+1])` sorted and deduplicated;
/// `edge_faces` counts the face sides along each (v, neighbour) entry (1 = boundary edge), up
/// to edge_faces_limit. A byte each: the products read it on every pass (a quarter of the
/// bytes of a 32-bit count).
struct Adjacency {
    /// edge_faces' largest value: that many sides or more.
    static constexpr std::uint8_t edge_faces_limit = 255;
    std::vector<std::uint64_t> offsets;
    std::vector<std::uint32_t> neighbours;
    std::vector<std::uint8_t> edge_faces;

    /// Index of neighbour `b` in `a`'s row (b must be a neighbour of a).
    std::uint64_t entry(std::uint32_t a, std::uint32_t b) const;
};
/// Uses only the faces of `mesh`.
Adjacency build_adjacency(const Mesh& mesh);

/// Normalised umbrella weights w_ij, one per adjacency entry (sum_j w_ij = 1 in each row),
/// from `positions` (3n). Uniform weights return an empty vector: w_ij = 1 / deg(i) needs no
/// storage. Rows whose cotangent or edge weights degenerate fall back to uniform. `automatic`
/// is resolved from `mesh`'s own thin faces (resolve_weights()).
std::vector<double> laplacian_weights(const Mesh& mesh, const std::vector<double>& positions,
                                      const Adjacency& adjacency, LaplacianWeights kind);

/// Umbrella Laplacian L (n x n) as a matrix: row i is e_i - sum_j w_ij e_j; an isolated
/// vertex has a zero row. `weights` as from laplacian_weights().
SparseMatrix laplacian(const Adjacency& adjacency, const std::vector<double>& weights);

/// Rows per block of NormalOperator::apply()'s dot products and of the CG solver's sums.
inline constexpr std::int64_t product_block_rows = 2048;

/// The GLS normal matrix M = L^T L + omega^2 C^T C + lambda^2 Z^T Z over all vertices, applied
/// without storing it: y = L^T (L p) + lambda^2 Z^T (Z p) + omega^2 C^T C p, two passes over
/// the 1-ring and the vertex-face incidences. This is what the CG solver uses: it costs about
/// as much memory traffic per product as a stored matrix and no assembly at all.
class NormalOperator {
public:
    /// `weights` as from laplacian_weights(); `feature` may be empty. Keeps references to
    /// `mesh`, `adjacency` and `weights`, which must outlive it.
    /// `confidence` (n, may be empty) weights the data terms as Constraints::confidence says.
    NormalOperator(const Mesh& mesh, const Adjacency& adjacency, const std::vector<double>& weights,
                   const std::vector<std::uint8_t>& feature, double barycenter_weight, double feature_weight,
                   const std::vector<double>& confidence = {});
    /// Adds mu^2 N^T N: rows mu n_f . (x_i - x_j) for each side (i, j) of each face f with a
    /// corner on a crease (mu = normal_weight) or trusted (mu = trusted_weight), n_f its filtered
    /// normal. They couple x, y and z, so the system is one of 3n unknowns (coupled() is true);
    /// `creases` must outlive the operator.
    void add_crease_rows(const Creases& creases, double normal_weight, double trusted_weight);
    bool coupled() const { return !face_mu2_.empty(); }
    std::uint64_t rows() const { return adjacency_.offsets.size() - 1; }
    /// y = M p for 3 interleaved columns (3n each). With `block_dots`, also p . y per column
    /// over each block of product_block_rows rows, in row order: (*block_dots)[3 k + c] for
    /// block k, so that a solver adding them in block order gets bits no thread count changes.
    void apply(const std::vector<double>& p, std::vector<double>& y, std::vector<double>* block_dots = nullptr) const;
    /// The diagonal of M (n); coupled, each vertex's mean over x, y and z.
    std::vector<double> diagonal() const;
    /// Coupled only: each vertex's 3 x 3 diagonal block of M, row-major (9n).
    std::vector<double> diagonal_blocks() const;
    /// omega^2 C^T C x + lambda^2 Z^T Z x: the right-hand side before fixed vertices are
    /// eliminated (3n).
    std::vector<double> data_term(const std::vector<double>& data) const;

private:
    template <bool Uniform, bool RingOnly>
    void product(const double* p, double* y, double* block_dots) const;
    // z = (Z^T Z v)_a
    void barycenter_term(std::uint64_t a, const double* v, double z[3]) const;
    double transposed_weight(std::uint64_t entry) const;
    // omega^2 (times the vertex's confidence) for a feature vertex, else 0.
    double feature_term(std::uint64_t a) const;

    const Mesh& mesh_;
    const Adjacency& adjacency_;
    const std::vector<double>& weights_;
    std::vector<double> transposed_;      // w_ji at entry (i, j); empty when uniform
    std::vector<double> inverse_degree_;  // 1 / deg per vertex; empty unless uniform
    bool ring_only_ = true;               // all faces are triangles with distinct corners
    VertexFaces incidence_;
    std::vector<std::uint8_t> feature_;
    std::vector<double> confidence_, face_confidence_;  // empty: 1
    double lambda2_, omega2_;
    mutable std::vector<double> scratch_;  // L p
    const Creases* creases_ = nullptr;
    std::vector<double> face_mu2_;        // mu^2 of each face's rows (0: none)
    std::vector<double> scaled_normals_;  // mu n_f per face
    // Per vertex a (side_offsets_), each face f with rows at a and the corners before and
    // after a in it.
    struct SideEnds {
        std::uint32_t face, before, after;
    };
    std::vector<std::uint64_t> side_offsets_;
    std::vector<SideEnds> side_ends_;
    // z += (mu^2 N^T N v)_a
    void crease_term(std::uint64_t a, const double* v, double z[3]) const;
};

/// Umbrella weights (as from laplacian_weights(), empty = uniform) with the row of each vertex
/// on exactly two crease sides moved onto those two neighbours, so the umbrella smooths the
/// crease as a curve and does not pull it into the solid; corners, branches and crease ends
/// keep their rows.
std::vector<double> crease_weights(const Adjacency& adjacency, const Creases& creases, std::vector<double> weights);

/// The GLS normal equations over the free vertices, assembled as a matrix (for the direct
/// solver). `rhs` is 3 * unknowns (x y z interleaved).
struct GlsSystem {
    SparseMatrix matrix;
    std::vector<double> rhs;
    std::vector<std::int64_t> unknown_of_vertex;  ///< -1 for fixed vertices
    std::vector<std::uint32_t> vertex_of_unknown;
};

/// Assembles the system row by row. `data` are the noisy positions x (feature and barycenter
/// terms); `fixed_values` give the positions of fixed vertices (3n, may equal `data`);
/// `feature` and `fixed` are per-vertex flags (empty = none); `confidence` weights the data
/// terms (empty = 1).
GlsSystem assemble_system(const Mesh& mesh, const Adjacency& adjacency, const std::vector<double>& weights,
                          const std::vector<double>& data, const std::vector<double>& fixed_values,
                          const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                          const SmoothOptions& options, const std::vector<double>& confidence = {});

/// Each face's data weight: the mean of its corners' `confidence` (empty in, empty out).
std::vector<double> face_confidence(const Mesh& mesh, const std::vector<double>& confidence);

struct SolveReport {
    std::int64_t iterations = 0;
    double residual = 0;  ///< |b - M x|_F / |b|_F over the free vertices, at the end
};

/// IC(0) of a symmetric positive definite matrix (both triangles stored, columns sorted):
/// L L^T ~ A + shift diag(A) on A's lower pattern, the shift doubled while a pivot fails.
/// Unshifted IC(0) of the GLS matrix is unstable next to held boundaries; 1% fixes that.
class IncompleteCholesky {
public:
    explicit IncompleteCholesky(const SparseMatrix& a, double shift = 0.01);
    /// z = (L L^T)^-1 r for 3 interleaved columns (3 * rows each); sequential.
    void solve(const double* r, double* z) const;
    /// How many times the shift had to be raised (0 for most meshes).
    int shifts() const { return shifts_; }

private:
    bool factor(const std::vector<double>& original, double shift);
    std::uint64_t rows_;
    std::vector<std::uint64_t> offsets_;
    std::vector<std::int32_t> columns_;
    std::vector<double> values_;
    int shifts_ = 0;
};

/// How solve_cg() stops and reports progress.
struct CgSettings {
    double tolerance = 1e-9;              ///< relative residual |b - M x|_F / |b|_F to stop at
    std::int64_t max_iterations = 10000;  ///< iteration cap (reaching it is reported, not thrown)
    /// Called every 8 iterations with the share of the residual's decades done (0..1).
    std::function<void(const char*, double)> progress;
};

/// The preconditioner P of solve_cg(): Jacobi (the inverse diagonal of M, matrix free) by
/// default, or an IC(0) factor of the assembled system with the fixed vertices eliminated,
/// whose unknown u is vertex `vertex_of_unknown[u]` (both must outlive the solve).
class CgPreconditioner {
public:
    CgPreconditioner() = default;
    CgPreconditioner(const IncompleteCholesky& factor, const std::vector<std::uint32_t>& vertex_of_unknown)
        : factor_(&factor), vertex_of_unknown_(&vertex_of_unknown) {}
    bool is_jacobi() const { return factor_ == nullptr; }
    /// IC(0) only: z = (L L^T)^-1 r on the unknowns of r and z (3 interleaved columns per
    /// vertex); `compact` is scratch.
    void apply(const std::vector<double>& r, std::vector<double>& z, std::vector<double>& compact) const;

private:
    const IncompleteCholesky* factor_ = nullptr;
    const std::vector<std::uint32_t>* vertex_of_unknown_ = nullptr;
};

/// CG (Hestenes & Stiefel 1952) for 3 right-hand sides at once over the free vertices
/// (fixed[v] = 0). `b` is op.data_term(x); `x` (3n) holds the start on entry, with fixed
/// vertices at their held positions, and the solution on return. The reported residual is the
/// true one, recomputed at the end. Deterministic for any thread count.
SolveReport solve_cg(const NormalOperator& op, const std::vector<double>& b, const std::vector<std::uint8_t>& fixed,
                     std::vector<double>& x, const CgSettings& settings,
                     const CgPreconditioner& preconditioner = CgPreconditioner());

/// The longest row (stored entries) up to which solve_direct() takes a matrix for curves'
/// chains: their unknowns have at most 5 (junctions and ends are held).
constexpr std::uint64_t direct_chain_entries = 6;
/// Sparse Cholesky of an assembled system: supernodal (CHOLMOD) on a surface, simplicial
/// (Eigen) on curves, up to direct_chain_entries stored entries a row; throws gls::SolverError
/// if the matrix is not positive definite. `x` receives 3 * rows values.
SolveReport solve_direct(const SparseMatrix& matrix, const std::vector<double>& rhs, std::vector<double>& x);

/// y = M x for 3 interleaved columns.
void multiply(const SparseMatrix& matrix, const std::vector<double>& x, std::vector<double>& y);

/// Open boundary of a mesh as curves: each side used by exactly one face becomes a 2-corner
/// "face" of the returned mesh over the same vertex numbering.
Mesh boundary_curves(const Mesh& mesh, const Adjacency& adjacency);

}  // namespace gls
