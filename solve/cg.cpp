// Preconditioned conjugate gradients (Hestenes & Stiefel 1952) for three right-hand sides
// sharing one matrix: each pass over the matrix serves x, y and z. Reductions are summed per
// fixed block of rows and then in block order, so results do not depend on thread count.
// Preconditioners: Jacobi, or IC(0) (precondition.cpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "../core/pages.h"
#include "gls.h"

namespace gls {
namespace {

using Sums = std::array<double, 4>;

// Calls body(first_row, last_row) per block and returns the per-component block sums added
// in block order.
template <typename Body>
Sums blocked_sum(std::int64_t rows, Body body) {
    const std::int64_t blocks = (rows + product_block_rows - 1) / product_block_rows;
    std::vector<Sums> partial(static_cast<std::size_t>(blocks));
#pragma omp parallel for schedule(dynamic, 4)
    for (std::int64_t k = 0; k < blocks; ++k)
        partial[k] = body(k * product_block_rows, std::min(rows, (k + 1) * product_block_rows));
    Sums total{0, 0, 0, 0};
    for (const auto& s : partial)
        for (int c = 0; c < 4; ++c) total[c] += s[c];
    return total;
}

inline void row_product(const SparseMatrix& m, const double* x, std::int64_t row, double out[3]) {
    double s0 = 0, s1 = 0, s2 = 0;
    for (std::uint64_t e = m.row_offsets[row]; e < m.row_offsets[row + 1]; ++e) {
        const double v = m.values[e];
        const double* xc = x + 3 * static_cast<std::int64_t>(m.columns[e]);
        s0 += v * xc[0];
        s1 += v * xc[1];
        s2 += v * xc[2];
    }
    out[0] = s0;
    out[1] = s1;
    out[2] = s2;
}

}  // namespace

void multiply(const SparseMatrix& matrix, const std::vector<double>& x, std::vector<double>& y) {
    y.resize(3 * matrix.rows);
    const auto rows = static_cast<std::int64_t>(matrix.rows);
#pragma omp parallel for schedule(dynamic, 2048)
    for (std::int64_t r = 0; r < rows; ++r) row_product(matrix, x.data(), r, &y[3 * r]);
}

void CgPreconditioner::apply(const std::vector<double>& r, std::vector<double>& z, std::vector<double>& compact) const {
    const std::vector<std::uint32_t>& vertex = *vertex_of_unknown_;
    compact.resize(6 * vertex.size());
    double* compact_r = compact.data();
    double* compact_z = compact.data() + 3 * vertex.size();
    for (std::size_t u = 0; u < vertex.size(); ++u)
        for (int c = 0; c < 3; ++c) compact_r[3 * u + c] = r[3 * vertex[u] + c];
    factor_->solve(compact_r, compact_z);
    for (std::size_t u = 0; u < vertex.size(); ++u)
        for (int c = 0; c < 3; ++c) z[3 * vertex[u] + c] = compact_z[3 * u + c];
}

namespace {

// One solve's vectors and its steps: r the residual, z = P r (stored only for IC(0) and block
// Jacobi; scalar Jacobi forms D^-1 r where it is used), p the search direction, q = M p.
class ConjugateGradients {
public:
    ConjugateGradients(const NormalOperator& op, const std::vector<double>& b, const std::vector<std::uint8_t>& fixed,
                       const CgPreconditioner& preconditioner)
        : op_(op),
          b_(b),
          fixed_(fixed),
          preconditioner_(preconditioner),
          n_(static_cast<std::int64_t>(op.rows())),
          r_(populated<double>(3 * n_)),
          p_(populated<double>(3 * n_)),
          q_(populated<double>(3 * n_)) {
        inverse_diagonal_ = op.diagonal();
        for (std::int64_t i = 0; i < n_; ++i)
            inverse_diagonal_[i] = is_free(i) && inverse_diagonal_[i] > 0 ? 1.0 / inverse_diagonal_[i] : 0.0;
        // Coupled: the inverse of each vertex's 3 x 3 diagonal block (block Jacobi), where the
        // crease rows put most of their weight.
        if (op.coupled() && preconditioner.is_jacobi()) {
            inverse_blocks_ = op.diagonal_blocks();
            for (std::int64_t i = 0; i < n_; ++i) invert_block(&inverse_blocks_[9 * i], inverse_diagonal_[i]);
        }
        // Scalar Jacobi forms z = D^-1 r where it is used, without storing it.
        if (!is_scalar_jacobi()) resize_populated(z_, 3 * n_);
    }

    // |b_U - M_UK x_K|: the norm of the right-hand side with the fixed vertices eliminated.
    double eliminated_norm(const std::vector<double>& x) {
        // Nothing held: M_UK is empty, and |b| needs no product.
        if (std::none_of(fixed_.begin(), fixed_.end(), [](std::uint8_t f) { return f != 0; })) {
            std::fill(q_.begin(), q_.end(), 0.0);
            return std::sqrt(free_distance2(q_));
        }
        for (std::int64_t i = 0; i < n_; ++i)
            for (int c = 0; c < 3; ++c) p_[3 * i + c] = is_free(i) ? 0.0 : x[3 * i + c];
        op_.apply(p_, q_);
        return std::sqrt(free_distance2(q_));
    }

    // r = b - M x on the free rows, z = P r, p = z; returns r.z per column and |r|^2.
    Sums start(const std::vector<double>& x) {
        op_.apply(x, q_);
#pragma omp parallel for schedule(dynamic, 2048)
        for (std::int64_t i = 0; i < n_; ++i)
            for (int c = 0; c < 3; ++c) r_[3 * i + c] = is_free(i) ? b_[3 * i + c] - q_[3 * i + c] : 0.0;
        std::fill(p_.begin(), p_.end(), 0.0);  // IC(0) writes the free rows only
        return precondition(p_);
    }

    // One iteration from r.z = rz_rr: r updated, z = P r (stored unless scalar Jacobi); returns
    // the new r.z and |r|^2. x
    // follows in update_direction() or finish(), which read p anyway.
    Sums step(const Sums& rz_rr) {
        op_.apply(p_, q_, &dots_);
        Sums pq{0, 0, 0, 0};
        for (std::size_t k = 0; 3 * k < dots_.size(); ++k)
            for (std::size_t c = 0; c < 3; ++c) pq[c] += dots_[3 * k + c];
        double* alpha = alpha_;
        for (int c = 0; c < 3; ++c) alpha[c] = pq[c] > 0 ? rz_rr[c] / pq[c] : 0.0;
        if (op_.coupled()) {
            // One system of 3n unknowns: one step length for all three columns.
            const double rz = rz_rr[0] + rz_rr[1] + rz_rr[2], pq_sum = pq[0] + pq[1] + pq[2];
            alpha[0] = alpha[1] = alpha[2] = pq_sum > 0 ? rz / pq_sum : 0.0;
        }
        const bool jacobi = is_scalar_jacobi();
        // r -= alpha q; with Jacobi the sums over z = D^-1 r in the same pass (z itself is
        // formed where p is updated). Locals: stores to r cannot change them.
        double* __restrict r = r_.data();
        const double* __restrict q = q_.data();
        const double* __restrict inverse_diagonal = inverse_diagonal_.data();
        const std::uint8_t* held = fixed_.empty() ? nullptr : fixed_.data();
        const double a[3] = {alpha[0], alpha[1], alpha[2]};
        Sums next = blocked_sum(n_, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i) {
                if (held && held[i]) continue;
                for (int c = 0; c < 3; ++c) {
                    const double ri = r[3 * i + c] - a[c] * q[3 * i + c];
                    r[3 * i + c] = ri;
                    if (!jacobi) continue;
                    s[c] += ri * (inverse_diagonal[i] * ri);
                    s[3] += ri * ri;
                }
            }
            return s;
        });
        if (!jacobi) next = precondition(z_);
        return next;
    }

    // x += alpha p with the last step's alpha, then p = z + beta p.
    void update_direction(std::vector<double>& x, const double beta[3]) { advance(x, beta); }

    // x += alpha p after the last step.
    void finish(std::vector<double>& x) { advance(x, nullptr); }

    // |b - M x| over the free rows, computed afresh.
    double true_residual_norm(const std::vector<double>& x) {
        op_.apply(x, q_);
        return std::sqrt(free_distance2(q_));
    }

    bool is_free(std::int64_t i) const { return fixed_.empty() || !fixed_[i]; }

private:
    // x += alpha p and, given beta, p = z + beta p, in one pass. Locals: stores to x and p
    // cannot change them.
    void advance(std::vector<double>& x, const double* beta) {
        double* __restrict xs = x.data();
        double* __restrict p = p_.data();
        const double* __restrict r = r_.data();
        const double* __restrict z = z_.data();
        const double* __restrict inverse_diagonal = inverse_diagonal_.data();
        const std::uint8_t* held = fixed_.empty() ? nullptr : fixed_.data();
        const double a[3] = {alpha_[0], alpha_[1], alpha_[2]};
        const double b[3] = {beta ? beta[0] : 0.0, beta ? beta[1] : 0.0, beta ? beta[2] : 0.0};
        const bool jacobi = is_scalar_jacobi(), direction = beta != nullptr;
#pragma omp parallel for schedule(dynamic, 2048)
        for (std::int64_t i = 0; i < n_; ++i) {
            if (held && held[i]) continue;
            for (int c = 0; c < 3; ++c) {
                const double pi = p[3 * i + c];
                xs[3 * i + c] += a[c] * pi;
                if (!direction) continue;
                const double zi = jacobi ? inverse_diagonal[i] * r[3 * i + c] : z[3 * i + c];
                p[3 * i + c] = zi + b[c] * pi;
            }
        }
    }

    bool is_scalar_jacobi() const { return preconditioner_.is_jacobi() && inverse_blocks_.empty(); }

    // z = P r; returns r.z per column and |r|^2.
    Sums precondition(std::vector<double>& z) {
        const bool jacobi = is_scalar_jacobi();
        if (!inverse_blocks_.empty()) {
#pragma omp parallel for schedule(dynamic, 2048)
            for (std::int64_t i = 0; i < n_; ++i) {
                const double* b = &inverse_blocks_[9 * i];
                const double* ri = &r_[3 * i];
                for (std::ptrdiff_t c = 0; c < 3; ++c)
                    z[3 * i + c] = b[3 * c] * ri[0] + b[3 * c + 1] * ri[1] + b[3 * c + 2] * ri[2];
            }
        } else if (!jacobi) {
            preconditioner_.apply(r_, z, compact_);
        }
        return blocked_sum(n_, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i)
                for (int c = 0; c < 3; ++c) {
                    const double ri = r_[3 * i + c];
                    if (jacobi) z[3 * i + c] = inverse_diagonal_[i] * ri;
                    s[c] += ri * z[3 * i + c];
                    s[3] += ri * ri;
                }
            return s;
        });
    }

    // |b - q|^2 over the free rows.
    double free_distance2(const std::vector<double>& q) const {
        return blocked_sum(n_, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i)
                if (is_free(i))
                    for (int c = 0; c < 3; ++c) s[0] += (b_[3 * i + c] - q[3 * i + c]) * (b_[3 * i + c] - q[3 * i + c]);
            return s;
        })[0];
    }

    const NormalOperator& op_;
    const std::vector<double>& b_;
    const std::vector<std::uint8_t>& fixed_;
    const CgPreconditioner& preconditioner_;
    std::int64_t n_;
    std::vector<double> inverse_diagonal_, inverse_blocks_, r_, p_, q_, z_, compact_, dots_;
    double alpha_[3] = {0, 0, 0};

    // b (3 x 3, symmetric) := b^-1, or the scalar Jacobi's `fallback` times I where b is not
    // positive definite (or the vertex is held: then fallback is 0).
    static void invert_block(double* b, double fallback) {
        const double c00 = b[4] * b[8] - b[5] * b[7], c01 = b[5] * b[6] - b[3] * b[8], c02 = b[3] * b[7] - b[4] * b[6];
        const double det = b[0] * c00 + b[1] * c01 + b[2] * c02;
        if (!(fallback > 0) || !(det > 1e-300) || !(b[0] > 0)) {
            for (int k = 0; k < 9; ++k) b[k] = k % 4 == 0 ? fallback : 0.0;
            return;
        }
        const double inverse[9] = {c00 / det, (b[2] * b[7] - b[1] * b[8]) / det, (b[1] * b[5] - b[2] * b[4]) / det,
                                   c01 / det, (b[0] * b[8] - b[2] * b[6]) / det, (b[2] * b[3] - b[0] * b[5]) / det,
                                   c02 / det, (b[1] * b[6] - b[0] * b[7]) / det, (b[0] * b[4] - b[1] * b[3]) / det};
        std::copy(inverse, inverse + 9, b);
    }
};

// The residual falls about geometrically: the share of its decades done.
double decades_done(double first_residual, double residual, double tolerance) {
    const double start = std::log(std::max(first_residual, tolerance * 1.0000001));
    return std::clamp((start - std::log(residual)) / (start - std::log(tolerance)), 0.0, 1.0);
}

}  // namespace

SolveReport solve_cg(const NormalOperator& op, const std::vector<double>& b, const std::vector<std::uint8_t>& fixed,
                     std::vector<double>& x, const CgSettings& settings, const CgPreconditioner& preconditioner) {
    SolveReport report;
    if (op.rows() == 0) return report;
    ConjugateGradients cg(op, b, fixed, preconditioner);
    const double b_norm = cg.eliminated_norm(x);
    Sums rz_rr = cg.start(x);
    if (b_norm == 0) {
        for (std::uint64_t i = 0; i < op.rows(); ++i)
            if (cg.is_free(static_cast<std::int64_t>(i)))
                for (int c = 0; c < 3; ++c) x[3 * i + c] = 0.0;
        return report;
    }
    auto relative = [&](double rr) { return std::sqrt(rr) / b_norm; };
    report.residual = relative(rz_rr[3]);
    const double first_residual = report.residual;
    std::int64_t k = 0;
    while (k < settings.max_iterations && report.residual > settings.tolerance) {
        const Sums next = cg.step(rz_rr);
        ++k;
        double beta[3];
        for (int c = 0; c < 3; ++c) beta[c] = rz_rr[c] > 0 ? next[c] / rz_rr[c] : 0.0;
        if (op.coupled()) {
            const double rz = rz_rr[0] + rz_rr[1] + rz_rr[2];
            beta[0] = beta[1] = beta[2] = rz > 0 ? (next[0] + next[1] + next[2]) / rz : 0.0;
        }
        rz_rr = next;
        report.residual = relative(rz_rr[3]);
        if (report.residual <= settings.tolerance) {
            cg.finish(x);
            break;
        }
        if (settings.progress && k % 8 == 0)
            settings.progress("conjugate gradients", decades_done(first_residual, report.residual, settings.tolerance));
        cg.update_direction(x, beta);
    }
    report.iterations = k;
    report.residual = cg.true_residual_norm(x) / b_norm;
    return report;
}

}  // namespace gls
