// GLS driver for one mesh or patch: boundary curves first (Ji, Liu, Wang 2005, sec. on open
// meshes), then the surface with the curves held fixed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "core/geometry.h"
#include "core/pages.h"
#include "gls.h"
#include "internal.h"

namespace gls {
namespace {

struct Stage {
    std::vector<double> positions;
    SolveReport report;
};

// Each vertex j couples every pair of its closed ring in the assembled normal matrix, so the
// matrix holds at most sum_j (deg j + 1)^2 entries: about 49 per vertex on a scan, but d^2 for
// a CAD fan's hub of d neighbours (a 1M-vertex plate's 83k-neighbour hubs: 10^10 and more).
// Refused above both of these (a small mesh with a hub assembles in little memory anyway).
constexpr double max_assembled_entries_per_vertex = 400;
constexpr double max_assembled_entries = 1e8;  // 1.2 GB

double assembled_entries_bound(const Adjacency& adjacency) {
    double entries = 0;
    for (std::uint64_t v = 0; v + 1 < adjacency.offsets.size(); ++v) {
        const double row = static_cast<double>(adjacency.offsets[v + 1] - adjacency.offsets[v] + 1);
        entries += row * row;
    }
    return entries;
}

bool assembly_fits(const Adjacency& adjacency) {
    const double n = static_cast<double>(std::max<std::uint64_t>(adjacency.offsets.size() - 1, 1));
    const double entries = assembled_entries_bound(adjacency);
    return entries <= max_assembled_entries_per_vertex * n || entries <= max_assembled_entries;
}

void check_assembly_fits(const Adjacency& adjacency, const char* what) {
    if (assembly_fits(adjacency)) return;
    std::uint64_t widest = 0;
    for (std::uint64_t v = 0; v + 1 < adjacency.offsets.size(); ++v)
        widest = std::max(widest, adjacency.offsets[v + 1] - adjacency.offsets[v]);
    char text[512];
    // 12 bytes an entry: the value and its column.
    std::snprintf(text, sizeof text,
                  "%s assembles the normal matrix, which could hold up to %.3g GB: a vertex has %llu neighbours (a "
                  "fan's hub, as CAD exports have) and each pair of them is an entry; use the conjugate-gradient "
                  "solver with the Jacobi preconditioner (--solver cg --preconditioner jacobi)",
                  what, 12e-9 * assembled_entries_bound(adjacency), static_cast<unsigned long long>(widest));
    throw InputError(text);
}

// Solves one GLS system over `mesh`'s faces and returns all positions (fixed ones copied).
// `fixed_values` is taken to become the result (the CG's start), one fresh 3n array fewer.
Stage solve_stage(const Mesh& mesh, const Adjacency& adjacency, LaplacianWeights kind, const std::vector<double>& data,
                  std::vector<double> fixed_values, const std::vector<std::uint8_t>& feature,
                  const std::vector<std::uint8_t>& fixed, const std::vector<double>& confidence, const Creases* creases,
                  const SmoothOptions& options, SmoothResult& totals) {
    auto start = std::chrono::steady_clock::now();
    // Vertices with no neighbours in this mesh stay where they are.
    std::vector<std::uint8_t> held = fixed;
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
        if (adjacency.offsets[v + 1] == adjacency.offsets[v]) held[v] = 1;
    const bool curves = mesh.face_count() > 0 && mesh.face_offsets[1] == 2;
    const double least = curves && options.solver == SolverKind::direct ? min_curve_weight : min_barycenter_weight;
    if (options.barycenter_weight < least)
        detail::check_components_constrained(mesh, adjacency, feature, held, options.feature_weight,
                                             options.barycenter_weight, least);
    std::vector<double> weights = laplacian_weights(mesh, data, adjacency, kind);
    if (creases) weights = crease_weights(adjacency, *creases, std::move(weights));
    Stage stage;
    if (options.solver == SolverKind::direct) {
        check_assembly_fits(adjacency, "the direct solver (--solver direct)");
        if (creases)
            throw InputError(
                "keeping creases sharp (SmoothOptions::smooth_creases, --features auto) needs the conjugate-gradient "
                "solver");
        const GlsSystem system =
            assemble_system(mesh, adjacency, weights, data, fixed_values, feature, held, options, confidence);
        totals.assemble_seconds += seconds_since(start);
        start = std::chrono::steady_clock::now();
        std::vector<double> x;
        stage.report = solve_direct(system.matrix, system.rhs, x);
        stage.positions = std::move(fixed_values);
        for (std::uint64_t u = 0; u < system.vertex_of_unknown.size(); ++u)
            for (int c = 0; c < 3; ++c) stage.positions[3 * system.vertex_of_unknown[u] + c] = x[3 * u + c];
    } else {
        NormalOperator op(mesh, adjacency, weights, feature, options.barycenter_weight, options.feature_weight,
                          confidence);
        if (creases) op.add_crease_rows(*creases, options.creases.normal_weight, options.creases.trusted_weight);
        const std::vector<double> b = op.data_term(data);
        // IC(0) factors the scalar system; the crease rows couple the columns.
        // Chosen automatically, IC(0) gives way to Jacobi where the matrix would not fit.
        const bool asked = options.preconditioner == Preconditioner::incomplete_cholesky;
        if (asked && !creases) check_assembly_fits(adjacency, "the IC(0) preconditioner (--preconditioner ic)");
        const bool use_ic = uses_incomplete_cholesky(options) && !creases && (asked || assembly_fits(adjacency));
        std::unique_ptr<IncompleteCholesky> ic;
        std::vector<std::uint32_t> vertex_of_unknown;
        if (use_ic) {
            GlsSystem system =
                assemble_system(mesh, adjacency, weights, data, fixed_values, feature, held, options, confidence);
            ic = std::make_unique<IncompleteCholesky>(system.matrix);
            vertex_of_unknown = std::move(system.vertex_of_unknown);
        }
        totals.assemble_seconds += seconds_since(start);
        start = std::chrono::steady_clock::now();
        stage.positions = std::move(fixed_values);
        CgSettings settings;
        settings.tolerance = options.tolerance;
        settings.max_iterations = options.max_iterations;
        settings.progress = options.progress;
        stage.report = solve_cg(op, b, held, stage.positions, settings,
                                ic ? CgPreconditioner(*ic, vertex_of_unknown) : CgPreconditioner());
    }
    totals.solve_seconds += seconds_since(start);
    const bool finite =
        std::all_of(stage.positions.begin(), stage.positions.end(), [](double x) { return std::isfinite(x); });
    // Stopped by the iteration cap, the user's choice: the caller warns. Otherwise a large
    // true residual means the solver believed it converged on a system it could not solve.
    const bool capped =
        options.solver == SolverKind::conjugate_gradient && stage.report.iterations >= options.max_iterations;
    const double unsolved = std::max(unsolved_residual, 100 * options.tolerance);
    if ((!(stage.report.residual <= unsolved) && !capped) || !finite) {
        char message[256];
        std::snprintf(message, sizeof message,
                      "the GLS system was not solved: relative residual %.2e after %lld iterations (lambda %g)%s",
                      stage.report.residual, static_cast<long long>(stage.report.iterations), options.barycenter_weight,
                      finite ? "" : ", positions not finite");
        throw SolverError(message);
    }
    return stage;
}

}  // namespace

bool uses_incomplete_cholesky(const SmoothOptions& options) {
    return options.preconditioner == Preconditioner::incomplete_cholesky ||
           (options.preconditioner == Preconditioner::automatic && options.barycenter_weight < 0.02);
}

namespace {

// The surface solve: every vertex flagged in `constraints.fixed` is held (at
// `constraints.fixed_positions` if given), the rest solved.
SmoothResult solve_surface(const Mesh& mesh, const Adjacency& adjacency, const Constraints& constraints,
                           const SmoothOptions& options) {
    const std::uint64_t n = mesh.vertex_count();
    SmoothResult result;
    // Centre the data: the solution is translation-equivariant, and the relative residual then
    // measures error against the scan's size, not its distance from the origin.
    double center[3] = {0, 0, 0};
    if (n > 0)
        for (int c = 0; c < 3; ++c) {
            double lo = mesh.positions[c], hi = lo;
            for (std::uint64_t v = 0; v < n; ++v) {
                lo = std::min(lo, mesh.positions[3 * v + c]);
                hi = std::max(hi, mesh.positions[3 * v + c]);
            }
            center[c] = 0.5 * (lo + hi);
        }
    const std::vector<double>& held_at =
        constraints.fixed_positions.empty() ? mesh.positions : constraints.fixed_positions;
    std::vector<double> centred = populated<double>(3 * n), fixed_values = populated<double>(3 * n);
    std::vector<std::uint8_t> fixed(n, 0);
    for (std::uint64_t v = 0; v < n; ++v) {
        fixed[v] = !constraints.fixed.empty() && constraints.fixed[v];
        for (int c = 0; c < 3; ++c) {
            centred[3 * v + c] = mesh.positions[3 * v + c] - center[c];
            fixed_values[3 * v + c] = (fixed[v] ? held_at[3 * v + c] : mesh.positions[3 * v + c]) - center[c];
        }
        const bool isolated = adjacency.offsets[v + 1] == adjacency.offsets[v];
        result.fixed_vertices += fixed[v] || isolated;
        result.feature_vertices += !constraints.feature.empty() && constraints.feature[v] && !fixed[v] && !isolated;
    }
    Creases creases;
    if (options.smooth_creases) {
        const auto start = std::chrono::steady_clock::now();
        creases = find_creases(mesh, options.creases, options.progress);
        result.crease_sides = creases.side_count();
        result.trusted_faces = creases.trusted_count();
        result.crease_seconds = seconds_since(start);
    }
    const bool normal_rows = result.crease_sides || result.trusted_faces;
    Stage surface = solve_stage(mesh, adjacency, options.weights, centred, std::move(fixed_values), constraints.feature,
                                fixed, constraints.confidence, normal_rows ? &creases : nullptr, options, result);
    result.iterations = surface.report.iterations;
    result.residual = surface.report.residual;
    result.positions = std::move(surface.positions);
    for (std::uint64_t v = 0; v < n; ++v) {
        const bool isolated = adjacency.offsets[v + 1] == adjacency.offsets[v];
        // Held and isolated vertices keep their bits exactly (centring may change the last ulp).
        for (int c = 0; c < 3; ++c)
            result.positions[3 * v + c] = fixed[v]   ? held_at[3 * v + c]
                                          : isolated ? mesh.positions[3 * v + c]
                                                     : result.positions[3 * v + c] + center[c];
    }
    return result;
}

void validate(const Mesh& mesh, const Constraints& constraints, const SmoothOptions& options) {
    const std::uint64_t n = mesh.vertex_count();
    if (!(options.barycenter_weight >= 0) || !std::isfinite(options.barycenter_weight))
        throw InputError("lambda (barycenter weight) must be a finite number >= 0");
    if (!(options.feature_weight >= 0) || !std::isfinite(options.feature_weight))
        throw InputError("omega (feature weight) must be a finite number >= 0");
    if (!constraints.feature.empty() && constraints.feature.size() != n)
        throw InputError("feature mask size != vertex count");
    if (!constraints.fixed.empty() && constraints.fixed.size() != n)
        throw InputError("fixed mask size != vertex count");
    if (!constraints.fixed_positions.empty() && constraints.fixed_positions.size() != 3 * n)
        throw InputError("fixed positions size != 3 * vertex count");
    if (!constraints.confidence.empty() && constraints.confidence.size() != n)
        throw InputError("confidence size != vertex count");
    const CreaseOptions& c = options.creases;
    if (options.smooth_creases &&
        !(c.normal_sigma > 0 && c.filter_iterations >= 0 && c.guided_iterations >= 0 && c.flank_rings >= 0 &&
          c.min_sides >= 1 && c.normal_weight >= 0 && std::isfinite(c.normal_weight) &&
          std::isfinite(c.angle_degrees) && std::isfinite(c.flank_angle_degrees) && std::isfinite(c.flat_degrees) &&
          c.flat_share >= 0 && c.flat_share <= 1 && c.strong_share >= 0 && c.strong_share <= 1 && c.trust_rings >= 0 &&
          std::isfinite(c.trust_degrees) && c.trusted_weight >= 0 && std::isfinite(c.trusted_weight)))
        throw InputError(
            "crease options out of range: normal_sigma > 0, filter_iterations, guided_iterations and flank_rings >= 0, "
            "min_sides >= 1, normal_weight and trusted_weight >= 0, trust_rings >= 0, shares in [0, 1], finite angles");
    for (std::uint64_t v = 0; v < constraints.confidence.size(); ++v)
        if (!(constraints.confidence[v] >= 0) || !std::isfinite(constraints.confidence[v]))
            throw InputError("confidence of vertex " + std::to_string(v) + " is not a finite number >= 0");
}

}  // namespace

BoundaryCurves smooth_curves(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options) {
    validate(curves, constraints, options);
    const std::uint64_t n = curves.vertex_count();
    BoundaryCurves result;
    result.boundary.assign(n, 0);
    if (curves.face_count() == 0) return result;
    // Solved over the curves' own vertices, renumbered in order: a scan's boundary is a small
    // share of its vertices, and the solve's vectors and passes then cover that share only.
    constexpr std::uint32_t off_curves = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> compact_of(n, off_curves), vertex_of;
    // Marked with 0, then numbered in vertex order (ascending, so a number once given, the
    // first one 0 included, is never read as a mark again).
    for (const std::uint32_t v : curves.face_indices) compact_of[v] = 0;
    for (std::uint64_t v = 0; v < n; ++v)
        if (compact_of[v] == 0) {
            compact_of[v] = static_cast<std::uint32_t>(vertex_of.size());
            vertex_of.push_back(static_cast<std::uint32_t>(v));
        }
    const std::uint64_t m = vertex_of.size();
    Mesh compact;
    compact.face_offsets = curves.face_offsets;
    compact.face_indices.reserve(curves.face_indices.size());
    for (const std::uint32_t v : curves.face_indices) compact.face_indices.push_back(compact_of[v]);
    Constraints curve_constraints;
    curve_constraints.fixed.assign(m, 0);
    auto take = [&](const auto& all, auto& part, std::uint64_t width) {
        if (all.empty()) return;
        part.resize(width * m);
        for (std::uint64_t u = 0; u < m; ++u)
            for (std::uint64_t c = 0; c < width; ++c) part[width * u + c] = all[width * vertex_of[u] + c];
    };
    take(curves.positions, compact.positions, 3);
    take(constraints.feature, curve_constraints.feature, 1);
    take(constraints.fixed, curve_constraints.fixed, 1);
    take(constraints.fixed_positions, curve_constraints.fixed_positions, 3);
    take(constraints.confidence, curve_constraints.confidence, 1);
    const Adjacency curve_adjacency = build_adjacency(compact);
    // Curve ends and junctions (curve degree != 2) are held where they are.
    for (std::uint64_t u = 0; u < m; ++u) {
        const std::uint64_t degree = curve_adjacency.offsets[u + 1] - curve_adjacency.offsets[u];
        if (degree != 0 && degree != 2) curve_constraints.fixed[u] = 1;
        result.boundary[vertex_of[u]] = degree != 0;
        result.vertices += degree != 0;
    }
    SmoothOptions curve_options = options;
    curve_options.weights = LaplacianWeights::uniform;
    curve_options.smooth_boundaries = false;
    curve_options.smooth_creases = false;
    const SmoothResult curve = solve_surface(compact, curve_adjacency, curve_constraints, curve_options);
    // Off the curves, a vertex is where the solve would hold it: fixed, at its fixed position.
    result.positions = curves.positions;
    if (!constraints.fixed.empty() && !constraints.fixed_positions.empty())
        for (std::uint64_t v = 0; v < n; ++v)
            if (compact_of[v] == off_curves && constraints.fixed[v])
                for (int c = 0; c < 3; ++c) result.positions[3 * v + c] = constraints.fixed_positions[3 * v + c];
    for (std::uint64_t u = 0; u < m; ++u)
        for (int c = 0; c < 3; ++c) result.positions[3 * vertex_of[u] + c] = curve.positions[3 * u + c];
    result.iterations = curve.iterations;
    result.lambda = options.barycenter_weight;
    // Curves are the connected components of the boundary graph.
    const std::vector<std::uint64_t> component = detail::component_roots(curve_adjacency);
    for (std::uint64_t u = 0; u < m; ++u) result.curves += result.boundary[vertex_of[u]] && component[u] == u;
    return result;
}

BoundaryCurves smooth_held_curves(const Mesh& mesh, const Adjacency& adjacency, const Constraints& constraints,
                                  const SmoothOptions& options) {
    validate(mesh, constraints, options);
    FanRims rims;
    if (options.smooth_fan_rims) rims = fan_rims(mesh);
    // Only a fan's rims: thin faces counted where a fan's apex was found.
    const bool held = !rims.sides.empty() && holds_fan_rims(options, thin_faces(mesh), mesh.face_count());
    const auto& edge_faces = adjacency.edge_faces;
    const bool open =
        options.smooth_boundaries && std::find(edge_faces.begin(), edge_faces.end(), 1u) != edge_faces.end();
    // Nothing to hold (a closed scan): no copy of the positions for curves.
    if (!open && !held) {
        BoundaryCurves none;
        none.boundary.assign(mesh.vertex_count(), 0);
        return none;
    }
    Mesh curves;
    if (open) {
        curves = boundary_curves(mesh, adjacency);
    } else {
        curves.positions = mesh.positions;
        curves.face_offsets.push_back(0);
    }
    std::vector<std::uint8_t> on_boundary(mesh.vertex_count(), 0);
    for (const std::uint32_t v : curves.face_indices) on_boundary[v] = 1;
    if (held) {
        std::vector<std::pair<std::uint32_t, std::uint32_t>> sides;
        for (std::uint64_t k = 0; k < curves.face_count(); ++k)
            sides.emplace_back(curves.face_indices[2 * k], curves.face_indices[2 * k + 1]);
        sides.insert(sides.end(), rims.sides.begin(), rims.sides.end());
        std::sort(sides.begin(), sides.end());
        sides.erase(std::unique(sides.begin(), sides.end()), sides.end());
        curves.face_indices.clear();
        curves.face_offsets.assign(1, 0);
        for (const auto& [a, b] : sides) {
            curves.face_indices.insert(curves.face_indices.end(), {a, b});
            curves.face_offsets.push_back(curves.face_indices.size());
        }
    }
    BoundaryCurves result = held ? smooth_rim_curves(curves, constraints, options, {}, rims.corners)
                                 : smooth_curves(curves, constraints, options);
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v)
        result.rim_vertices += result.boundary[v] && !on_boundary[v];
    return result;
}

BoundaryCurves smooth_rim_curves(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                                 const std::vector<std::uint32_t>& ids, const std::vector<std::uint32_t>& corners) {
    const std::vector<double> floors = detail::free_loop_floors(curves, constraints, options.feature_weight);
    SmoothOptions chosen = options;
    chosen.barycenter_weight = detail::choose_curve_weight(curves, constraints, options, ids, floors);
    chosen.solver = SolverKind::direct;
    BoundaryCurves result =
        smooth_curves(curves, detail::with_loop_floors(constraints, floors, chosen.barycenter_weight), chosen);
    if (options.progress) options.progress(rims_stage, 1.0);
    // Off the curves, a corner kept its position; it is held there.
    for (const std::uint32_t v : corners)
        if (!result.boundary[v]) {
            result.boundary[v] = 1;
            ++result.vertices;
        }
    return result;
}

SmoothResult smooth(const Mesh& mesh, const Constraints& constraints, const SmoothOptions& options) {
    validate(mesh, constraints, options);
    const Adjacency adjacency = build_adjacency(mesh);
    if (!options.smooth_boundaries && !options.smooth_fan_rims)
        return solve_surface(mesh, adjacency, constraints, options);
    const auto start = std::chrono::steady_clock::now();
    BoundaryCurves boundary = smooth_held_curves(mesh, adjacency, constraints, options);
    const double boundary_seconds = seconds_since(start);
    if (boundary.vertices == 0) {
        SmoothResult result = solve_surface(mesh, adjacency, constraints, options);
        result.boundary_seconds = boundary_seconds;
        return result;
    }
    Constraints surface = constraints;
    if (surface.fixed.empty()) surface.fixed.assign(mesh.vertex_count(), 0);
    for (std::uint64_t v = 0; v < mesh.vertex_count(); ++v) surface.fixed[v] |= boundary.boundary[v];
    surface.fixed_positions = std::move(boundary.positions);
    SmoothResult result = solve_surface(mesh, adjacency, surface, options);
    result.boundary_vertices = boundary.vertices - boundary.rim_vertices;
    result.rim_vertices = boundary.rim_vertices;
    if (boundary.rim_vertices > 0) result.rim_lambda = boundary.lambda;
    result.boundary_curves = boundary.curves;
    result.boundary_seconds = boundary_seconds;
    result.fixed_vertices -= boundary.vertices;
    return result;
}

}  // namespace gls
