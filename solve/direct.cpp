// Reference solver: sparse Cholesky of the assembled system. On a surface CHOLMOD's supernodal
// LL^T, the paper's TAUCS family (module cholmod, direct_cholmod.cpp); on the chains of held
// curves (about 5 entries a row, against about 19 on a surface) Eigen's simplicial LL^T, 3x
// faster there: their supernodes are too small for BLAS. Both stop at a pivot <= 0, so a matrix
// that is not positive definite is refused.
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "../core/module.h"
#include "gls.h"

namespace gls {

SolveReport solve_direct(const SparseMatrix& m, const std::vector<double>& rhs, std::vector<double>& x) {
    using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, std::int64_t>;
    const auto n = static_cast<std::int64_t>(m.rows);
    SolveReport report;
    if (n == 0) return report;
    // The matrix is symmetric, so its compressed rows are its compressed columns.
    Matrix a(n, n);
    a.resizeNonZeros(static_cast<std::int64_t>(m.values.size()));
    std::copy(m.row_offsets.begin(), m.row_offsets.end(), a.outerIndexPtr());
    std::copy(m.columns.begin(), m.columns.end(), a.innerIndexPtr());
    std::copy(m.values.begin(), m.values.end(), a.valuePtr());
    Eigen::MatrixX3d b(n, 3), solution(n, 3);
    for (std::int64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) b(i, c) = rhs[3 * i + c];
    std::uint64_t longest = 0;
    for (std::uint64_t i = 0; i < m.rows; ++i) longest = std::max(longest, m.row_offsets[i + 1] - m.row_offsets[i]);
    bool positive_definite;
    if (longest <= direct_chain_entries) {
        const Eigen::SimplicialLLT<Matrix, Eigen::Lower, Eigen::AMDOrdering<std::int64_t>> factor(a);
        positive_definite = factor.info() == Eigen::Success;
        if (positive_definite) solution = factor.solve(b);
    } else {
        using Supernodal =
            int (*)(std::int64_t, const std::int64_t*, const std::int64_t*, const double*, const double*, double*);
        static const auto supernodal = reinterpret_cast<Supernodal>(
            module_function("cholmod", "gls_cholmod_solve", "direct solves of surfaces (CHOLMOD), --solver direct"));
        positive_definite =
            supernodal(n, a.outerIndexPtr(), a.innerIndexPtr(), a.valuePtr(), b.data(), solution.data()) == 0;
    }
    if (!positive_definite) throw SolverError("direct solve: the GLS matrix is not positive definite");
    x.resize(3 * n);
    for (std::int64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) x[3 * i + c] = solution(i, c);
    const Eigen::MatrixX3d residual = b - a.selfadjointView<Eigen::Lower>() * solution;
    report.residual = b.norm() > 0 ? residual.norm() / b.norm() : 0.0;
    return report;
}

}  // namespace gls
