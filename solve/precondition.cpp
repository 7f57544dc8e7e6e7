// Incomplete Cholesky without fill, IC(0) (J. A. Meijerink, H. A. van der Vorst, "An
// iterative solution method for linear systems of which the coefficient matrix is a symmetric
// M-matrix", Math. Comp. 1977), with a diagonal shift when a pivot fails (T. A. Manteuffel,
// "An incomplete factorization technique for positive definite linear systems", Math. Comp.
// 1980). The GLS normal matrix is not an M-matrix (L^T L has positive off-diagonals), and its
// unshifted IC(0) is unstable next to held boundaries at small lambda (an open sheet at lambda
// 0.01: 3318 iterations unshifted, 14 with a 1% shift, 24 with 3%; a torus: 45, 35, 35), so
// the diagonal is shifted by 1% from the start (by default) and doubled on a failed pivot. The shift only
// changes the preconditioner, never the solution.
#include <cmath>

#include "gls.h"

namespace gls {

IncompleteCholesky::IncompleteCholesky(const SparseMatrix& a, double shift) : rows_(a.rows) {
    const std::uint64_t n = a.rows;
    // The lower triangle's pattern, row by row, columns ascending, diagonal last.
    offsets_.assign(n + 1, 0);
    for (std::uint64_t i = 0; i < n; ++i) {
        std::uint64_t count = 0;
        for (std::uint64_t e = a.row_offsets[i]; e < a.row_offsets[i + 1]; ++e)
            count += static_cast<std::uint64_t>(a.columns[e]) <= i;
        offsets_[i + 1] = offsets_[i] + count;
    }
    columns_.resize(offsets_[n]);
    std::vector<double> original(offsets_[n]);
    for (std::uint64_t i = 0; i < n; ++i) {
        std::uint64_t k = offsets_[i];
        for (std::uint64_t e = a.row_offsets[i]; e < a.row_offsets[i + 1]; ++e)
            if (static_cast<std::uint64_t>(a.columns[e]) <= i) {
                columns_[k] = a.columns[e];
                original[k++] = a.values[e];
            }
        if (k == offsets_[i] || static_cast<std::uint64_t>(columns_[k - 1]) != i)
            throw SolverError("incomplete Cholesky: row " + std::to_string(i) + " has no diagonal entry");
    }
    for (;; shift = shift > 0 ? 2 * shift : 1e-3) {
        if (factor(original, shift)) break;
        if (shift > 1e3) throw SolverError("incomplete Cholesky failed even with a large diagonal shift");
        ++shifts_;
    }
}

bool IncompleteCholesky::factor(const std::vector<double>& original, double shift) {
    values_ = original;
    for (std::uint64_t i = 0; i < rows_; ++i) {
        const std::uint64_t begin = offsets_[i], diagonal = offsets_[i + 1] - 1;
        values_[diagonal] *= 1 + shift;
        for (std::uint64_t e = begin; e <= diagonal; ++e) {
            const auto j = static_cast<std::uint64_t>(columns_[e]);
            // values_[e] -= sum over k < j in both rows i and j of L_ik L_jk (sorted merge).
            double sum = 0;
            std::uint64_t p = begin, q = offsets_[j];
            const std::uint64_t q_end = offsets_[j + 1] - 1;  // row j without its diagonal
            while (p < e && q < q_end) {
                if (columns_[p] == columns_[q]) sum += values_[p++] * values_[q++];
                else if (columns_[p] < columns_[q]) ++p;
                else ++q;
            }
            if (e < diagonal) {
                values_[e] = (values_[e] - sum) / values_[offsets_[j + 1] - 1];
            } else {
                const double pivot = values_[e] - sum;
                // A pivot this small means the dropped fill mattered: the factor would be
                // unstable, so shift instead.
                if (!(pivot > 1e-3 * original[e])) return false;
                values_[e] = std::sqrt(pivot);
            }
        }
    }
    return true;
}

void IncompleteCholesky::solve(const double* r, double* z) const {
    // L y = r, rows in order; then L^T z = y, rows in reverse, scattering each z_i.
    for (std::uint64_t i = 0; i < rows_; ++i) {
        double s[3] = {r[3 * i], r[3 * i + 1], r[3 * i + 2]};
        const std::uint64_t diagonal = offsets_[i + 1] - 1;
        for (std::uint64_t e = offsets_[i]; e < diagonal; ++e) {
            const double* y = z + 3 * static_cast<std::uint64_t>(columns_[e]);
            for (int c = 0; c < 3; ++c) s[c] -= values_[e] * y[c];
        }
        for (int c = 0; c < 3; ++c) z[3 * i + c] = s[c] / values_[diagonal];
    }
    for (std::uint64_t i = rows_; i-- > 0;) {
        const std::uint64_t diagonal = offsets_[i + 1] - 1;
        double* zi = z + 3 * i;
        for (int c = 0; c < 3; ++c) zi[c] /= values_[diagonal];
        for (std::uint64_t e = offsets_[i]; e < diagonal; ++e) {
            double* zj = z + 3 * static_cast<std::uint64_t>(columns_[e]);
            for (int c = 0; c < 3; ++c) zj[c] -= values_[e] * zi[c];
        }
    }
}

}  // namespace gls
