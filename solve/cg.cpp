// Preconditioned conjugate gradients (Hestenes & Stiefel 1952) for three right-hand sides
// sharing one matrix: each pass over the matrix serves x, y and z. Reductions are summed per
// fixed block of rows and then in block order, so results do not depend on thread count.
// Preconditioners: Jacobi, or IC(0) (precondition.cpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "gls.h"

namespace gls {
namespace {

constexpr std::int64_t block_rows = 2048;

using Sums = std::array<double, 4>;

// Calls body(first_row, last_row) per block and returns the per-component block sums added
// in block order.
template <typename Body>
Sums blocked_sum(std::int64_t rows, Body body) {
    const std::int64_t blocks = (rows + block_rows - 1) / block_rows;
    std::vector<Sums> partial(static_cast<std::size_t>(blocks));
#pragma omp parallel for schedule(dynamic, 4)
    for (std::int64_t k = 0; k < blocks; ++k)
        partial[k] = body(k * block_rows, std::min(rows, (k + 1) * block_rows));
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

SolveReport solve_cg(const NormalOperator& op, const std::vector<double>& b, const std::vector<std::uint8_t>& fixed,
                     std::vector<double>& x, double tolerance, std::int64_t max_iterations,
                     const std::function<void(const char*, double)>& progress, const IncompleteCholesky* ic,
                     const std::vector<std::uint32_t>* vertex_of_unknown) {
    const auto n = static_cast<std::int64_t>(op.rows());
    SolveReport report;
    if (n == 0) return report;
    auto is_free = [&](std::int64_t i) { return fixed.empty() || !fixed[i]; };
    std::vector<double> inverse_diagonal = op.diagonal();
    for (std::int64_t i = 0; i < n; ++i)
        inverse_diagonal[i] = is_free(i) && inverse_diagonal[i] > 0 ? 1.0 / inverse_diagonal[i] : 0.0;
    std::vector<double> r(3 * n), p(3 * n), q(3 * n), z(3 * n);
    std::vector<double> compact_r, compact_z;
    // z = P r; returns r.z per column and |r|^2.
    auto precondition = [&]() -> Sums {
        if (ic) {
            const std::vector<std::uint32_t>& vertex = *vertex_of_unknown;
            compact_r.resize(3 * vertex.size());
            compact_z.resize(3 * vertex.size());
            for (std::size_t u = 0; u < vertex.size(); ++u)
                for (int c = 0; c < 3; ++c) compact_r[3 * u + c] = r[3 * vertex[u] + c];
            ic->solve(compact_r.data(), compact_z.data());
            for (std::size_t u = 0; u < vertex.size(); ++u)
                for (int c = 0; c < 3; ++c) z[3 * vertex[u] + c] = compact_z[3 * u + c];
        }
        return blocked_sum(n, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i)
                for (int c = 0; c < 3; ++c) {
                    const double ri = r[3 * i + c];
                    if (!ic) z[3 * i + c] = inverse_diagonal[i] * ri;
                    s[c] += ri * z[3 * i + c];
                    s[3] += ri * ri;
                }
            return s;
        });
    };
    // |b_U - M_UK x_K|: the right-hand side of the system with the fixed vertices eliminated.
    for (std::int64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) p[3 * i + c] = is_free(i) ? 0.0 : x[3 * i + c];
    // |b - q|^2 over the free rows.
    auto free_distance2 = [&](const std::vector<double>& q_) {
        return blocked_sum(n, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i)
                if (is_free(i))
                    for (int c = 0; c < 3; ++c) s[0] += (b[3 * i + c] - q_[3 * i + c]) * (b[3 * i + c] - q_[3 * i + c]);
            return s;
        })[0];
    };
    op.apply(p, q);
    const double b_norm = std::sqrt(free_distance2(q));
    // r = b - M x on the free rows, p = z = P r.
    op.apply(x, q);
#pragma omp parallel for schedule(dynamic, 2048)
    for (std::int64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) r[3 * i + c] = is_free(i) ? b[3 * i + c] - q[3 * i + c] : 0.0;
    Sums rz_rr = precondition();
    p = z;
    if (b_norm == 0) {
        for (std::int64_t i = 0; i < n; ++i)
            if (is_free(i))
                for (int c = 0; c < 3; ++c) x[3 * i + c] = 0.0;
        return report;
    }
    auto relative = [&](double rr) { return std::sqrt(rr) / b_norm; };
    report.residual = relative(rz_rr[3]);
    const double first_residual = report.residual;
    std::int64_t k = 0;
    while (k < max_iterations && report.residual > tolerance) {
        op.apply(p, q);
        const Sums pq = blocked_sum(n, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i)
                for (int c = 0; c < 3; ++c) s[c] += p[3 * i + c] * q[3 * i + c];
            return s;
        });
        double alpha[3];
        for (int c = 0; c < 3; ++c) alpha[c] = pq[c] > 0 ? rz_rr[c] / pq[c] : 0.0;
        // x += alpha p, r -= alpha q; with Jacobi, z = D^-1 r and the sums in the same pass.
        Sums next = blocked_sum(n, [&](std::int64_t lo, std::int64_t hi) {
            Sums s{0, 0, 0, 0};
            for (std::int64_t i = lo; i < hi; ++i) {
                if (!is_free(i)) continue;
                for (int c = 0; c < 3; ++c) {
                    x[3 * i + c] += alpha[c] * p[3 * i + c];
                    const double ri = r[3 * i + c] - alpha[c] * q[3 * i + c];
                    r[3 * i + c] = ri;
                    if (ic) continue;
                    z[3 * i + c] = inverse_diagonal[i] * ri;
                    s[c] += ri * z[3 * i + c];
                    s[3] += ri * ri;
                }
            }
            return s;
        });
        if (ic) next = precondition();
        ++k;
        double beta[3];
        for (int c = 0; c < 3; ++c) beta[c] = rz_rr[c] > 0 ? next[c] / rz_rr[c] : 0.0;
        rz_rr = next;
        report.residual = relative(rz_rr[3]);
        if (report.residual <= tolerance) break;
        if (progress && k % 8 == 0) {
            // The residual falls about geometrically: report the share of the decades done.
            const double start = std::log(std::max(first_residual, tolerance * 1.0000001));
            progress("conjugate gradients", std::clamp((start - std::log(report.residual)) / (start - std::log(tolerance)), 0.0, 1.0));
        }
#pragma omp parallel for schedule(dynamic, 2048)
        for (std::int64_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) p[3 * i + c] = z[3 * i + c] + beta[c] * p[3 * i + c];
    }
    report.iterations = k;
    // Report the true residual, not the recurrence's.
    op.apply(x, q);
    report.residual = relative(free_distance2(q));
    return report;
}

}  // namespace gls
