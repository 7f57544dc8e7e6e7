// Assembly of the GLS normal equations (Ji, Liu, Wang 2005, eq. for A^T A X' = A^T b).
// M = L^T L + omega^2 C^T C + lambda^2 Z^T Z is built row by row: row a of L^T L is
// sum_{i in {a} u N(a)} L_ia * (row i of L), accumulated in a dense scratch row, and each face
// containing a adds lambda^2 to all of its corners. No triplets, no A^T A product.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include <omp.h>
#include <utility>

#include "../core/pages.h"
#include "gls.h"
#include "internal.h"

namespace gls {
namespace {

// Calls side(a, b) for every side of every face; a 2-corner face is one side.
template <typename Side>
void for_each_side(const Mesh& mesh, Side side) {
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        const std::uint64_t k = end - begin;
        const std::uint64_t sides = k == 2 ? 1 : k;
        for (std::uint64_t c = 0; c < sides; ++c) {
            const std::uint32_t a = mesh.face_indices[begin + c];
            const std::uint32_t b = mesh.face_indices[begin + (c + 1 < k ? c + 1 : 0)];
            if (a != b) side(a, b);
        }
    }
}

// Position of column `column` in row `row`, or -1.
std::int64_t find_entry(const SparseMatrix& m, std::uint64_t row, std::int32_t column) {
    const auto first = m.columns.begin() + static_cast<std::int64_t>(m.row_offsets[row]);
    const auto last = m.columns.begin() + static_cast<std::int64_t>(m.row_offsets[row + 1]);
    const auto it = std::lower_bound(first, last, column);
    return it != last && *it == column ? it - m.columns.begin() : -1;
}

double distance(const double* a, const double* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

namespace {

// Union-find root with path halving.
std::uint64_t root(std::vector<std::uint64_t>& parent, std::uint64_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
}

std::string describe_small(double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", value);
    return text;
}

}  // namespace

std::vector<std::uint64_t> detail::component_roots(const Adjacency& adjacency) {
    const std::uint64_t n = adjacency.offsets.size() - 1;
    std::vector<std::uint64_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0);
    for (std::uint64_t v = 0; v < n; ++v)
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e) {
            const std::uint64_t a = root(parent, v), b = root(parent, adjacency.neighbours[e]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    for (std::uint64_t v = 0; v < n; ++v) parent[v] = root(parent, v);
    return parent;
}

void detail::check_components_constrained(const Mesh& mesh, const Adjacency& adjacency,
                                          const std::vector<std::uint8_t>& feature,
                                          const std::vector<std::uint8_t>& fixed, double omega, double lambda,
                                          double least) {
    const std::uint64_t n = mesh.vertex_count();
    const std::vector<std::uint64_t> component = component_roots(adjacency);
    std::vector<std::uint8_t> anchored(n, 0);
    for (std::uint64_t v = 0; v < n; ++v)
        if ((!fixed.empty() && fixed[v]) || (!feature.empty() && feature[v] && omega > 0)) anchored[component[v]] = 1;
    for (std::uint64_t v = 0; v < n; ++v) {
        const bool free = (fixed.empty() || !fixed[v]) && adjacency.offsets[v + 1] > adjacency.offsets[v];
        if (free && !anchored[component[v]])
            throw SolverError("lambda (barycenter weight) is " +
                              (lambda == 0 ? std::string("0") : describe_small(lambda)) +
                              " and the connected component containing vertex " + std::to_string(v) +
                              " has no feature or fixed vertex: its system is singular (it would collapse to a point); "
                              "use lambda >= " +
                              describe_small(least) + " or give feature vertices");
    }
}

Adjacency build_adjacency(const Mesh& mesh) {
    const std::uint64_t n = mesh.vertex_count();
    Adjacency adjacency;
    std::vector<std::uint64_t>& offsets = adjacency.offsets;
    resize_populated(offsets, n + 1);
    for_each_side(mesh, [&](std::uint32_t a, std::uint32_t b) {
        ++offsets[a + 1];
        ++offsets[b + 1];
    });
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    std::vector<std::uint32_t>& neighbours = adjacency.neighbours;
    resize_populated(neighbours, offsets[n]);
    {
        std::vector<std::uint64_t> cursor(offsets.begin(), offsets.end() - 1);
        for_each_side(mesh, [&](std::uint32_t a, std::uint32_t b) {
            neighbours[cursor[a]++] = b;
            neighbours[cursor[b]++] = a;
        });
    }
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t v = 0; v < static_cast<std::int64_t>(n); ++v)
        std::sort(neighbours.begin() + static_cast<std::int64_t>(offsets[v]),
                  neighbours.begin() + static_cast<std::int64_t>(offsets[v + 1]));
    // Each side put its far end in its near end's row once, so a neighbour's repeats in the
    // sorted row count the sides along that edge. Compacted in place: each row's distinct
    // neighbours move left to their final place. Reserved, not sized: only what is written is
    // touched.
    adjacency.edge_faces.reserve(neighbours.size());
    std::uint64_t out = 0;
    for (std::uint64_t v = 0; v < n; ++v) {
        const std::uint64_t from = offsets[v], to = offsets[v + 1];
        offsets[v] = out;
        for (std::uint64_t e = from; e < to; ++e) {
            if (e > from && neighbours[e] == neighbours[out - 1]) {
                std::uint8_t& count = adjacency.edge_faces.back();
                count += count < Adjacency::edge_faces_limit;
                continue;
            }
            neighbours[out++] = neighbours[e];
            adjacency.edge_faces.push_back(1);
        }
    }
    offsets[n] = out;
    neighbours.resize(out);
    return adjacency;
}

std::uint64_t Adjacency::entry(std::uint32_t a, std::uint32_t b) const {
    const auto first = neighbours.begin() + static_cast<std::int64_t>(offsets[a]);
    const auto last = neighbours.begin() + static_cast<std::int64_t>(offsets[a + 1]);
    return static_cast<std::uint64_t>(std::lower_bound(first, last, b) - neighbours.begin());
}

LaplacianWeights resolve_weights(LaplacianWeights requested, std::uint64_t thin_faces, std::uint64_t faces) {
    if (requested != LaplacianWeights::automatic) return requested;
    return irregular_triangulation(thin_faces, faces) ? LaplacianWeights::smoothed_cotangent
                                                      : LaplacianWeights::uniform;
}

namespace {

constexpr std::pair<LaplacianWeights, const char*> weight_names[] = {
    {LaplacianWeights::uniform, "uniform"},  {LaplacianWeights::cotangent, "cotangent"},
    {LaplacianWeights::edge_length, "edge"}, {LaplacianWeights::smoothed_cotangent, "smoothed-cotangent"},
    {LaplacianWeights::automatic, "auto"},
};

// `steps` explicit steps x_i <- (x_i + sum_j w_ij x_j) / 2 with the fixed weights `w`.
std::vector<double> presmoothed(const Adjacency& adjacency, const std::vector<double>& w, std::vector<double> x,
                                int steps) {
    const std::int64_t n = static_cast<std::int64_t>(adjacency.offsets.size() - 1);
    std::vector<double> next(x.size());
    for (int step = 0; step < steps; ++step) {
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t v = 0; v < n; ++v) {
            const std::uint64_t begin = adjacency.offsets[v], end = adjacency.offsets[v + 1];
            double sum[3] = {0, 0, 0};
            for (std::uint64_t e = begin; e < end; ++e)
                for (int c = 0; c < 3; ++c) sum[c] += w[e] * x[3 * std::size_t{adjacency.neighbours[e]} + c];
            for (int c = 0; c < 3; ++c) next[3 * v + c] = begin == end ? x[3 * v + c] : 0.5 * (x[3 * v + c] + sum[c]);
        }
        x.swap(next);
    }
    return x;
}

}  // namespace

const char* weights_name(LaplacianWeights kind) { return detail::name_in(weight_names, kind); }

LaplacianWeights weights_from_name(const std::string& name) { return detail::value_in(weight_names, name, "weights"); }

namespace {

constexpr std::pair<Preconditioner, const char*> preconditioner_names[] = {
    {Preconditioner::automatic, "auto"},
    {Preconditioner::jacobi, "jacobi"},
    {Preconditioner::incomplete_cholesky, "ic"},
};

}  // namespace

const char* preconditioner_name(Preconditioner kind) { return detail::name_in(preconditioner_names, kind); }

Preconditioner preconditioner_from_name(const std::string& name) {
    return detail::value_in(preconditioner_names, name, "preconditioner");
}

std::vector<double> laplacian_weights(const Mesh& mesh, const std::vector<double>& positions,
                                      const Adjacency& adjacency, LaplacianWeights kind) {
    kind = resolve_weights(kind, kind == LaplacianWeights::automatic ? thin_faces(mesh) : 0, mesh.face_count());
    if (kind == LaplacianWeights::uniform) return {};
    if (kind == LaplacianWeights::smoothed_cotangent) {
        const std::vector<double> first = laplacian_weights(mesh, positions, adjacency, LaplacianWeights::cotangent);
        return laplacian_weights(mesh, presmoothed(adjacency, first, positions, presmoothing_steps), adjacency,
                                 LaplacianWeights::cotangent);
    }
    const std::uint64_t n = mesh.vertex_count();
    std::vector<double> w(adjacency.neighbours.size(), 0.0);
    const double* x = positions.data();
    if (kind == LaplacianWeights::edge_length) {
        for (std::uint64_t v = 0; v < n; ++v)
            for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
                w[e] = 1.0 /
                       std::max(distance(x + 3 * std::size_t{v}, x + 3 * std::size_t{adjacency.neighbours[e]}), 1e-300);
    } else {
        // Polygons are fanned from their first corner for the angles.
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
            const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
            for (std::uint64_t c = begin + 1; c + 1 < end; ++c) {
                const std::uint32_t t[3] = {mesh.face_indices[begin], mesh.face_indices[c], mesh.face_indices[c + 1]};
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t o = t[k], a = t[(k + 1) % 3], b = t[(k + 2) % 3];
                    if (a == b || a == o || b == o) continue;
                    double u[3], v[3];
                    for (int d = 0; d < 3; ++d) {
                        u[d] = x[3 * a + d] - x[3 * o + d];
                        v[d] = x[3 * b + d] - x[3 * o + d];
                    }
                    const double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                    const double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
                                 cz = u[0] * v[1] - u[1] * v[0];
                    const double cross = std::sqrt(cx * cx + cy * cy + cz * cz);
                    if (cross <= 0) continue;
                    const double cot = dot / cross;
                    w[adjacency.entry(a, b)] += cot;
                    w[adjacency.entry(b, a)] += cot;
                }
            }
        }
        for (double& value : w) value = std::max(value, 0.0);
    }
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t v = 0; v < static_cast<std::int64_t>(n); ++v) {
        const std::uint64_t begin = adjacency.offsets[v], end = adjacency.offsets[v + 1];
        double sum = 0;
        for (std::uint64_t e = begin; e < end; ++e) sum += w[e];
        for (std::uint64_t e = begin; e < end; ++e)
            w[e] = sum > 0 ? w[e] / sum : 1.0 / static_cast<double>(end - begin);
    }
    return w;
}

SparseMatrix laplacian(const Adjacency& adjacency, const std::vector<double>& weights) {
    const std::uint64_t n = adjacency.offsets.size() - 1;
    SparseMatrix l;
    l.rows = n;
    l.row_offsets.resize(n + 1);
    // Every row has its diagonal (zero for an isolated vertex).
    for (std::uint64_t v = 0; v <= n; ++v) l.row_offsets[v] = adjacency.offsets[v] + v;
    l.columns.resize(l.row_offsets[n]);
    l.values.resize(l.row_offsets[n]);
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t v = 0; v < static_cast<std::int64_t>(n); ++v) {
        const std::uint64_t begin = adjacency.offsets[v], end = adjacency.offsets[v + 1];
        std::uint64_t out = l.row_offsets[v];
        bool diagonal_done = false;
        auto put_diagonal = [&] {
            l.columns[out] = static_cast<std::int32_t>(v);
            l.values[out++] = end > begin ? 1.0 : 0.0;
            diagonal_done = true;
        };
        for (std::uint64_t e = begin; e < end; ++e) {
            if (!diagonal_done && adjacency.neighbours[e] > static_cast<std::uint32_t>(v)) put_diagonal();
            l.columns[out] = static_cast<std::int32_t>(adjacency.neighbours[e]);
            l.values[out++] = -(weights.empty() ? 1.0 / static_cast<double>(end - begin) : weights[e]);
        }
        if (!diagonal_done) put_diagonal();
    }
    return l;
}

std::vector<double> face_confidence(const Mesh& mesh, const std::vector<double>& confidence) {
    std::vector<double> weights;
    if (confidence.empty()) return weights;
    weights.resize(mesh.face_count());
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        double sum = 0;
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            sum += confidence[mesh.face_indices[c]];
        const std::uint64_t corners = mesh.face_offsets[f + 1] - mesh.face_offsets[f];
        weights[f] = corners ? sum / static_cast<double>(corners) : 0.0;
    }
    return weights;
}

GlsSystem assemble_system(const Mesh& mesh, const Adjacency& adjacency, const std::vector<double>& weights,
                          const std::vector<double>& data, const std::vector<double>& fixed_values,
                          const std::vector<std::uint8_t>& feature, const std::vector<std::uint8_t>& fixed,
                          const SmoothOptions& options, const std::vector<double>& confidence) {
    const std::uint64_t n = mesh.vertex_count();
    if (n >= static_cast<std::uint64_t>(INT32_MAX)) throw InputError("mesh too large for one system (2^31 vertices)");
    const double lambda2 = options.barycenter_weight * options.barycenter_weight;
    const double omega2 = options.feature_weight * options.feature_weight;

    const SparseMatrix l = laplacian(adjacency, weights);
    GlsSystem system;
    system.unknown_of_vertex.assign(n, -1);
    for (std::uint64_t v = 0; v < n; ++v)
        if (fixed.empty() || !fixed[v]) {
            system.unknown_of_vertex[v] = static_cast<std::int64_t>(system.vertex_of_unknown.size());
            system.vertex_of_unknown.push_back(static_cast<std::uint32_t>(v));
        }
    const std::uint64_t unknowns = system.vertex_of_unknown.size();

    const std::vector<double> face_weight = face_confidence(mesh, confidence);
    const VertexFaces incidence = vertex_faces(mesh);
    const std::vector<std::uint64_t>& face_offsets_of_vertex = incidence.offsets;
    const std::vector<std::uint32_t>& faces_of_vertex = incidence.faces;
    std::vector<double> face_sum(3 * mesh.face_count(), 0.0);
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t f = 0; f < static_cast<std::int64_t>(mesh.face_count()); ++f)
        for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
            for (int d = 0; d < 3; ++d) face_sum[3 * f + d] += data[3 * mesh.face_indices[c] + d];

    SparseMatrix& m = system.matrix;
    m.rows = unknowns;
    m.row_offsets.assign(unknowns + 1, 0);
    system.rhs.assign(3 * unknowns, 0.0);

    const int threads = omp_get_max_threads();
    std::vector<std::vector<std::int32_t>> local_columns(threads);
    std::vector<std::vector<double>> local_values(threads);
    std::vector<std::uint64_t> local_start(threads + 1, 0);
#pragma omp parallel num_threads(threads)
    {
        const int t = omp_get_thread_num();
        const int team = omp_get_num_threads();
        const std::uint64_t lo = unknowns * t / team, hi = unknowns * (t + 1) / team;
        std::vector<double> accumulator(n, 0.0);
        std::vector<std::uint8_t> touched(n, 0);
        std::vector<std::uint32_t> pattern;
        auto& columns = local_columns[t];
        auto& values = local_values[t];
        auto add = [&](std::uint32_t b, double value) {
            if (!touched[b]) {
                touched[b] = 1;
                pattern.push_back(b);
            }
            accumulator[b] += value;
        };
        for (std::uint64_t u = lo; u < hi; ++u) {
            const std::uint32_t a = system.vertex_of_unknown[u];
            pattern.clear();
            for (std::uint64_t p = l.row_offsets[a]; p < l.row_offsets[a + 1]; ++p) {
                const std::uint32_t i = static_cast<std::uint32_t>(l.columns[p]);
                const std::int64_t at =
                    i == a ? static_cast<std::int64_t>(p) : find_entry(l, i, static_cast<std::int32_t>(a));
                const double l_ia = at >= 0 ? l.values[at] : 0.0;
                if (l_ia == 0) continue;
                for (std::uint64_t q = l.row_offsets[i]; q < l.row_offsets[i + 1]; ++q)
                    add(static_cast<std::uint32_t>(l.columns[q]), l_ia * l.values[q]);
            }
            double* b = &system.rhs[3 * u];
            for (std::uint64_t k = face_offsets_of_vertex[a]; k < face_offsets_of_vertex[a + 1]; ++k) {
                const std::uint64_t f = faces_of_vertex[k];
                const double weight = face_weight.empty() ? lambda2 : lambda2 * face_weight[f];
                for (std::uint64_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c)
                    add(mesh.face_indices[c], weight);
                for (int d = 0; d < 3; ++d) b[d] += weight * face_sum[3 * f + d];
            }
            if (!feature.empty() && feature[a]) {
                const double weight = confidence.empty() ? omega2 : omega2 * confidence[a];
                add(a, weight);
                for (int d = 0; d < 3; ++d) b[d] += weight * data[3 * a + d];
            }
            std::sort(pattern.begin(), pattern.end());
            std::uint64_t kept = 0;
            for (std::uint32_t c : pattern) {
                const double value = accumulator[c];
                accumulator[c] = 0;
                touched[c] = 0;
                const std::int64_t column = system.unknown_of_vertex[c];
                if (column < 0) {
                    for (int d = 0; d < 3; ++d) b[d] -= value * fixed_values[3 * c + d];
                    continue;
                }
                columns.push_back(static_cast<std::int32_t>(column));
                values.push_back(value);
                ++kept;
            }
            m.row_offsets[u + 1] = kept;
        }
#pragma omp barrier
#pragma omp single
        {
            for (std::uint64_t u = 0; u < unknowns; ++u) m.row_offsets[u + 1] += m.row_offsets[u];
            m.columns.resize(m.row_offsets[unknowns]);
            m.values.resize(m.row_offsets[unknowns]);
        }
        const std::uint64_t start = m.row_offsets[lo];
        std::copy(columns.begin(), columns.end(), m.columns.begin() + static_cast<std::int64_t>(start));
        std::copy(values.begin(), values.end(), m.values.begin() + static_cast<std::int64_t>(start));
        std::vector<std::int32_t>().swap(columns);
        std::vector<double>().swap(values);
    }
    return system;
}

Mesh boundary_curves(const Mesh& mesh, const Adjacency& adjacency) {
    Mesh curves;
    curves.positions = mesh.positions;
    curves.face_offsets.push_back(0);
    const std::uint64_t n = mesh.vertex_count();
    for (std::uint64_t v = 0; v < n; ++v)
        for (std::uint64_t e = adjacency.offsets[v]; e < adjacency.offsets[v + 1]; ++e)
            if (adjacency.neighbours[e] > v && adjacency.edge_faces[e] == 1) {
                curves.face_indices.push_back(static_cast<std::uint32_t>(v));
                curves.face_indices.push_back(adjacency.neighbours[e]);
                curves.face_offsets.push_back(curves.face_indices.size());
            }
    return curves;
}

}  // namespace gls
