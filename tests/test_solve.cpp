// The GLS system and its solvers: hand-computed cases, a dense least-squares reference built
// straight from the energy, matrix properties, CG against the direct solve, and the
// geometric promises (no shrinkage, boundaries kept, fixed and feature vertices).
#include <gtest/gtest.h>
#include <omp.h>
#include <sys/mman.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <random>

#include "core/geometry.h"
#include "core/pages.h"
#include "meshes.h"
#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

using gls::Mesh;
using gls::SmoothOptions;

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
    EXPECT_EQ(a.size(), b.size());
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::fabs(a[i] - b[i]));
    return worst;
}

double max_vertex_distance(const std::vector<double>& a, const std::vector<double>& b) {
    double worst = 0;
    for (std::size_t v = 0; 3 * v < a.size(); ++v)
        worst = std::max(worst, std::sqrt(std::pow(a[3 * v] - b[3 * v], 2) + std::pow(a[3 * v + 1] - b[3 * v + 1], 2) +
                                          std::pow(a[3 * v + 2] - b[3 * v + 2], 2)));
    return worst;
}

SmoothOptions with(double lambda, gls::SolverKind solver = gls::SolverKind::direct) {
    SmoothOptions o;
    o.barycenter_weight = lambda;
    o.solver = solver;
    return o;
}

Mesh positions_of(const Mesh& mesh, const std::vector<double>& p) {
    Mesh m = mesh;
    m.positions = p;
    return m;
}

// The minimiser of |A x - b|^2 with A's rows written out from the energy's definition.
std::vector<double> dense_reference(const Mesh& mesh, const std::vector<std::uint8_t>& feature,
                                    const std::vector<std::uint8_t>& fixed, double lambda, double omega) {
    const std::size_t n = mesh.vertex_count();
    const gls::Adjacency adjacency = gls::build_adjacency(mesh);
    std::vector<int> unknown(n, -1);
    int unknowns = 0;
    for (std::size_t v = 0; v < n; ++v) {
        const bool isolated = adjacency.offsets[v + 1] == adjacency.offsets[v];
        if (!(fixed.size() && fixed[v]) && !isolated) unknown[v] = unknowns++;
    }
    std::vector<Eigen::RowVectorXd> rows;
    std::vector<Eigen::RowVector3d> rhs;
    auto add_row = [&](const std::vector<std::pair<std::size_t, double>>& terms, Eigen::RowVector3d target) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(unknowns);
        for (const auto& [v, c] : terms) {
            if (unknown[v] >= 0) row(unknown[v]) += c;
            else
                target -=
                    c * Eigen::RowVector3d(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
        }
        rows.push_back(row);
        rhs.push_back(target);
    };
    auto x = [&](std::size_t v) {
        return Eigen::RowVector3d(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
    };
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint64_t begin = adjacency.offsets[i], end = adjacency.offsets[i + 1];
        if (begin == end) continue;
        std::vector<std::pair<std::size_t, double>> terms{{i, 1.0}};
        for (std::uint64_t e = begin; e < end; ++e)
            terms.push_back({adjacency.neighbours[e], -1.0 / double(end - begin)});
        add_row(terms, Eigen::RowVector3d::Zero());
    }
    for (std::size_t k = 0; k < n; ++k)
        if (feature.size() && feature[k]) add_row({{k, omega}}, omega * x(k));
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        std::vector<std::pair<std::size_t, double>> terms;
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
            terms.push_back({mesh.face_indices[c], lambda});
            sum += x(mesh.face_indices[c]);
        }
        add_row(terms, lambda * sum);
    }
    Eigen::MatrixXd a(rows.size(), unknowns);
    Eigen::MatrixXd b(rows.size(), 3);
    for (std::size_t r = 0; r < rows.size(); ++r) {
        a.row(r) = rows[r];
        b.row(r) = rhs[r];
    }
    const Eigen::MatrixXd solution = a.colPivHouseholderQr().solve(b);
    std::vector<double> out = mesh.positions;
    for (std::size_t v = 0; v < n; ++v)
        if (unknown[v] >= 0)
            for (int c = 0; c < 3; ++c) out[3 * v + c] = solution(unknown[v], c);
    return out;
}

// Buffers grown by every thread (over the 8 MiB below which populate_pages() leaves pages to
// the first write) hold what std::vector's own resize would: old elements, then zeros.
TEST(Core, PopulatedBuffersHoldTheirElementsThenZeros) {
    std::vector<double> v = {1.5, -2.0, 3.25};
    gls::resize_populated(v, 3u << 20);
    ASSERT_EQ(v.size(), 3u << 20);
    EXPECT_EQ(v[0], 1.5);
    EXPECT_EQ(v[1], -2.0);
    EXPECT_EQ(v[2], 3.25);
    EXPECT_TRUE(std::all_of(v.begin() + 3, v.end(), [](double x) { return x == 0.0; }));
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(i);
    gls::populate_pages(v.data() + 1, (v.size() - 2) * sizeof(double));  // unaligned: not its edge pages
    for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<double>(i));
    const std::vector<std::uint32_t> small = gls::populated<std::uint32_t>(5);
    EXPECT_EQ(small, std::vector<std::uint32_t>(5, 0));
    // A fresh mapping has no pages until written; populate_pages() backs all of it.
    const std::size_t bytes = std::size_t{16} << 20, page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    void* fresh = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    ASSERT_NE(fresh, MAP_FAILED);
    std::vector<unsigned char> resident(bytes / page);
    ASSERT_EQ(::mincore(fresh, bytes, resident.data()), 0);
    EXPECT_EQ(std::count_if(resident.begin(), resident.end(), [](unsigned char r) { return r & 1; }), 0);
    gls::populate_pages(fresh, bytes);
    ASSERT_EQ(::mincore(fresh, bytes, resident.data()), 0);
    EXPECT_EQ(std::count_if(resident.begin(), resident.end(), [](unsigned char r) { return r & 1; }),
              static_cast<std::ptrdiff_t>(resident.size()));
    ::munmap(fresh, bytes);
}

TEST(Gls, SingleTriangleShrinksToItsBarycenterByTheClosedForm) {
    // All three vertices are boundary: the curve GLS on a 3-cycle has L^T L = 9/4 on
    // zero-mean vectors and E^T E = I + J, so x' = c + lambda^2 / (9/4 + lambda^2) (x - c).
    const Mesh mesh = test_meshes::triangle();
    for (double lambda : {0.05, 0.5, 2.0}) {
        const auto result = gls::smooth(mesh, {}, with(lambda));
        const double factor = lambda * lambda / (2.25 + lambda * lambda);
        for (int c = 0; c < 3; ++c) {
            const double center = (mesh.positions[c] + mesh.positions[3 + c] + mesh.positions[6 + c]) / 3;
            for (int v = 0; v < 3; ++v)
                EXPECT_NEAR(result.positions[3 * v + c], center + factor * (mesh.positions[3 * v + c] - center), 1e-12);
        }
        EXPECT_EQ(result.boundary_vertices, 3u);
        EXPECT_EQ(result.boundary_curves, 1u);
    }
}

TEST(Gls, TetrahedronKeepsItsCentroidAndScalesByTheClosedForm) {
    // Closed, every vertex of degree 3: L^T L = 16/9 and Z^T Z = I + 2J on zero-mean vectors.
    const Mesh mesh = test_meshes::tetrahedron();
    for (auto solver : {gls::SolverKind::direct, gls::SolverKind::conjugate_gradient}) {
        SmoothOptions options = with(0.3, solver);
        options.tolerance = 1e-12;
        const auto result = gls::smooth(mesh, {}, options);
        const double factor = 0.09 / (16.0 / 9.0 + 0.09);
        for (int c = 0; c < 3; ++c) {
            double center = 0;
            for (int v = 0; v < 4; ++v) center += mesh.positions[3 * v + c] / 4;
            for (int v = 0; v < 4; ++v)
                EXPECT_NEAR(result.positions[3 * v + c], center + factor * (mesh.positions[3 * v + c] - center), 1e-10);
        }
    }
}

TEST(Gls, MatchesDenseLeastSquaresFromTheDefinition) {
    struct Case {
        const char* name;
        Mesh mesh;
    };
    const std::vector<Case> cases = {{"strip", test_meshes::strip(9)},
                                     {"polygons", test_meshes::mixed_grid(7)},
                                     {"non-manifold", test_meshes::non_manifold()}};
    for (const auto& c : cases) {
        const std::size_t n = c.mesh.vertex_count();
        gls::Constraints constraints;
        constraints.feature.assign(n, 0);
        constraints.fixed.assign(n, 0);
        for (std::size_t v = 0; v < n; v += 5) constraints.feature[v] = 1;
        constraints.fixed[1] = 1;
        for (double lambda : {0.05, 0.3}) {
            SmoothOptions options = with(lambda);
            options.smooth_boundaries = false;
            options.feature_weight = 2.0;
            options.weights = gls::LaplacianWeights::uniform;  // the reference's (automatic picks per mesh)
            const auto reference = dense_reference(c.mesh, constraints.feature, constraints.fixed, lambda, 2.0);
            const auto direct = gls::smooth(c.mesh, constraints, options);
            EXPECT_LT(max_difference(direct.positions, reference), 1e-9) << c.name << " lambda " << lambda;
            options.solver = gls::SolverKind::conjugate_gradient;
            options.tolerance = 1e-12;
            const auto cg = gls::smooth(c.mesh, constraints, options);
            EXPECT_LT(max_difference(cg.positions, reference), 1e-8) << c.name << " lambda " << lambda;
        }
    }
}

std::vector<Mesh> property_meshes() {
    std::vector<Mesh> meshes = {test_meshes::triangle(),    test_meshes::tetrahedron(),  test_meshes::strip(12),
                                test_meshes::mixed_grid(9), test_meshes::non_manifold(), test_meshes::book(300)};
    for (auto shape : {gls::SynthShape::torus, gls::SynthShape::sphere, gls::SynthShape::cube, gls::SynthShape::sheet,
                       gls::SynthShape::eight}) {
        gls::SynthOptions o;
        o.shape = shape;
        o.vertices = 3000;
        meshes.push_back(gls::make_synthetic(o).noisy);
    }
    return meshes;
}

TEST(Gls, LaplacianRowsSumToZeroForEveryWeighting) {
    for (const Mesh& mesh : property_meshes())
        for (auto weights : {gls::LaplacianWeights::uniform, gls::LaplacianWeights::cotangent,
                             gls::LaplacianWeights::edge_length, gls::LaplacianWeights::smoothed_cotangent}) {
            const gls::Adjacency adjacency = gls::build_adjacency(mesh);
            const gls::SparseMatrix l =
                gls::laplacian(adjacency, gls::laplacian_weights(mesh, mesh.positions, adjacency, weights));
            for (std::uint64_t r = 0; r < l.rows; ++r) {
                double sum = 0;
                for (std::uint64_t e = l.row_offsets[r]; e < l.row_offsets[r + 1]; ++e) {
                    sum += l.values[e];
                    if (l.columns[e] != static_cast<std::int32_t>(r)) {
                        EXPECT_LE(l.values[e], 0.0);
                    }
                }
                EXPECT_NEAR(sum, 0.0, 1e-12);
            }
        }
}

TEST(Gls, WeightingsAreNamedAndAutomaticFollowsTheThinFaces) {
    using W = gls::LaplacianWeights;
    for (W kind : {W::uniform, W::cotangent, W::edge_length, W::smoothed_cotangent, W::automatic})
        EXPECT_EQ(gls::weights_from_name(gls::weights_name(kind)), kind);
    try {
        gls::weights_from_name("cot");
        ADD_FAILURE() << "no error for an unknown weighting";
    } catch (const gls::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("'cot' is not one of uniform, cotangent"), std::string::npos) << e.what();
    }
    EXPECT_EQ(gls::resolve_weights(W::automatic, 10, 100), W::uniform);
    EXPECT_EQ(gls::resolve_weights(W::automatic, 11, 100), W::smoothed_cotangent);
    EXPECT_EQ(gls::resolve_weights(W::automatic, 0, 0), W::uniform);
    EXPECT_EQ(gls::resolve_weights(W::cotangent, 0, 100), W::cotangent);
    EXPECT_EQ(gls::resolve_weights(W::uniform, 100, 100), W::uniform);
    using P = gls::Preconditioner;
    for (P kind : {P::automatic, P::jacobi, P::incomplete_cholesky})
        EXPECT_EQ(gls::preconditioner_from_name(gls::preconditioner_name(kind)), kind);
    EXPECT_THROW(gls::preconditioner_from_name("ilu"), gls::InputError);
}

// A CAD fan's hub puts every pair of its neighbours into the assembled matrix: the direct
// solver and IC(0), asked for, refuse with a message naming the way out; IC(0) chosen
// automatically (lambda < 0.02) gives way to Jacobi.
TEST(Gls, AssemblyIsRefusedWhereAFanHubWouldFillTheMatrix) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::cylinder;
    synth.vertices = 16000;  // two hubs of 7999 neighbours: over 10^8 entries
    const Mesh mesh = gls::make_synthetic(synth).noisy;
    // The surface's own system: with the rims held (the default), only the hubs are free.
    auto unheld = [](SmoothOptions options) {
        options.smooth_fan_rims = false;
        return options;
    };
    for (const bool direct : {true, false}) {
        SmoothOptions options =
            unheld(with(0.05, direct ? gls::SolverKind::direct : gls::SolverKind::conjugate_gradient));
        options.preconditioner = gls::Preconditioner::incomplete_cholesky;
        try {
            gls::smooth(mesh, {}, options);
            ADD_FAILURE() << "no error, direct " << direct;
        } catch (const gls::InputError& e) {
            EXPECT_NE(std::string(e.what()).find("7999 neighbours (a fan's hub"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("--preconditioner jacobi"), std::string::npos) << e.what();
        }
    }
    SmoothOptions automatic = unheld(with(0.01, gls::SolverKind::conjugate_gradient));
    SmoothOptions jacobi = automatic;
    jacobi.preconditioner = gls::Preconditioner::jacobi;
    EXPECT_EQ(gls::smooth(mesh, {}, automatic).positions, gls::smooth(mesh, {}, jacobi).positions);
}

// A CAD fan's rims (the sides opposite its apices: the holes' circles) are found on the clean
// part and the noisy one alike, smoothed as closed curves and held: the part ends nearer the
// clean surface than its input, without shrinking, its holes their size. Without them held the
// holes widen; a scan-like mesh has none.
TEST(Gls, FanRimsAreSmoothedAsCurvesAndHeld) {
    gls::SynthOptions synth;
    synth.shape = gls::SynthShape::plate;
    synth.vertices = 8600;  // issue 13's part
    synth.noise = 0.3;
    const gls::SynthMeshes plate = gls::make_synthetic(synth);
    const std::uint64_t corners = 24, circles = 12, per_circle = (plate.clean.vertex_count() - corners) / circles;
    const gls::FanRims rims = gls::fan_rims(plate.clean);
    EXPECT_EQ(rims.sides.size(), circles * per_circle);
    EXPECT_EQ(gls::fan_rims(plate.noisy).sides, rims.sides);
    for (const auto& [a, b] : rims.sides)
        EXPECT_TRUE(a >= corners && b >= corners && (b - a == 1 || b - a == per_circle - 1));
    EXPECT_EQ(rims.corners.size(), corners);  // the block's, where its fans meet

    SmoothOptions reported;
    std::vector<double> shares;
    reported.progress = [&shares](const char* stage, double done) {
        if (std::string(stage) == gls::rims_stage) shares.push_back(done);
    };
    const gls::SmoothResult held = gls::smooth(plate.noisy, {}, reported);
    ASSERT_FALSE(shares.empty());
    EXPECT_TRUE(std::is_sorted(shares.begin(), shares.end()));
    EXPECT_GT(shares.front(), 0.0);
    EXPECT_EQ(shares.back(), 1.0);
    EXPECT_EQ(held.rim_vertices, plate.noisy.vertex_count());
    for (std::uint64_t v = 0; v < corners; ++v)
        for (int c = 0; c < 3; ++c) EXPECT_EQ(held.positions[3 * v + c], plate.noisy.positions[3 * v + c]);
    EXPECT_GE(held.rim_lambda, gls::min_curve_weight);
    EXPECT_LT(held.rim_lambda, 0.1 * SmoothOptions().barycenter_weight);
    EXPECT_EQ(held.boundary_vertices, 0u);
    EXPECT_EQ(held.boundary_curves, circles);
    const auto input = gls::compare_meshes(plate.noisy, plate.clean);
    const auto result = gls::compare_meshes(positions_of(plate.noisy, held.positions), plate.clean);
    EXPECT_LT(result.surface_rms_h, 0.5 * input.surface_rms_h);
    EXPECT_LE(std::abs(result.mean_signed_offset_h), 0.005);
    const gls::HoleSize holes = gls::hole_size(synth.shape, plate.clean, positions_of(plate.noisy, held.positions));
    EXPECT_LE(std::abs(holes.radius), 0.01);
    EXPECT_LE(std::abs(holes.loop_length), 0.01);

    SmoothOptions unheld;
    unheld.smooth_fan_rims = false;
    const gls::SmoothResult free = gls::smooth(plate.noisy, {}, unheld);
    EXPECT_EQ(free.rim_vertices, 0u);
    EXPECT_GT(gls::hole_size(synth.shape, plate.clean, positions_of(plate.noisy, free.positions)).radius, 0.03);

    synth.shape = gls::SynthShape::torus;
    const gls::FanRims none = gls::fan_rims(gls::make_synthetic(synth).noisy);
    EXPECT_TRUE(none.sides.empty() && none.corners.empty());
}

TEST(Gls, NormalMatrixIsSymmetricPositiveDefinite) {
    for (const Mesh& mesh : property_meshes()) {
        const gls::Adjacency adjacency = gls::build_adjacency(mesh);
        std::vector<std::uint8_t> fixed(mesh.vertex_count(), 0);
        for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
            fixed[v] = adjacency.offsets[v + 1] == adjacency.offsets[v];
        const auto system =
            gls::assemble_system(mesh, adjacency, {}, mesh.positions, mesh.positions, {}, fixed, with(0.05));
        const auto& m = system.matrix;
        Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(m.rows, m.rows);
        for (std::uint64_t r = 0; r < m.rows; ++r)
            for (std::uint64_t e = m.row_offsets[r]; e < m.row_offsets[r + 1]; ++e)
                dense(r, m.columns[e]) = m.values[e];
        EXPECT_LT((dense - dense.transpose()).cwiseAbs().maxCoeff(), 1e-14);
        Eigen::LLT<Eigen::MatrixXd> llt(dense);
        EXPECT_EQ(llt.info(), Eigen::Success);
        // Sorted columns within each row.
        for (std::uint64_t r = 0; r < m.rows; ++r)
            for (std::uint64_t e = m.row_offsets[r] + 1; e < m.row_offsets[r + 1]; ++e)
                EXPECT_LT(m.columns[e - 1], m.columns[e]);
    }
}

TEST(Gls, MatrixFreeOperatorEqualsTheAssembledMatrix) {
    for (const Mesh& mesh : property_meshes())
        for (auto kind : {gls::LaplacianWeights::uniform, gls::LaplacianWeights::cotangent,
                          gls::LaplacianWeights::smoothed_cotangent}) {
            const std::uint64_t n = mesh.vertex_count();
            const gls::Adjacency adjacency = gls::build_adjacency(mesh);
            const auto weights = gls::laplacian_weights(mesh, mesh.positions, adjacency, kind);
            std::vector<std::uint8_t> feature(n, 0), fixed(n, 0);
            for (std::uint64_t v = 0; v < n; v += 3) feature[v] = 1;
            for (std::uint64_t v = 0; v < n; ++v)
                fixed[v] = v % 11 == 5 || adjacency.offsets[v + 1] == adjacency.offsets[v];
            SmoothOptions options = with(0.07);
            options.feature_weight = 3;
            const auto system =
                gls::assemble_system(mesh, adjacency, weights, mesh.positions, mesh.positions, feature, fixed, options);
            const gls::NormalOperator op(mesh, adjacency, weights, feature, 0.07, 3);
            // M_UU p_U through both, with p zero on fixed vertices.
            std::vector<double> p(3 * n, 0.0), pu(3 * system.vertex_of_unknown.size()), y, yu;
            for (std::uint64_t u = 0; u < system.vertex_of_unknown.size(); ++u)
                for (int c = 0; c < 3; ++c)
                    pu[3 * u + c] = p[3 * system.vertex_of_unknown[u] + c] = std::sin(1.0 + u + c);
            op.apply(p, y);
            gls::multiply(system.matrix, pu, yu);
            const auto diagonal = op.diagonal();
            for (std::uint64_t u = 0; u < system.vertex_of_unknown.size(); ++u) {
                const std::uint32_t v = system.vertex_of_unknown[u];
                // Rounding is relative: a hub's rows (the book's edge) sum hundreds of terms.
                for (int c = 0; c < 3; ++c)
                    EXPECT_NEAR(y[3 * v + c], yu[3 * u + c], 1e-12 * std::max(1.0, std::fabs(yu[3 * u + c])));
                for (std::uint64_t e = system.matrix.row_offsets[u]; e < system.matrix.row_offsets[u + 1]; ++e)
                    if (system.matrix.columns[e] == static_cast<std::int32_t>(u)) {
                        EXPECT_NEAR(diagonal[v], system.matrix.values[e], 1e-12);
                    }
            }
        }
}

TEST(Gls, CgResidualIsBelowToleranceAndFixedVerticesDoNotMove) {
    for (const Mesh& mesh : property_meshes()) {
        gls::Constraints constraints;
        constraints.fixed.assign(mesh.vertex_count(), 0);
        for (std::uint64_t v = 0; v < mesh.vertex_count(); v += 7) constraints.fixed[v] = 1;
        SmoothOptions options = with(0.05, gls::SolverKind::conjugate_gradient);
        const auto result = gls::smooth(mesh, constraints, options);
        EXPECT_LE(result.residual, options.tolerance);
        for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v) {
            for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(result.positions[3 * v + c]));
            if (!constraints.fixed[v]) continue;
            for (int c = 0; c < 3; ++c) EXPECT_EQ(result.positions[3 * v + c], mesh.positions[3 * v + c]);
        }
    }
}

TEST(Gls, SerialAndParallelResultsAreIdentical) {
    gls::SynthOptions o;
    o.vertices = 40000;
    const Mesh mesh = gls::make_synthetic(o).noisy;
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const auto serial = gls::smooth(mesh, {}, with(0.05, gls::SolverKind::conjugate_gradient));
    omp_set_num_threads(std::max(2, threads));
    const auto parallel = gls::smooth(mesh, {}, with(0.05, gls::SolverKind::conjugate_gradient));
    omp_set_num_threads(threads);
    EXPECT_EQ(serial.positions, parallel.positions);
    EXPECT_EQ(serial.iterations, parallel.iterations);
}

TEST(Gls, CgAgreesWithDirectSolveOnNoisyShapes) {
    struct Case {
        gls::SynthShape shape;
        std::uint64_t vertices;
        double lambda;
    };
    const std::vector<Case> cases = {{gls::SynthShape::torus, 200000, 0.05}, {gls::SynthShape::sphere, 50000, 0.05},
                                     {gls::SynthShape::cube, 20000, 0.05},   {gls::SynthShape::sheet, 50000, 0.05},
                                     {gls::SynthShape::eight, 30000, 0.1},   {gls::SynthShape::torus, 10000, 0.01}};
    for (const auto& c : cases) {
        gls::SynthOptions o;
        o.shape = c.shape;
        o.vertices = c.vertices;
        const auto meshes = gls::make_synthetic(o);
        const auto direct = gls::smooth(meshes.noisy, {}, with(c.lambda));
        const auto cg = gls::smooth(meshes.noisy, {}, with(c.lambda, gls::SolverKind::conjugate_gradient));
        const double h = gls::mean_edge_length(meshes.noisy);
        EXPECT_LT(max_vertex_distance(cg.positions, direct.positions) / h, 1e-4)
            << "shape " << int(c.shape) << " vertices " << c.vertices << " lambda " << c.lambda;
        EXPECT_LE(cg.residual, SmoothOptions{}.tolerance);
    }
}

// IC(0) has no fill to drop on a tridiagonal matrix: it is the exact Cholesky factor there.
TEST(Gls, IncompleteCholeskyIsExactWithoutFill) {
    const std::uint64_t n = 50;
    gls::SparseMatrix a;
    a.rows = n;
    a.row_offsets.push_back(0);
    for (std::uint64_t i = 0; i < n; ++i) {
        if (i > 0) {
            a.columns.push_back(static_cast<std::int32_t>(i - 1));
            a.values.push_back(-1.0);
        }
        a.columns.push_back(static_cast<std::int32_t>(i));
        a.values.push_back(2.5 + 0.01 * static_cast<double>(i));
        if (i + 1 < n) {
            a.columns.push_back(static_cast<std::int32_t>(i + 1));
            a.values.push_back(-1.0);
        }
        a.row_offsets.push_back(a.columns.size());
    }
    const gls::IncompleteCholesky ic(a, 0.0);
    EXPECT_EQ(ic.shifts(), 0);
    std::vector<double> x(3 * n), b, z(3 * n);
    for (std::uint64_t i = 0; i < 3 * n; ++i)
        x[i] = std::sin(0.7 * static_cast<double>(i)) + 0.1 * static_cast<double>(i % 3);
    gls::multiply(a, x, b);
    ic.solve(b.data(), z.data());
    for (std::uint64_t i = 0; i < 3 * n; ++i) EXPECT_NEAR(z[i], x[i], 1e-12);
}

// Both preconditioners at both ends of the usual lambda range reach the direct solution.
TEST(Gls, BothPreconditionersAgreeWithTheDirectSolve) {
    const auto meshes = test_meshes::synthetic(gls::SynthShape::sheet, 20000);
    const double h = gls::mean_edge_length(meshes.noisy);
    for (double lambda : {0.05, 0.01}) {
        const auto direct = gls::smooth(meshes.noisy, {}, with(lambda));
        std::int64_t iterations[2] = {0, 0};
        for (auto kind : {gls::Preconditioner::jacobi, gls::Preconditioner::incomplete_cholesky}) {
            SmoothOptions options = with(lambda, gls::SolverKind::conjugate_gradient);
            options.preconditioner = kind;
            const auto cg = gls::smooth(meshes.noisy, {}, options);
            EXPECT_LT(max_vertex_distance(cg.positions, direct.positions) / h, 1e-4) << "lambda " << lambda;
            EXPECT_LE(cg.residual, options.tolerance);
            iterations[kind == gls::Preconditioner::incomplete_cholesky] = cg.iterations;
        }
        EXPECT_LT(iterations[1], iterations[0]) << "IC(0) takes fewer iterations, lambda " << lambda;
        std::printf("lambda %.2f: Jacobi %lld, IC(0) %lld iterations\n", lambda, static_cast<long long>(iterations[0]),
                    static_cast<long long>(iterations[1]));
    }
}

TEST(Gls, ClosedNoisySphereKeepsItsVolume) {
    const auto meshes = test_meshes::synthetic(gls::SynthShape::sphere, 50000);
    const auto result = gls::smooth(meshes.noisy, {}, with(0.05, gls::SolverKind::conjugate_gradient));
    const double clean = gls::signed_volume(meshes.clean);
    const double noisy = gls::signed_volume(meshes.noisy);
    const double smoothed = gls::signed_volume(positions_of(meshes.noisy, result.positions));
    EXPECT_LT(std::fabs(smoothed - noisy) / noisy, 1e-3);
    EXPECT_LT(std::fabs(smoothed - clean) / clean, 1e-3);
    // ... and it did smooth: the noise is mostly gone.
    const auto before = gls::compare_meshes(meshes.noisy, meshes.clean);
    const auto after = gls::compare_meshes(positions_of(meshes.noisy, result.positions), meshes.clean);
    EXPECT_LT(after.surface_rms_h, 0.4 * before.surface_rms_h);
}

// Mean inward displacement of the open sheet's boundary vertices, in mean edge lengths.
double boundary_pull_in(const gls::SynthMeshes& meshes, const std::vector<double>& result) {
    double sum = 0;
    int count = 0;
    for (std::uint64_t v = 0; v < meshes.clean.vertex_count(); ++v) {
        const double x = meshes.clean.positions[3 * v], y = meshes.clean.positions[3 * v + 1];
        const double rx = result[3 * v], ry = result[3 * v + 1];
        const bool left = x == 0, right = x == 1, bottom = y == 0, top = y == 1;
        if ((left || right) && (bottom || top)) continue;  // corners are held
        if (left) sum += rx - x;
        else if (right) sum += x - rx;
        else if (bottom) sum += ry - y;
        else if (top) sum += y - ry;
        else continue;
        ++count;
    }
    return sum / count / meshes.mean_edge_length;
}

TEST(Gls, OpenSheetBoundaryDoesNotPullIn) {
    const auto meshes = test_meshes::synthetic(gls::SynthShape::sheet, 20000);
    SmoothOptions options = with(0.05, gls::SolverKind::conjugate_gradient);
    const auto kept = gls::smooth(meshes.noisy, {}, options);
    EXPECT_GT(kept.boundary_vertices, 0u);
    EXPECT_EQ(kept.boundary_curves, 1u);
    const double kept_pull = boundary_pull_in(meshes, kept.positions);
    options.smooth_boundaries = false;
    const auto pulled = gls::smooth(meshes.noisy, {}, options);
    const double pulled_pull = boundary_pull_in(meshes, pulled.positions);
    EXPECT_LT(std::fabs(kept_pull), 0.01) << "with boundary curves";
    EXPECT_GT(pulled_pull, 0.1) << "the same solve without them pulls in, so the test can tell";
}

TEST(Gls, FeatureVerticesStayWithinTheirOmegaWeightedTolerance) {
    const auto meshes = test_meshes::synthetic(gls::SynthShape::torus, 20000);
    gls::Constraints constraints;
    constraints.feature.assign(meshes.noisy.vertex_count(), 0);
    for (std::uint64_t v = 0; v < meshes.noisy.vertex_count(); v += 97) constraints.feature[v] = 1;
    auto mean_feature_motion = [&](const std::vector<double>& p) {
        double sum = 0;
        int count = 0;
        for (std::uint64_t v = 0; v < meshes.noisy.vertex_count(); ++v)
            if (constraints.feature[v]) {
                double d2 = 0;
                for (int c = 0; c < 3; ++c) d2 += std::pow(p[3 * v + c] - meshes.noisy.positions[3 * v + c], 2);
                sum += std::sqrt(d2);
                ++count;
            }
        return sum / count;
    };
    const double free_motion = mean_feature_motion(gls::smooth(meshes.noisy, {}, with(0.05)).positions);
    SmoothOptions options = with(0.05);
    options.feature_weight = 5;
    const double omega5 = mean_feature_motion(gls::smooth(meshes.noisy, constraints, options).positions);
    options.feature_weight = 1;
    const double omega1 = mean_feature_motion(gls::smooth(meshes.noisy, constraints, options).positions);
    // A feature row omega^2 |x' - x|^2 against the local stiffness k of the rest of the energy
    // leaves about k / (k + omega^2) of the free motion: omega = 5 almost interpolates, and
    // omega = 1 lets the vertex drift several times further.
    EXPECT_LT(omega5, 0.1 * free_motion);
    EXPECT_GT(omega1, 2 * omega5);
    EXPECT_LT(omega1, free_motion);
    const double k = omega1 / (free_motion - omega1);  // from the omega = 1 run
    const double predicted5 = k / (k + 25) * free_motion;
    EXPECT_LT(omega5, 2 * predicted5);
    EXPECT_GT(omega5, 0.5 * predicted5);
}

TEST(Gls, NonManifoldAndMultiComponentInputWorks) {
    const Mesh mesh = test_meshes::non_manifold();
    const auto direct = gls::smooth(mesh, {}, with(0.1));
    const auto cg = gls::smooth(mesh, {}, with(0.1, gls::SolverKind::conjugate_gradient));
    for (double p : cg.positions) EXPECT_TRUE(std::isfinite(p));
    EXPECT_LT(max_difference(cg.positions, direct.positions), 1e-6);
    // The isolated vertex stays exactly where it is.
    for (int c = 0; c < 3; ++c) EXPECT_EQ(cg.positions[3 * 7 + c], mesh.positions[3 * 7 + c]);
}

// A loop of curve with nothing held is solved directly down to min_curve_weight, and the rims'
// cross-validation goes no lower than where the shortest such loop shrinks 0.25%; CG and
// surfaces keep min_barycenter_weight.
TEST(Gls, AFreeLoopIsHeldDownToItsOwnFloorWithoutShrinking) {
    const auto circle = [](std::uint32_t n, double noise) {
        Mesh loop;
        std::mt19937_64 random(n);
        std::normal_distribution<double> gaussian(0.0, noise * 2 * M_PI / n);
        loop.face_offsets.push_back(0);
        for (std::uint32_t k = 0; k < n; ++k) {
            const double angle = 2 * M_PI * k / n;
            loop.positions.insert(loop.positions.end(), {std::cos(angle) + gaussian(random),
                                                         std::sin(angle) + gaussian(random), gaussian(random)});
            loop.face_indices.insert(loop.face_indices.end(), {k, (k + 1) % n});
            loop.face_offsets.push_back(loop.face_indices.size());
        }
        return loop;
    };
    const auto mean_radius = [](const std::vector<double>& p) {
        double sum = 0;
        for (std::size_t v = 0; 3 * v < p.size(); ++v) sum += std::hypot(p[3 * v], p[3 * v + 1]);
        return sum / static_cast<double>(p.size() / 3);
    };
    for (const std::uint32_t n : {64u, 600u, 4096u, 30000u}) {
        const double floor = std::max(gls::min_curve_weight, 10 * (1 - std::cos(2 * M_PI / n)));
        const Mesh clean = circle(n, 0.0);
        EXPECT_GE(mean_radius(gls::smooth_curves(clean, {}, with(floor)).positions), 0.9975) << n;
    }
    // A clean 16-gon beside a loop whose noise is 100 times its spacing: the noise wants the
    // least lambda there is, and the 16-gon, which that would collapse, keeps its own floor.
    Mesh both = circle(30000, 100.0);
    const Mesh small = circle(16, 0.0);
    const auto first = static_cast<std::uint32_t>(both.vertex_count());
    for (std::uint64_t v = 0; v < small.vertex_count(); ++v)
        both.positions.insert(both.positions.end(), {small.positions[3 * v] + 5, small.positions[3 * v + 1], 0.0});
    for (const std::uint32_t v : small.face_indices) {
        both.face_indices.push_back(first + v);
        if (both.face_indices.size() % 2 == 0) both.face_offsets.push_back(both.face_indices.size());
    }
    const auto small_radius = [&](const std::vector<double>& p) {
        double sum = 0;
        for (std::size_t v = first; 3 * v < p.size(); ++v) sum += std::hypot(p[3 * v] - 5, p[3 * v + 1]);
        return sum / 16;
    };
    const gls::BoundaryCurves held = gls::smooth_rim_curves(both, {}, SmoothOptions(), {}, {});
    EXPECT_LT(held.lambda, 2.2 * gls::min_curve_weight);
    EXPECT_GE(small_radius(held.positions), 0.997);  // 0.25% is first order in 1 / N: 0.26% here
    EXPECT_LT(small_radius(gls::smooth_curves(both, {}, with(held.lambda)).positions), 0.5);
    // A low scanner confidence does not lower the floor.
    gls::Constraints doubted;
    doubted.confidence.assign(both.vertex_count(), 1.0);
    std::fill(doubted.confidence.begin() + first, doubted.confidence.end(), 0.1);
    EXPECT_GE(small_radius(gls::smooth_rim_curves(both, doubted, SmoothOptions(), {}, {}).positions), 0.997);
    // Where every curve is such a loop the grid starts at the least floor, where noise of 100
    // spacings ends.
    EXPECT_EQ(gls::choose_curve_weight(circle(600, 100.0), {}, SmoothOptions()), 10 * (1 - std::cos(2 * M_PI / 600)));
    const Mesh loop = circle(600, 0.0);
    EXPECT_NO_THROW(gls::smooth_curves(loop, {}, with(gls::min_curve_weight)));
    EXPECT_THROW(gls::smooth_curves(loop, {}, with(0.5 * gls::min_curve_weight)), gls::SolverError);
    EXPECT_THROW(
        gls::smooth_curves(loop, {}, with(0.5 * gls::min_barycenter_weight, gls::SolverKind::conjugate_gradient)),
        gls::SolverError);
}

// Both factorisations refuse a matrix that is not positive definite: a chain's (simplicial)
// and a dense one's (supernodal), and solve the positive definite ones.
TEST(Gls, DirectSolveRefusesAMatrixThatIsNotPositiveDefinite) {
    const auto matrix = [](std::uint64_t n, bool dense, double diagonal) {
        gls::SparseMatrix m;
        m.rows = n;
        m.row_offsets.push_back(0);
        for (std::uint64_t i = 0; i < n; ++i) {
            for (std::uint64_t j = 0; j < n; ++j)
                if (dense || (i > j ? i - j : j - i) <= 1) {
                    m.columns.push_back(static_cast<std::int32_t>(j));
                    m.values.push_back(i == j ? diagonal : 1.0);
                }
            m.row_offsets.push_back(m.columns.size());
        }
        return m;
    };
    static_assert(gls::direct_chain_entries >= 3 && gls::direct_chain_entries < 8, "a chain, then a dense matrix");
    for (const bool dense : {false, true}) {
        const std::uint64_t n = dense ? 8 : 50;
        const std::vector<double> rhs(3 * n, 1.0);
        std::vector<double> x;
        EXPECT_THROW(gls::solve_direct(matrix(n, dense, dense ? 0.5 : 1.0), rhs, x), gls::SolverError) << dense;
        EXPECT_LT(gls::solve_direct(matrix(n, dense, dense ? 2.0 : 3.0), rhs, x).residual, 1e-12) << dense;
    }
}

TEST(Gls, LambdaZeroNeedsAConstraintInEveryComponent) {
    const Mesh mesh = test_meshes::non_manifold();
    EXPECT_THROW(gls::smooth(mesh, {}, with(0.0)), gls::Error);
    gls::Constraints constraints;
    constraints.feature.assign(mesh.vertex_count(), 0);
    constraints.feature[0] = constraints.feature[8] = 1;
    SmoothOptions options = with(0.0);
    options.smooth_boundaries = false;
    const auto result = gls::smooth(mesh, constraints, options);
    for (double p : result.positions) EXPECT_TRUE(std::isfinite(p));
}

TEST(Features, FindsCubeEdgesAndNothingOnASphere) {
    gls::SynthOptions o;
    o.vertices = 30000;
    o.noise = 0.2;
    o.shape = gls::SynthShape::cube;
    const auto cube = gls::make_synthetic(o);
    const auto cube_features = gls::detect_features(cube.noisy);
    const double h = cube.mean_edge_length;
    // Distance of a clean vertex from the nearest cube edge (where two coordinates are +-1).
    auto edge_distance = [&](std::uint64_t v) {
        double d[3];
        for (int c = 0; c < 3; ++c) d[c] = 1 - std::fabs(cube.clean.positions[3 * v + c]);
        std::sort(d, d + 3);
        return std::hypot(d[0], d[1]);
    };
    std::vector<std::uint64_t> features;
    std::uint64_t found_on_crease = 0;
    for (std::uint64_t v = 0; v < cube.clean.vertex_count(); ++v)
        if (cube_features[v]) {
            features.push_back(v);
            found_on_crease += edge_distance(v) < 2 * h;
        }
    // Crease vertices with a feature vertex within 3 mean edge lengths.
    std::uint64_t crease = 0, covered = 0;
    for (std::uint64_t v = 0; v < cube.clean.vertex_count(); ++v) {
        if (edge_distance(v) > 0.5 * h) continue;
        ++crease;
        for (std::uint64_t f : features) {
            double d2 = 0;
            for (int c = 0; c < 3; ++c)
                d2 += std::pow(cube.clean.positions[3 * v + c] - cube.clean.positions[3 * f + c], 2);
            if (d2 < 9 * h * h) {
                ++covered;
                break;
            }
        }
    }
    const std::uint64_t found = features.size(), crease_found = covered;
    EXPECT_GT(covered, 0.8 * crease) << "the feature vertices follow all of every edge";
    EXPECT_GT(found_on_crease, 0.9 * found) << "and lie on the edges, within 2 mean edge lengths";
    o.shape = gls::SynthShape::sphere;
    const auto sphere = gls::make_synthetic(o);
    const auto sphere_features = gls::detect_features(sphere.noisy);
    std::uint64_t on_sphere = 0;
    for (auto f : sphere_features) on_sphere += f;
    EXPECT_LT(on_sphere, sphere.noisy.vertex_count() / 200);
    std::printf("cube: %llu crease vertices, %llu covered, %llu features in all; sphere: %llu features\n",
                (unsigned long long)crease, (unsigned long long)crease_found, (unsigned long long)found,
                (unsigned long long)on_sphere);
}

// Distance of a cube vertex from the nearest edge (where two coordinates are +-1).
double cube_edge_distance(const Mesh& clean, std::uint64_t v) {
    double d[3];
    for (int c = 0; c < 3; ++c) d[c] = 1 - std::fabs(clean.positions[3 * v + c]);
    std::sort(d, d + 3);
    return std::hypot(d[0], d[1]);
}

TEST(Creases, FollowTheCubeEdgesAndNotASphere) {
    const auto cube = test_meshes::synthetic(gls::SynthShape::cube, 30000, 0.3);
    const double h = cube.mean_edge_length;
    const gls::Creases creases = gls::find_creases(cube.noisy, {});
    std::uint64_t on_edge = 0;
    for (std::uint64_t k = 0; k < creases.side_count(); ++k)
        on_edge += cube_edge_distance(cube.clean, creases.sides[2 * k]) < 0.01 * h &&
                   cube_edge_distance(cube.clean, creases.sides[2 * k + 1]) < 0.01 * h;
    // The sides that lie along the cube's edges.
    const gls::Adjacency adjacency = gls::build_adjacency(cube.clean);
    std::uint64_t edge_sides = 0;
    for (std::uint64_t v = 0; v < cube.clean.vertex_count(); ++v)
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e) {
            const std::uint32_t w = adjacency.neighbours[e];
            if (w <= v || cube_edge_distance(cube.clean, v) > 0.01 * h || cube_edge_distance(cube.clean, w) > 0.01 * h)
                continue;
            // Both ends on an edge, and on the same one: the side's midpoint is on it too.
            double mid[3], d[3];
            for (int c = 0; c < 3; ++c) {
                mid[c] = 0.5 * (cube.clean.positions[3 * v + c] + cube.clean.positions[3 * w + c]);
                d[c] = 1 - std::fabs(mid[c]);
            }
            std::sort(d, d + 3);
            edge_sides += std::hypot(d[0], d[1]) < 0.01 * h;
        }
    // Measured: 89% of the edge sides found, 96% of the creases on the edges.
    EXPECT_GT(on_edge, 0.7 * edge_sides) << "the creases follow the edges";
    EXPECT_GT(on_edge, 0.8 * creases.side_count()) << "and mostly lie on them";
    // At 0.3 h the filter flattens a curved surface into facets; the flank checks reject their
    // seams (without them 0.5% of a sphere's sides were creases).
    const auto sphere = test_meshes::synthetic(gls::SynthShape::sphere, 30000, 0.3);
    const std::uint64_t false_creases = gls::find_creases(sphere.noisy, {}).side_count();
    EXPECT_EQ(false_creases, 0u) << "a sphere has no crease";
    std::printf("cube: %llu edge sides, %llu creases, %llu on the edges; sphere: %llu creases\n",
                (unsigned long long)edge_sides, (unsigned long long)creases.side_count(), (unsigned long long)on_edge,
                (unsigned long long)false_creases);
}

// Noise tilts some faces beside an edge halfway to the other flank, and a bilateral filter then
// gives them that flank's normal. The guides of the first iterations keep them on their own.
TEST(Creases, GuidesKeepTheFacesBesideAnEdgeOnTheirFlank) {
    const auto cube = test_meshes::synthetic(gls::SynthShape::cube, 30000, 0.3);
    const Mesh& clean = cube.clean;
    std::vector<double> truth(3 * clean.face_count());
    std::vector<std::uint8_t> beside_edge(clean.face_count(), 0);
    for (std::uint64_t f = 0; f < clean.face_count(); ++f) {
        std::vector<const double*> corners;
        for (std::uint64_t c = clean.face_offsets[f]; c < clean.face_offsets[f + 1]; ++c) {
            const std::uint64_t v = clean.face_indices[c];
            corners.push_back(&clean.positions[3 * v]);
            beside_edge[f] |= cube_edge_distance(clean, v) < 0.01 * cube.mean_edge_length;
        }
        gls::add_face_normal(corners.data(), corners.size(), &truth[3 * f]);
    }
    gls::normalize_normals(truth.data(), clean.face_count());
    // Faces beside an edge whose filtered normal is nearer the other flank's than their own.
    auto flipped = [&](int guided_iterations) {
        gls::CreaseOptions options;
        options.guided_iterations = guided_iterations;
        const std::vector<double> filtered = gls::filter_face_normals(cube.noisy, options);
        std::uint64_t count = 0;
        for (std::uint64_t f = 0; f < clean.face_count(); ++f) {
            const double* a = &filtered[3 * f];
            const double* b = &truth[3 * f];
            count += beside_edge[f] && a[0] * b[0] + a[1] * b[1] + a[2] * b[2] < std::cos(M_PI / 4);
        }
        return count;
    };
    const std::uint64_t bilateral = flipped(0), guided = flipped(gls::CreaseOptions{}.guided_iterations);
    const auto beside = static_cast<std::uint64_t>(std::count(beside_edge.begin(), beside_edge.end(), 1));
    std::printf("faces beside an edge on the other flank: %llu bilateral, %llu guided, of %llu\n",
                (unsigned long long)bilateral, (unsigned long long)guided, (unsigned long long)beside);
    // Measured: 156 bilateral, 73 guided, of 3,360.
    EXPECT_GT(bilateral, beside / 50) << "the noise this test is about";
    EXPECT_LT(3 * guided, 2 * bilateral);
}

// The out-of-core halo holds crease_rings() + 1 rings for the creases: a region that holds
// them around a core finds the core's filtered normals, trusted faces and crease sides with the
// whole mesh's bits; a much smaller one does not.
TEST(Creases, TheCreaseHaloHoldsAllTheFilterAndTheTestsRead) {
    const auto cube = test_meshes::synthetic(gls::SynthShape::cube, 20000, 0.3);
    const Mesh& mesh = cube.noisy;
    const std::uint64_t n = mesh.vertex_count(), m = mesh.face_count();
    std::uint64_t seed = 0;
    while (cube_edge_distance(cube.clean, seed) > 0.01 * cube.mean_edge_length) ++seed;
    // Vertex rings from the seed, a ring being one step across faces (as a patch's halo grows).
    std::vector<int> ring(n, -1);
    ring[seed] = 0;
    const gls::CreaseOptions options;
    const int core = 6, reach = core + gls::crease_rings(options) + 1;
    for (int r = 0; r < reach; ++r)
        for (std::uint64_t f = 0; f < m; ++f) {
            bool touches = false;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                touches |= ring[mesh.face_indices[c]] == r;
            if (!touches) continue;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                if (ring[mesh.face_indices[c]] < 0) ring[mesh.face_indices[c]] = r + 1;
        }
    const gls::Creases whole = gls::find_creases(mesh, options);
    auto in_core = [&](std::uint64_t v) { return ring[v] >= 0 && ring[v] <= core; };
    // The region within `rings` of the seed, in the mesh's order, and how many core items differ.
    auto differences = [&](int rings) {
        std::vector<std::int64_t> index(n, -1);
        Mesh region;
        for (std::uint64_t v = 0; v < n; ++v)
            if (ring[v] >= 0 && ring[v] <= rings) {
                index[v] = static_cast<std::int64_t>(region.vertex_count());
                region.positions.insert(region.positions.end(), &mesh.positions[3 * v], &mesh.positions[3 * v + 3]);
            }
        std::vector<std::uint64_t> face_of;  // region face -> mesh face
        region.face_offsets.push_back(0);
        for (std::uint64_t f = 0; f < m; ++f) {
            bool inside = true;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                inside &= index[mesh.face_indices[c]] >= 0;
            if (!inside) continue;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                region.face_indices.push_back(static_cast<std::uint32_t>(index[mesh.face_indices[c]]));
            region.face_offsets.push_back(region.face_indices.size());
            face_of.push_back(f);
        }
        const gls::Creases part = gls::find_creases(region, options);
        std::uint64_t differing = 0, core_faces = 0;
        for (std::uint64_t g = 0; g < face_of.size(); ++g) {
            const std::uint64_t f = face_of[g];
            bool inside = true;
            for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                inside &= in_core(mesh.face_indices[c]);
            if (!inside) continue;
            ++core_faces;
            bool same = part.trusted_faces[g] == whole.trusted_faces[f];
            for (int c = 0; c < 3; ++c) same &= part.face_normals[3 * g + c] == whole.face_normals[3 * f + c];
            differing += !same;
        }
        auto core_sides = [&](const gls::Creases& creases, const std::vector<std::uint64_t>* vertex_of) {
            std::vector<std::pair<std::uint64_t, std::uint64_t>> sides;
            for (std::uint64_t k = 0; k < creases.side_count(); ++k) {
                std::uint64_t a = creases.sides[2 * k], b = creases.sides[2 * k + 1];
                if (vertex_of) a = (*vertex_of)[a], b = (*vertex_of)[b];
                if (in_core(a) && in_core(b)) sides.emplace_back(std::min(a, b), std::max(a, b));
            }
            std::sort(sides.begin(), sides.end());
            return sides;
        };
        std::vector<std::uint64_t> vertex_of;
        for (std::uint64_t v = 0; v < n; ++v)
            if (index[v] >= 0) vertex_of.push_back(v);
        const auto found = core_sides(part, &vertex_of), expected = core_sides(whole, nullptr);
        EXPECT_GT(core_faces, 100u);
        return std::make_pair(differing, found == expected && !expected.empty());
    };
    const auto [differing, same_sides] = differences(reach);
    EXPECT_EQ(differing, 0u) << "core faces whose filtered normal or trust differs";
    EXPECT_TRUE(same_sides) << "the core's crease sides";
    // Measured: the core's normals match from 20 rings around it on (the single-precision
    // filter rounds away what comes from further); at 10 rings most of them differ.
    EXPECT_GT(differences(core + 10).first, 100u) << "a region too small changes the core's normals";
}

TEST(Creases, CreaseRowsKeepTheOperatorSymmetricPositiveDefinite) {
    const auto cube = test_meshes::synthetic(gls::SynthShape::cube, 8000, 0.3);
    // Also with a face that repeats a corner (a, a, b), trusted: it is listed twice at a, and
    // its rows must still count once per side.
    Mesh repeated = cube.noisy;
    const std::uint32_t a = repeated.face_indices[0], b = repeated.face_indices[1];
    repeated.face_indices.insert(repeated.face_indices.end(), {a, a, b});
    repeated.face_offsets.push_back(repeated.face_indices.size());
    for (const Mesh* mesh_ptr : {static_cast<const Mesh*>(&cube.noisy), static_cast<const Mesh*>(&repeated)}) {
        const Mesh& mesh = *mesh_ptr;
        const std::uint64_t n = mesh.vertex_count(), m = mesh.face_count();
        const gls::Adjacency adjacency = gls::build_adjacency(mesh);
        gls::Creases creases = gls::find_creases(mesh, {});
        ASSERT_GT(creases.side_count(), 0u);
        if (mesh_ptr == &repeated) {
            creases.trusted_faces.resize(m, 0);
            creases.trusted_faces[m - 1] = 1;
            for (int d = 0; d < 3; ++d) creases.face_normals[3 * (m - 1) + d] = creases.face_normals[d];
        }
        const auto weights = gls::crease_weights(adjacency, creases, {});
        gls::NormalOperator op(mesh, adjacency, weights, {}, 0.05, 5);
        op.add_crease_rows(creases, 1.0, 0.5);
        ASSERT_TRUE(op.coupled());
        std::vector<double> p(3 * n), q(3 * n), mp, mq;
        for (std::uint64_t i = 0; i < 3 * n; ++i) {
            p[i] = std::sin(1.0 + 0.7 * static_cast<double>(i));
            q[i] = std::cos(2.0 + 1.3 * static_cast<double>(i));
        }
        // Concentrated at the repeated corner and its far end too, so that their entries count.
        p[3 * std::uint64_t{a}] += 5;
        q[3 * std::uint64_t{b} + 1] += 5;
        op.apply(p, mp);
        op.apply(q, mq);
        double qmp = 0, pmq = 0, pmp = 0, pp = 0;
        for (std::uint64_t i = 0; i < 3 * n; ++i) {
            qmp += q[i] * mp[i];
            pmq += p[i] * mq[i];
            pmp += p[i] * mp[i];
            pp += p[i] * p[i];
        }
        EXPECT_NEAR(qmp, pmq, 1e-10 * std::fabs(qmp)) << (mesh_ptr == &repeated ? "with a repeated corner" : "");
        EXPECT_GT(pmp, 1e-4 * pp);
        // A crease vertex's umbrella row still sums to zero.
        for (std::uint64_t v = 0; v < n; ++v) {
            double sum = 0;
            for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
                sum += weights.empty() ? 1.0 / static_cast<double>(adjacency.offsets[v + 1] - adjacency.offsets[v])
                                       : weights[e];
            if (adjacency.offsets[v + 1] > adjacency.offsets[v]) {
                EXPECT_NEAR(sum, 1.0, 1e-12);
            }
        }
    }
}

TEST(Creases, KeepTheCubeEdgesSharperThanPlainGls) {
    const auto cube = test_meshes::synthetic(gls::SynthShape::cube, 30000, 0.3);
    SmoothOptions options = with(0.05, gls::SolverKind::conjugate_gradient);
    const auto plain = gls::smooth(cube.noisy, {}, options);
    options.smooth_creases = true;
    const auto sharp = gls::smooth(cube.noisy, {}, options);
    EXPECT_GT(sharp.crease_sides, 0u);
    EXPECT_LT(sharp.residual, 10 * options.tolerance);
    const auto plain_error = gls::compare_meshes(positions_of(cube.noisy, plain.positions), cube.clean);
    const auto sharp_error = gls::compare_meshes(positions_of(cube.noisy, sharp.positions), cube.clean);
    EXPECT_LT(sharp_error.normal_angle_degrees, 0.4 * plain_error.normal_angle_degrees);
    EXPECT_LT(std::fabs(sharp_error.mean_signed_offset_h), 0.01);
    std::printf("cube normal error: plain %.3f deg, creases %.3f deg (%llu crease sides)\n",
                plain_error.normal_angle_degrees, sharp_error.normal_angle_degrees,
                (unsigned long long)sharp.crease_sides);
    options.solver = gls::SolverKind::direct;
    EXPECT_THROW(gls::smooth(cube.noisy, {}, options), gls::InputError) << "the direct solver has no crease rows";
}

// Away from creases the normal rows go where the filtered normals vary smoothly: most of a
// finely meshed sphere, which they then denoise better than the umbrella alone.
TEST(Creases, TrustedFilteredNormalsDenoiseASmoothSurface) {
    const auto sphere = test_meshes::synthetic(gls::SynthShape::sphere, 30000, 0.1);
    SmoothOptions options = with(0.05, gls::SolverKind::conjugate_gradient);
    const auto plain = gls::smooth(sphere.noisy, {}, options);
    options.smooth_creases = true;
    const auto trusted = gls::smooth(sphere.noisy, {}, options);
    EXPECT_EQ(trusted.crease_sides, 0u);
    EXPECT_GT(trusted.trusted_faces, sphere.noisy.face_count() / 2);
    EXPECT_LT(trusted.residual, 10 * options.tolerance);
    const auto plain_error = gls::compare_meshes(positions_of(sphere.noisy, plain.positions), sphere.clean);
    const auto trusted_error = gls::compare_meshes(positions_of(sphere.noisy, trusted.positions), sphere.clean);
    EXPECT_LT(trusted_error.normal_angle_degrees, 0.75 * plain_error.normal_angle_degrees);
    EXPECT_LT(trusted_error.surface_rms_h, plain_error.surface_rms_h);
    EXPECT_LT(std::fabs(trusted_error.mean_signed_offset_h), 0.005);
    std::printf("sphere normal error: plain %.3f deg, trusted normals %.3f deg (%llu of %llu faces)\n",
                plain_error.normal_angle_degrees, trusted_error.normal_angle_degrees,
                (unsigned long long)trusted.trusted_faces, (unsigned long long)sphere.noisy.face_count());
    // trust_rings 0: rows only at creases, of which a sphere has none, so plain GLS's result.
    options.creases.trust_rings = 0;
    const auto none = gls::smooth(sphere.noisy, {}, options);
    EXPECT_EQ(none.trusted_faces, 0u);
    EXPECT_EQ(none.positions, plain.positions);
}

}  // namespace

namespace {

TEST(RealScans, CgAgreesWithDirectSolve) {
    const std::vector<std::string> names = {"bunny_zipper_res2.ply", "raw_bunny_bun000.ply", "dragon_vrip_res3.ply",
                                            "photogrammetry_seaVase.ply", "lucy_partial_scan.ply"};
    int found = 0;
    for (const auto& name : names) {
        const std::string path = std::string(GLS_SHARED_DATA) + "/" + name;
        if (!std::ifstream(path)) continue;
        ++found;
        const Mesh mesh = gls::extract_mesh(gls::read_ply(path), path);
        const double h = gls::mean_edge_length(mesh);
        for (double lambda : {0.05, 0.01}) {
            const auto direct = gls::smooth(mesh, {}, with(lambda));
            const auto cg = gls::smooth(mesh, {}, with(lambda, gls::SolverKind::conjugate_gradient));
            EXPECT_LT(max_vertex_distance(cg.positions, direct.positions) / h, 1e-4) << name << " lambda " << lambda;
            for (double p : cg.positions) ASSERT_TRUE(std::isfinite(p)) << name;
        }
    }
    if (found == 0) GTEST_SKIP() << "shared data not present in " << GLS_SHARED_DATA;
}

}  // namespace

namespace {

// Confidence weights: all equal to 1 is the paper's system; any weights keep CG = direct and
// the normal matrix symmetric positive definite (its CG converges); negative ones are refused.
TEST(Gls, ConfidenceWeightsTheDataTerms) {
    gls::SynthOptions o;
    o.shape = gls::SynthShape::sheet;
    o.vertices = 20000;
    const auto meshes = gls::make_synthetic(o);
    const std::uint64_t n = meshes.noisy.vertex_count();
    const double h = gls::mean_edge_length(meshes.noisy);
    gls::Constraints ones;
    ones.confidence.assign(n, 1.0);
    const auto plain = gls::smooth(meshes.noisy, {}, with(0.05));
    EXPECT_LT(max_vertex_distance(gls::smooth(meshes.noisy, ones, with(0.05)).positions, plain.positions) / h, 1e-9);
    gls::Constraints varied;
    varied.confidence.resize(n);
    varied.feature.assign(n, 0);
    for (std::uint64_t v = 0; v < n; ++v) {
        varied.confidence[v] = v % 3 == 0 ? 0.1 : 1.6;
        varied.feature[v] = v % 97 == 0;
    }
    const auto direct = gls::smooth(meshes.noisy, varied, with(0.05));
    const auto cg = gls::smooth(meshes.noisy, varied, with(0.05, gls::SolverKind::conjugate_gradient));
    EXPECT_LT(max_vertex_distance(cg.positions, direct.positions) / h, 1e-4);
    EXPECT_LE(cg.residual, SmoothOptions{}.tolerance);
    EXPECT_GT(max_vertex_distance(direct.positions, plain.positions) / h, 1e-3) << "the weights change the result";
    varied.confidence[7] = -1;
    EXPECT_THROW(gls::smooth(meshes.noisy, varied, with(0.05)), gls::InputError);
}

}  // namespace

namespace {

// The noise estimate against the noise synthesised, on closed and open shapes, at any scale.
TEST(Noise, EstimateIsWithinFivePercentOfTheTruth) {
    for (auto shape : {gls::SynthShape::torus, gls::SynthShape::sphere, gls::SynthShape::sheet}) {
        for (double sigma : {0.02, 0.1, 0.3}) {
            gls::SynthOptions o;
            o.shape = shape;
            o.vertices = 40000;
            o.noise = sigma;
            gls::SynthMeshes meshes = gls::make_synthetic(o);
            const gls::NoiseEstimate estimate = gls::estimate_noise(meshes.noisy);
            // In the clean mesh's h, as synthesised; the denoised h must recover it too.
            EXPECT_NEAR(estimate.sigma / meshes.mean_edge_length, sigma, 0.05 * sigma) << int(shape) << " " << sigma;
            EXPECT_NEAR(estimate.sigma_h(), sigma, 0.05 * sigma) << int(shape) << " " << sigma;
            for (double& p : meshes.noisy.positions) p *= 1e-4;
            EXPECT_NEAR(gls::estimate_noise(meshes.noisy).sigma_h(), estimate.sigma_h(), 1e-6 * sigma)
                << "the estimate does not depend on the units";
        }
    }
}

// The sampled rings' incidence gives every sample the residual the whole incidence gives, bit
// for bit, on a closed shape, an open one and a CAD fan (hubs of thousands of faces).
TEST(Noise, SampledIncidenceGivesTheResidualsOfTheWholeOne) {
    for (auto shape : {gls::SynthShape::torus, gls::SynthShape::sheet, gls::SynthShape::cylinder}) {
        gls::SynthOptions o;
        o.shape = shape;
        o.vertices = 6000;
        o.noise = 0.3;
        const Mesh mesh = gls::make_synthetic(o).noisy;
        const std::uint64_t n = mesh.vertex_count(), stride = 7;
        std::vector<std::uint8_t> sampled(n, 0);
        for (std::uint64_t v = 0; v < n; v += stride) sampled[v] = 1;
        const gls::VertexFaces whole = gls::vertex_faces(mesh), part = gls::noise_incidence(mesh, sampled);
        EXPECT_LT(part.faces.size(), whole.faces.size()) << int(shape);
        std::uint64_t finite = 0;
        for (std::uint64_t v = 0; v < n; v += stride) {
            const double a = gls::noise_residual(mesh, whole, static_cast<std::uint32_t>(v));
            const double b = gls::noise_residual(mesh, part, static_cast<std::uint32_t>(v));
            if (std::isnan(a)) {
                EXPECT_TRUE(std::isnan(b)) << int(shape) << " vertex " << v;
                continue;
            }
            ++finite;
            EXPECT_EQ(a, b) << int(shape) << " vertex " << v;
        }
        EXPECT_GT(finite, n / stride / 2) << int(shape);
    }
}

}  // namespace

namespace {

// The mean squared error along the normals of x^ (`result`) against the clean positions, in
// h^2: what choose_barycenter_weight() estimates without the clean mesh.
double normal_error_h2(const Mesh& result, const Mesh& clean, double h) {
    const std::vector<double> normals = gls::vertex_normals(result, result.positions);
    double sum = 0;
    for (std::uint64_t v = 0; v < result.vertex_count(); ++v) {
        double along = 0;
        for (int d = 0; d < 3; ++d)
            along += normals[3 * v + d] * (result.positions[3 * v + d] - clean.positions[3 * v + d]);
        sum += along * along;
    }
    return sum / static_cast<double>(result.vertex_count()) / (h * h);
}

// Stein's estimate against the true error it estimates, candidate by candidate, and the chosen
// lambda against the grid's best by the distance to the clean surface, at low and high noise.
TEST(Lambda, RiskEstimateTracksTheTrueErrorAndTheChoiceIsNearTheBest) {
    for (auto shape : {gls::SynthShape::torus, gls::SynthShape::sphere, gls::SynthShape::sheet}) {
        for (double sigma : {0.05, 0.3}) {
            gls::SynthOptions synth;
            synth.shape = shape;
            synth.vertices = 4000;
            synth.noise = sigma;
            const gls::SynthMeshes meshes = gls::make_synthetic(synth);
            // The synthesised sigma, so that the estimate's own error (tested above) stays out.
            gls::NoiseEstimate noise = gls::estimate_noise(meshes.noisy);
            noise.sigma = sigma * meshes.mean_edge_length;
            const gls::LambdaChoice choice =
                gls::choose_barycenter_weight(meshes.noisy, noise, gls::LaplacianWeights::automatic);
            ASSERT_EQ(choice.risk_h2.size(), choice.candidates.size());
            EXPECT_EQ(choice.sample_vertices, meshes.noisy.vertex_count()) << "every vertex in a face counts";
            EXPECT_GE(choice.lambda, gls::LambdaOptions().smallest);
            EXPECT_LE(choice.lambda, gls::LambdaOptions().largest);
            double best = 1e300;
            int evaluated = 0;
            for (std::size_t k = 0; k < choice.candidates.size(); ++k) {
                SmoothOptions options = with(choice.candidates[k], gls::SolverKind::conjugate_gradient);
                options.weights = gls::LaplacianWeights::uniform;
                const Mesh result = positions_of(meshes.noisy, gls::smooth(meshes.noisy, {}, options).positions);
                best = std::min(best, gls::compare_meshes(result, meshes.clean).surface_rms_h);
                if (std::isnan(choice.risk_h2[k])) continue;
                ++evaluated;
                // Unbiased: off by the realisation's own spread, sum_i s_i^2 against N sigma^2, whose
                // standard deviation is sqrt(2 / N) sigma^2 per vertex (3 of them allowed).
                const double truth = normal_error_h2(result, meshes.clean, noise.h);
                const double spread = std::sqrt(2.0 / static_cast<double>(choice.sample_vertices)) * sigma * sigma;
                EXPECT_NEAR(choice.risk_h2[k], truth, 0.1 * truth + 3 * spread)
                    << int(shape) << " " << sigma << " lambda " << choice.candidates[k];
            }
            EXPECT_GE(evaluated, 2);
            SmoothOptions chosen = with(choice.lambda, gls::SolverKind::conjugate_gradient);
            const Mesh result = positions_of(meshes.noisy, gls::smooth(meshes.noisy, {}, chosen).positions);
            EXPECT_LE(gls::compare_meshes(result, meshes.clean).surface_rms_h, 1.05 * best)
                << int(shape) << " " << sigma << " chose " << choice.lambda;
        }
    }
}

TEST(Lambda, ChoiceIsTheSameOnAnyThreadCountAndTheDefaultOnCadFans) {
    gls::SynthOptions synth;
    synth.vertices = 4000;
    synth.noise = 0.1;
    const gls::SynthMeshes meshes = gls::make_synthetic(synth);
    const gls::NoiseEstimate noise = gls::estimate_noise(meshes.noisy);
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const gls::LambdaChoice one = gls::choose_barycenter_weight(meshes.noisy, noise, gls::LaplacianWeights::uniform);
    omp_set_num_threads(std::max(2, threads));
    const gls::LambdaChoice two = gls::choose_barycenter_weight(meshes.noisy, noise, gls::LaplacianWeights::uniform);
    omp_set_num_threads(threads);
    EXPECT_EQ(one.lambda, two.lambda);
    ASSERT_EQ(one.risk_h2.size(), two.risk_h2.size());
    for (std::size_t k = 0; k < one.risk_h2.size(); ++k)
        if (!std::isnan(one.risk_h2[k]) || !std::isnan(two.risk_h2[k])) {
            EXPECT_EQ(one.risk_h2[k], two.risk_h2[k]);
        }
    gls::LambdaOptions empty;
    empty.candidates = 0;
    EXPECT_THROW(gls::choose_barycenter_weight(meshes.noisy, noise, gls::LaplacianWeights::uniform, empty),
                 gls::InputError);

    synth.shape = gls::SynthShape::plate;
    synth.vertices = 3000;
    synth.noise = 0.3;
    const gls::SynthMeshes plate = gls::make_synthetic(synth);
    const gls::LambdaChoice fans =
        gls::choose_barycenter_weight(plate.noisy, gls::estimate_noise(plate.noisy), gls::LaplacianWeights::automatic);
    EXPECT_EQ(fans.lambda, SmoothOptions().barycenter_weight) << "the noise estimate says nothing on fans";
    EXPECT_TRUE(fans.risk_h2.empty());
}

// The default lambda from the noise: never below the paper's 0.05 (reached from 0.18 h up),
// never above 1, smaller for more noise, and 0.05 on CAD fans whatever the estimate says.
TEST(Lambda, FromTheNoiseFallsWithTheNoiseWithinItsRange) {
    const double paper = SmoothOptions().barycenter_weight;
    double last = 2;
    for (double noise = 0; noise < 2; noise += 0.005) {
        const double lambda = gls::barycenter_weight_for_noise(noise);
        EXPECT_LE(lambda, last) << noise;
        EXPECT_GE(lambda, paper);
        EXPECT_LE(lambda, 1.0);
        last = lambda;
    }
    EXPECT_EQ(gls::barycenter_weight_for_noise(0), 1.0);
    EXPECT_EQ(gls::barycenter_weight_for_noise(0.2), paper);
    EXPECT_EQ(gls::barycenter_weight_for_noise(0.5), paper);
    EXPECT_NEAR(gls::barycenter_weight_for_noise(0.05), gls::noise_lambda_scale / 0.05, 1e-15);
    EXPECT_EQ(gls::barycenter_weight_for_noise(0.05, 40, 100), paper) << "fans";
    EXPECT_GT(gls::barycenter_weight_for_noise(0.05, 10, 100), paper) << "10% thin faces is not yet a fan";
}

}  // namespace
