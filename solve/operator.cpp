// The GLS normal matrix applied without storing it (Ji, Liu, Wang 2005, normal equations):
// M p = L^T (L p) + lambda^2 Z^T (Z p) + omega^2 C^T C p. Row a of L^T t is
// t_a - sum_{i in N(a)} w_ia t_i, so both passes walk the same 1-ring lists; Z^T Z p sums,
// for each face containing a, the face's corners.
#include <algorithm>
#include <cmath>

#include "../core/pages.h"
#include "gls.h"
#include "internal.h"

namespace gls {
namespace {

// z = (Z^T Z v)_a on triangles with distinct corners, from the 1-ring's face counts. Inline:
// the product calls it for every vertex.
inline void ring_barycenter(const Adjacency& adjacency, std::uint64_t a, const double* v, double z[3]) {
    z[0] = z[1] = z[2] = 0;
    std::uint64_t sides = 0;
    for (std::uint64_t e = adjacency.offsets[a]; e < adjacency.offsets[a + 1]; ++e) {
        const double count = adjacency.edge_faces[e];
        const double* q = v + 3 * static_cast<std::uint64_t>(adjacency.neighbours[e]);
        z[0] += count * q[0];
        z[1] += count * q[1];
        z[2] += count * q[2];
        sides += adjacency.edge_faces[e];
    }
    const double faces = 0.5 * static_cast<double>(sides);
    for (int c = 0; c < 3; ++c) z[c] += faces * v[3 * a + c];
}

}  // namespace

NormalOperator::NormalOperator(const Mesh& mesh, const Adjacency& adjacency, const std::vector<double>& weights,
                               const std::vector<std::uint8_t>& feature, double barycenter_weight,
                               double feature_weight, const std::vector<double>& confidence)
    : mesh_(mesh),
      adjacency_(adjacency),
      weights_(weights),
      feature_(feature),
      confidence_(confidence),
      face_confidence_(face_confidence(mesh, confidence)),
      lambda2_(barycenter_weight * barycenter_weight),
      omega2_(feature_weight * feature_weight) {
    // On triangles with distinct corners (Z^T Z)_ab is the number of faces on edge ab and
    // (Z^T Z)_aa the number of faces at a, so the 1-ring lists serve the barycenter term too.
    // With per-face weights, or a count at its limit (it may be more), the counts no longer
    // serve: the faces are walked.
    ring_only_ = confidence.empty();
    for (std::uint64_t f = 0; f < mesh.face_count() && ring_only_; ++f) {
        const std::uint64_t c = mesh.face_offsets[f];
        const std::uint32_t* t = &mesh.face_indices[c];
        ring_only_ = mesh.face_offsets[f + 1] - c == 3 && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
    }
    ring_only_ = ring_only_ && std::find(adjacency.edge_faces.begin(), adjacency.edge_faces.end(),
                                         Adjacency::edge_faces_limit) == adjacency.edge_faces.end();
    if (!ring_only_) incidence_ = vertex_faces(mesh);
    if (weights.empty()) {
        // Uniform weights 1 / deg: one value per vertex instead of a division and two reads of
        // a neighbour's offsets per entry and product.
        const auto n = static_cast<std::int64_t>(rows());
        inverse_degree_.resize(static_cast<std::uint64_t>(n));
        for (std::int64_t v = 0; v < n; ++v) {
            const std::uint64_t degree = adjacency.offsets[v + 1] - adjacency.offsets[v];
            inverse_degree_[v] = degree ? 1.0 / static_cast<double>(degree) : 0.0;
        }
    } else {
        // w_ji stored at entry (i, j), found in j's sorted row.
        transposed_.resize(weights.size());
        const auto n = static_cast<std::int64_t>(rows());
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t i = 0; i < n; ++i)
            for (std::uint64_t e = adjacency.offsets[i]; e < adjacency.offsets[i + 1]; ++e)
                transposed_[e] = weights[adjacency.entry(adjacency.neighbours[e], static_cast<std::uint32_t>(i))];
    }
}

void NormalOperator::add_crease_rows(const Creases& creases, double normal_weight, double trusted_weight) {
    creases_ = &creases;
    const std::uint64_t n = rows(), m = mesh_.face_count();
    face_mu2_.clear();
    resize_populated(face_mu2_, m);
    std::vector<std::uint8_t> on_crease(n, 0);
    for (const std::uint32_t v : creases.sides) on_crease[v] = 1;
    for (std::uint64_t f = 0; f < m; ++f) {
        bool near_crease = false;
        for (std::uint64_t c = mesh_.face_offsets[f]; c < mesh_.face_offsets[f + 1]; ++c)
            near_crease |= on_crease[mesh_.face_indices[c]] != 0;
        const bool trusted = !creases.trusted_faces.empty() && creases.trusted_faces[f];
        face_mu2_[f] = near_crease ? normal_weight * normal_weight : trusted ? trusted_weight * trusted_weight : 0.0;
    }
    if (incidence_.offsets.empty()) incidence_ = vertex_faces(mesh_);
    // The product's walk: mu n_f per face, and per vertex the two other ends of its sides in
    // each face with rows, so that it neither searches corners nor reads faces.
    scaled_normals_.clear();
    resize_populated(scaled_normals_, 3 * m);
    for (std::uint64_t f = 0; f < m; ++f)
        for (std::uint64_t d = 0; d < 3; ++d)
            scaled_normals_[3 * f + d] = std::sqrt(face_mu2_[f]) * creases.face_normals[3 * f + d];
    side_offsets_.assign(n + 1, 0);
    side_ends_.clear();
    for (std::uint64_t a = 0; a < n; ++a) {
        for (std::uint64_t k = incidence_.offsets[a]; k < incidence_.offsets[a + 1]; ++k) {
            const std::uint32_t f = incidence_.faces[k];
            // A face is listed once per corner at a, side by side: its corners are walked once,
            // or a face repeating a corner would count its sides there twice (and M would not
            // be symmetric).
            if (face_mu2_[f] == 0 || (k > incidence_.offsets[a] && incidence_.faces[k - 1] == f)) continue;
            const std::uint64_t begin = mesh_.face_offsets[f], end = mesh_.face_offsets[f + 1];
            for (std::uint64_t c = begin; c < end; ++c)
                if (mesh_.face_indices[c] == a)
                    side_ends_.push_back({f, mesh_.face_indices[c > begin ? c - 1 : end - 1],
                                          mesh_.face_indices[c + 1 < end ? c + 1 : begin]});
        }
        side_offsets_[a + 1] = side_ends_.size();
    }
}

void NormalOperator::crease_term(std::uint64_t a, const double* v, double z[3]) const {
    const double* pa = v + 3 * a;
    for (std::uint64_t k = side_offsets_[a]; k < side_offsets_[a + 1]; ++k) {
        const SideEnds& ends = side_ends_[k];
        const double* m = &scaled_normals_[3 * std::uint64_t{ends.face}];
        const double* pb = v + 3 * std::uint64_t{ends.before};
        const double* pc = v + 3 * std::uint64_t{ends.after};
        // Both sides' rows mu n_f . (x_a - x_b) at once.
        const double r = m[0] * (2 * pa[0] - pb[0] - pc[0]) + m[1] * (2 * pa[1] - pb[1] - pc[1]) +
                         m[2] * (2 * pa[2] - pb[2] - pc[2]);
        for (int d = 0; d < 3; ++d) z[d] += r * m[d];
    }
}

double NormalOperator::feature_term(std::uint64_t a) const {
    if (feature_.empty() || !feature_[a]) return 0.0;
    return confidence_.empty() ? omega2_ : omega2_ * confidence_[a];
}

double NormalOperator::transposed_weight(std::uint64_t entry) const {
    if (!transposed_.empty()) return transposed_[entry];
    return inverse_degree_[adjacency_.neighbours[entry]];
}

void NormalOperator::barycenter_term(std::uint64_t a, const double* v, double z[3]) const {
    if (ring_only_) {
        ring_barycenter(adjacency_, a, v, z);
        return;
    }
    z[0] = z[1] = z[2] = 0;
    for (std::uint64_t k = incidence_.offsets[a]; k < incidence_.offsets[a + 1]; ++k) {
        const std::uint32_t f = incidence_.faces[k];
        // Unweighted, the corners go straight into z (the bits of the paper's term).
        const double weight = face_confidence_.empty() ? 1.0 : face_confidence_[f];
        double s[3] = {0, 0, 0};
        double* sum = face_confidence_.empty() ? z : s;
        for (std::uint64_t c = mesh_.face_offsets[f]; c < mesh_.face_offsets[f + 1]; ++c) {
            const double* q = v + 3 * static_cast<std::uint64_t>(mesh_.face_indices[c]);
            sum[0] += q[0];
            sum[1] += q[1];
            sum[2] += q[2];
        }
        if (sum == s)
            for (int d = 0; d < 3; ++d) z[d] += weight * s[d];
    }
}

template <bool Uniform, bool RingOnly>
void NormalOperator::product(const double* __restrict p, double* __restrict y, double* block_dots) const {
    const auto n = static_cast<std::int64_t>(rows());
    const std::int64_t blocks = (n + product_block_rows - 1) / product_block_rows;
    // Locals, so that the compiler knows no store to y or t changes them.
    double* __restrict t = scratch_.data();
    const std::uint64_t* __restrict offsets = adjacency_.offsets.data();
    const std::uint32_t* __restrict neighbours = adjacency_.neighbours.data();
    const std::uint8_t* __restrict edge_faces = adjacency_.edge_faces.data();
    const double* __restrict inverse_degree = inverse_degree_.data();
    const double* __restrict weights = weights_.data();
    const double* __restrict transposed = transposed_.data();
    const double lambda2 = lambda2_;
    const bool coupled = this->coupled();
#pragma omp parallel
    {
#pragma omp for schedule(dynamic, 2048)
        for (std::int64_t i = 0; i < n; ++i) {
            const std::uint64_t begin = offsets[i], end = offsets[i + 1];
            double s0 = 0, s1 = 0, s2 = 0;
            for (std::uint64_t e = begin; e < end; ++e) {
                const double* q = p + 3 * std::uint64_t{neighbours[e]};
                const double w = Uniform ? 1.0 : weights[e];
                s0 += w * q[0];
                s1 += w * q[1];
                s2 += w * q[2];
            }
            // Uniform rows share one weight: the ring's sum scaled once.
            const double scale = Uniform ? inverse_degree[i] : 1.0;
            const bool isolated = begin == end;
            t[3 * i] = isolated ? 0.0 : p[3 * i] - scale * s0;
            t[3 * i + 1] = isolated ? 0.0 : p[3 * i + 1] - scale * s1;
            t[3 * i + 2] = isolated ? 0.0 : p[3 * i + 2] - scale * s2;
        }
        // Blocks of product_block_rows so that p . y sums in the order the solver's do.
#pragma omp for schedule(dynamic, 1)
        for (std::int64_t k = 0; k < blocks; ++k) {
            double dots[3] = {0, 0, 0};
            const std::int64_t last = std::min(n, (k + 1) * product_block_rows);
            for (std::int64_t a = k * product_block_rows; a < last; ++a) {
                const std::uint64_t begin = offsets[a], end = offsets[a + 1];
                // t_a = 0 on an isolated vertex, whose row is empty.
                double s0 = t[3 * a], s1 = t[3 * a + 1], s2 = t[3 * a + 2];
                double z[3] = {0, 0, 0};
                std::uint64_t sides = 0;
                // L^T t and, on plain triangles, Z^T Z p in one walk of the ring.
                for (std::uint64_t e = begin; e < end; ++e) {
                    const std::uint64_t b = neighbours[e];
                    const double w = Uniform ? inverse_degree[b] : transposed[e];
                    s0 -= w * t[3 * b];
                    s1 -= w * t[3 * b + 1];
                    s2 -= w * t[3 * b + 2];
                    if (RingOnly) {
                        const double count = edge_faces[e];
                        z[0] += count * p[3 * b];
                        z[1] += count * p[3 * b + 1];
                        z[2] += count * p[3 * b + 2];
                        sides += edge_faces[e];
                    }
                }
                if (RingOnly)
                    for (int c = 0; c < 3; ++c) z[c] += 0.5 * static_cast<double>(sides) * p[3 * a + c];
                else barycenter_term(a, p, z);
                const double f2 = feature_term(a);
                const double s[3] = {s0, s1, s2};
                double row[3];
                for (int c = 0; c < 3; ++c) row[c] = s[c] + lambda2 * z[c] + f2 * p[3 * a + c];
                if (coupled) {
                    double nz[3] = {0, 0, 0};
                    crease_term(a, p, nz);
                    for (int c = 0; c < 3; ++c) row[c] += nz[c];
                }
                // From the registers: reading y back just after storing it stalls the loads.
                for (int c = 0; c < 3; ++c) {
                    y[3 * a + c] = row[c];
                    dots[c] += p[3 * a + c] * row[c];
                }
            }
            if (block_dots)
                for (int c = 0; c < 3; ++c) block_dots[3 * k + c] = dots[c];
        }
    }
}

void NormalOperator::apply(const std::vector<double>& p, std::vector<double>& y,
                           std::vector<double>* block_dots) const {
    const std::uint64_t n = rows();
    resize_populated(scratch_, 3 * n);
    resize_populated(y, 3 * n);
    double* dots = nullptr;
    if (block_dots) {
        block_dots->resize(3 * ((n + product_block_rows - 1) / product_block_rows));
        dots = block_dots->data();
    }
    const bool uniform = weights_.empty();
    if (uniform && ring_only_) product<true, true>(p.data(), y.data(), dots);
    else if (uniform) product<true, false>(p.data(), y.data(), dots);
    else if (ring_only_) product<false, true>(p.data(), y.data(), dots);
    else product<false, false>(p.data(), y.data(), dots);
}

std::vector<double> NormalOperator::diagonal() const {
    const auto n = static_cast<std::int64_t>(rows());
    std::vector<double> d = populated<double>(n);
#pragma omp parallel for schedule(dynamic, 2048)
    for (std::int64_t a = 0; a < n; ++a) {
        const std::uint64_t begin = adjacency_.offsets[a], end = adjacency_.offsets[a + 1];
        double sum = end > begin ? 1.0 : 0.0;  // (L_aa)^2
        for (std::uint64_t e = begin; e < end; ++e) sum += transposed_weight(e) * transposed_weight(e);
        if (ring_only_) {
            std::uint64_t sides = 0;
            for (std::uint64_t e = begin; e < end; ++e) sides += adjacency_.edge_faces[e];
            sum += lambda2_ * 0.5 * static_cast<double>(sides);
        } else {
            for (std::uint64_t k = incidence_.offsets[a]; k < incidence_.offsets[a + 1]; ++k) {
                const std::uint32_t f = incidence_.faces[k];
                const double weight = face_confidence_.empty() ? 1.0 : face_confidence_[f];
                for (std::uint64_t c = mesh_.face_offsets[f]; c < mesh_.face_offsets[f + 1]; ++c)
                    sum += mesh_.face_indices[c] == static_cast<std::uint32_t>(a) ? lambda2_ * weight : 0.0;
            }
        }
        sum += feature_term(a);
        // The crease rows' 3 x 3 block at a is mu^2 sum n_f n_f^T per side: trace / 3 per side.
        if (coupled())
            for (std::uint64_t k = incidence_.offsets[a]; k < incidence_.offsets[a + 1]; ++k)
                sum += 2.0 * face_mu2_[incidence_.faces[k]] / 3.0;
        d[a] = sum;
    }
    return d;
}

std::vector<double> NormalOperator::diagonal_blocks() const {
    const auto n = static_cast<std::int64_t>(rows());
    const std::vector<double> d = diagonal();
    std::vector<double> blocks = populated<double>(9 * n);
#pragma omp parallel for schedule(dynamic, 2048)
    for (std::int64_t a = 0; a < n; ++a) {
        double* block = &blocks[9 * a];
        double crease_trace = 0;
        for (std::uint64_t k = incidence_.offsets[a]; k < incidence_.offsets[a + 1]; ++k) {
            const std::uint32_t f = incidence_.faces[k];
            const double mu2 = face_mu2_[f];
            if (mu2 == 0) continue;
            const double* nf = &creases_->face_normals[3 * std::uint64_t{f}];
            for (std::size_t r = 0; r < 3; ++r)
                for (std::size_t c = 0; c < 3; ++c) block[3 * r + c] += 2.0 * mu2 * nf[r] * nf[c];
            crease_trace += 2.0 * mu2;
        }
        // diagonal() holds the scalar part plus the crease blocks' trace / 3.
        for (std::size_t c = 0; c < 3; ++c) block[4 * c] += d[a] - crease_trace / 3.0;
    }
    return blocks;
}

std::vector<double> NormalOperator::data_term(const std::vector<double>& data) const {
    const auto n = static_cast<std::int64_t>(rows());
    std::vector<double> b = populated<double>(3 * n);
#pragma omp parallel for schedule(dynamic, 2048)
    for (std::int64_t a = 0; a < n; ++a) {
        double z[3];
        barycenter_term(a, data.data(), z);
        const double f2 = feature_term(a);
        for (int d = 0; d < 3; ++d) b[3 * a + d] = lambda2_ * z[d] + f2 * data[3 * a + d];
    }
    return b;
}

}  // namespace gls
