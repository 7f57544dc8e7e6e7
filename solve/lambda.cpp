// Choosing lambda from the scan: Stein's unbiased risk estimate (Stein 1981) of GLS's
// mean squared error along the normals, given the noise estimate, with the hat matrix's trace
// from Hutchinson's random-sign estimator (Hutchinson 1989). GLS without features is a linear
// smoother x^ = H v (H = lambda^2 M^-1 Z^T Z on each coordinate), so for noise of variance
// sigma^2 along the normals
//   E sum_i (n_i . (x^_i - x_i))^2 = E sum_i (n_i . (x^_i - v_i))^2 - N sigma^2 + 2 sigma^2 tr H,
// the same for noise in random directions (only its normal part enters). Open boundaries are
// smoothed as curves and held, as smooth() does, so their vertices count too. The sums run
// over the whole mesh: on balls cut out of it the estimate missed GLS's shrinkage of curved
// closed shapes (a global mode), by 15-25% of the risk at small lambda.
// The held curves of a CAD fan: generalized cross-validation (Craven & Wahba 1979), which needs
// no noise estimate.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/geometry.h"
#include "gls.h"
#include "internal.h"

namespace gls {
namespace {

// +-1 from the vertex and coordinate alone (a SplitMix64 hash), whatever the thread count.
double random_sign(std::uint64_t vertex, int coordinate) {
    std::uint64_t z = 3 * vertex + static_cast<std::uint64_t>(coordinate) + 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return (z ^ (z >> 31)) & 1 ? 1.0 : -1.0;
}

// The risk of plain GLS at one lambda after another, each solve starting from the last one's
// solutions, which lie close.
class Risk {
public:
    Risk(const Mesh& mesh, LaplacianWeights weights, std::uint64_t thin, const NoiseEstimate& noise,
         const LambdaOptions& options)
        : mesh_(mesh),
          adjacency_(build_adjacency(mesh)),
          weights_(
              laplacian_weights(mesh, mesh.positions, adjacency_, resolve_weights(weights, thin, mesh.face_count()))),
          // As smooth() does it: open boundaries smoothed as curves (linear too), then held.
          curves_(options.smooth_boundaries ? boundary_curves(mesh, adjacency_) : Mesh()),
          n_(mesh.vertex_count()),
          probe_(3 * n_),
          d_(3 * n_, 0.0),
          y_(3 * n_, 0.0),
          sigma2_(noise.sigma * noise.sigma),
          h2_(noise.h > 0 ? noise.h * noise.h : 1.0) {
        for (std::uint64_t v = 0; v < n_; ++v) {
            for (int c = 0; c < 3; ++c) probe_[3 * v + c] = random_sign(v, c);
            counted_ += adjacency_.offsets[v + 1] > adjacency_.offsets[v];
        }
        settings_.tolerance = options.tolerance;
    }

    std::uint64_t counted() const { return counted_; }

    // The estimated mean squared error along the normals at `lambda`, in h^2.
    double at(double lambda) {
        const NormalOperator op(mesh_, adjacency_, weights_, {}, lambda, 0.0);
        const std::vector<std::uint8_t> held = hold_rims(lambda);
        // The displacement d = x^ - v solves M d = b - M v, a right-hand side of the noise's
        // size, so the relative tolerance is one of the noise wherever the mesh lies.
        std::vector<double> b = op.data_term(mesh_.positions), mv;
        op.apply(mesh_.positions, mv);
        for (std::uint64_t i = 0; i < 3 * n_; ++i) b[i] -= mv[i];
        for (const SolveReport& solve :
             {solve_cg(op, b, held, d_, settings_), solve_cg(op, op.data_term(probe_), held, y_, settings_)})
            if (!(solve.residual <= 100 * settings_.tolerance))
                throw SolverError("choosing lambda: the system at lambda " + std::to_string(lambda) +
                                  " was not solved (relative residual " + std::to_string(solve.residual) + ")");
        std::vector<double> x(3 * n_);
        for (std::uint64_t i = 0; i < 3 * n_; ++i) x[i] = mesh_.positions[i] + d_[i];
        const std::vector<double> normals = vertex_normals(mesh_, x);
        double fit = 0, trace = 0;
        for (std::uint64_t v = 0; v < n_; ++v) {
            if (adjacency_.offsets[v + 1] == adjacency_.offsets[v]) continue;
            double along = 0;
            for (int c = 0; c < 3; ++c) {
                along += normals[3 * v + c] * d_[3 * v + c];
                trace += probe_[3 * v + c] * y_[3 * v + c] / 3.0;
            }
            fit += along * along;
        }
        const double count = static_cast<double>(std::max<std::uint64_t>(counted_, 1));
        return (fit - count * sigma2_ + 2 * sigma2_ * trace) / count / h2_;
    }

private:
    // The boundary vertices (none without curves), with d and y set there to the curves'
    // smoothing of the data and of the probe at `lambda`.
    std::vector<std::uint8_t> hold_rims(double lambda) {
        if (curves_.face_count() == 0) return {};
        SmoothOptions curve_options;
        curve_options.barycenter_weight = lambda;
        curves_.positions = mesh_.positions;
        const BoundaryCurves data = smooth_curves(curves_, {}, curve_options);
        curves_.positions = probe_;
        const BoundaryCurves probe = smooth_curves(curves_, {}, curve_options);
        for (std::uint64_t i = 0; i < 3 * n_; ++i)
            if (data.boundary[i / 3]) {
                d_[i] = data.positions[i] - mesh_.positions[i];
                y_[i] = probe.positions[i];
            }
        return data.boundary;
    }

    const Mesh& mesh_;
    const Adjacency adjacency_;
    const std::vector<double> weights_;
    Mesh curves_;
    std::uint64_t n_, counted_ = 0;
    std::vector<double> probe_, d_, y_;  // +-1 signs u; x^ - v; H u
    double sigma2_, h2_;
    CgSettings settings_;
};

// The grid's best candidate `best` (geometric `candidates`, `scores` at them), refined by the
// parabola through it and its neighbours in log lambda.
double refined_minimum(const std::vector<double>& candidates, const std::vector<double>& scores, std::size_t best) {
    if (best == 0 || best + 1 >= candidates.size()) return candidates[best];
    const double r0 = scores[best - 1], r1 = scores[best], r2 = scores[best + 1];
    const double curvature = r0 - 2 * r1 + r2;
    if (!(curvature > 0)) return candidates[best];
    // On an even grid in log lambda the vertex lies (r0 - r2) / (2 curvature) steps from the middle.
    const double step = std::log(candidates[best + 1] / candidates[best]);
    const double offset = std::clamp((r0 - r2) / (2 * curvature), -1.0, 1.0);
    return candidates[best] * std::exp(offset * step);
}

}  // namespace

std::vector<double> detail::free_loop_floors(const Mesh& curves, const Constraints& constraints, double omega) {
    const Adjacency adjacency = build_adjacency(curves);
    const std::uint64_t n = curves.vertex_count();
    const std::vector<std::uint64_t> component = component_roots(adjacency);
    // Per component (at its root): its vertex count and whether it is a loop with nothing held.
    std::vector<std::uint64_t> size(n, 0);
    std::vector<std::uint8_t> free_loop(n, 1);
    for (std::uint64_t v = 0; v < n; ++v) {
        const std::uint64_t degree = adjacency.offsets[v + 1] - adjacency.offsets[v];
        const bool held = (!constraints.fixed.empty() && constraints.fixed[v]) ||
                          (!constraints.feature.empty() && constraints.feature[v] && omega > 0);
        ++size[component[v]];
        if (degree != 2 || held) free_loop[component[v]] = 0;
    }
    std::vector<double> floors(n, 0.0);
    for (std::uint64_t v = 0; v < n; ++v)
        if (free_loop[component[v]])
            floors[v] = 10 * (1 - std::cos(2 * M_PI / static_cast<double>(size[component[v]])));
    return floors;
}

Constraints detail::with_loop_floors(Constraints constraints, const std::vector<double>& floors, double lambda) {
    // Below min_curve_weight the solve refuses loops with nothing held, weighted or not.
    if (!(lambda >= min_curve_weight)) return constraints;
    const auto n = static_cast<std::uint64_t>(floors.size());
    for (std::uint64_t v = 0; v < n; ++v)
        if (floors[v] > lambda) {
            if (constraints.confidence.empty()) constraints.confidence.assign(n, 1.0);
            // At least the floor's weight, whatever confidence the scan gave the vertex.
            constraints.confidence[v] =
                std::max(constraints.confidence[v], (floors[v] / lambda) * (floors[v] / lambda));
        }
    return constraints;
}

std::vector<double> LambdaOptions::grid() const {
    std::vector<double> lambdas;
    for (int k = 0; k < candidates; ++k)
        lambdas.push_back(candidates == 1 ? smallest : smallest * std::pow(largest / smallest, k / (candidates - 1.0)));
    return lambdas;
}

LambdaChoice choose_barycenter_weight(const Mesh& mesh, const NoiseEstimate& noise, LaplacianWeights weights,
                                      const LambdaOptions& options) {
    if (!(options.smallest > 0) || !(options.largest >= options.smallest) || options.candidates < 1)
        throw InputError("choosing lambda: the grid needs 0 < smallest <= largest and a candidate");
    LambdaChoice choice;
    choice.candidates = options.grid();
    const auto fallback = [&choice] {
        choice.lambda = SmoothOptions().barycenter_weight;
        choice.risk_h2.clear();
        return choice;
    };
    const std::uint64_t thin = thin_faces(mesh);
    // On a CAD fan the noise estimate means nothing (long thin faces are not noise).
    if (mesh.face_count() == 0 || irregular_triangulation(thin, mesh.face_count())) return fallback();
    Risk risk(mesh, weights, thin, noise, options);
    choice.sample_vertices = risk.counted();
    choice.risk_h2.assign(choice.candidates.size(), std::numeric_limits<double>::quiet_NaN());
    // From the largest lambda (the fewest iterations) down; the risk is taken to have one
    // minimum, so the search stops once it rises again.
    std::size_t best = choice.candidates.size() - 1;
    for (std::size_t k = choice.candidates.size(); k-- > 0;) {
        choice.risk_h2[k] = risk.at(choice.candidates[k]);
        if (!std::isfinite(choice.risk_h2[k])) return fallback();
        if (choice.risk_h2[k] < choice.risk_h2[best]) best = k;
        if (options.progress)
            options.progress("choosing lambda", static_cast<double>(choice.candidates.size() - k) /
                                                    static_cast<double>(choice.candidates.size()));
        if (k < best) break;
    }
    if (options.progress) options.progress("choosing lambda", 1.0);
    choice.lambda = refined_minimum(choice.candidates, choice.risk_h2, best);
    return choice;
}

double choose_curve_weight(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                           const std::vector<std::uint32_t>& ids) {
    return detail::choose_curve_weight(curves, constraints, options, ids,
                                       detail::free_loop_floors(curves, constraints, options.feature_weight));
}

double detail::choose_curve_weight(const Mesh& curves, const Constraints& constraints, const SmoothOptions& options,
                                   const std::vector<std::uint32_t>& ids, const std::vector<double>& floors) {
    const std::uint64_t n = curves.vertex_count();
    if (!ids.empty() && ids.size() != n) throw InputError("choosing the curves' lambda: ids size != vertex count");
    // The unknowns of the fit: on a curve, not fixed.
    std::vector<std::uint8_t> free(n, 0);
    for (const std::uint32_t v : curves.face_indices) free[v] = constraints.fixed.empty() || !constraints.fixed[v];
    const auto count = static_cast<double>(3 * std::count(free.begin(), free.end(), 1));
    // The grid starts at min_curve_weight, or, where every curve is a loop with nothing held,
    // at the least of their floors (below it the choice would change nothing).
    double smallest = std::numeric_limits<double>::infinity();
    for (std::uint64_t v = 0; v < n; ++v)
        if (free[v]) smallest = std::min(smallest, std::max(min_curve_weight, floors[v]));
    const double largest = options.barycenter_weight;
    if (count == 0 || !(largest > smallest)) return largest;
    // Candidates at most a factor 2.2 apart (12 from 1e-5 to 0.05).
    const int candidates = 1 + static_cast<int>(std::ceil(std::log(largest / smallest) / std::log(2.2)));
    // Hutchinson's probe over the unknowns; held vertices keep their 0 (H_ii = 1 there, left out).
    Mesh probe = curves;
    for (std::uint64_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c)
            probe.positions[3 * v + c] = free[v] ? random_sign(ids.empty() ? v : ids[v], c) : 0.0;
    SmoothOptions direct = options;
    direct.solver = SolverKind::direct;  // small systems, at lambdas where CG would crawl
    std::vector<double> lambdas, scores;
    for (int k = 0; k < candidates; ++k) {
        direct.barycenter_weight = smallest * std::pow(largest / smallest, k / (candidates - 1.0));
        const Constraints held = detail::with_loop_floors(constraints, floors, direct.barycenter_weight);
        Constraints probe_held = held;
        probe_held.fixed_positions.clear();
        const std::vector<double> fit = smooth_curves(curves, held, direct).positions;
        const std::vector<double> traced = smooth_curves(probe, probe_held, direct).positions;
        double residual = 0, trace = 0;
        for (std::uint64_t i = 0; i < 3 * n; ++i)
            if (free[i / 3]) {
                residual += (fit[i] - curves.positions[i]) * (fit[i] - curves.positions[i]);
                trace += probe.positions[i] * traced[i];
            }
        lambdas.push_back(direct.barycenter_weight);
        scores.push_back(count * residual / ((count - trace) * (count - trace)));
        // smooth_rim_curves()'s solve at the choice is the last share.
        if (options.progress) options.progress(rims_stage, (k + 1.0) / (candidates + 1));
    }
    const auto best = static_cast<std::size_t>(std::min_element(scores.begin(), scores.end()) - scores.begin());
    return refined_minimum(lambdas, scores, best);
}

double barycenter_weight_for_noise(double noise_h, std::uint64_t thin_faces, std::uint64_t faces) {
    const double paper = SmoothOptions{}.barycenter_weight;
    if (irregular_triangulation(thin_faces, faces)) return paper;
    if (!(noise_h > 0)) return 1.0;  // no noise seen: the least smoothing
    return std::clamp(noise_lambda_scale / noise_h, paper, 1.0);
}

}  // namespace gls
