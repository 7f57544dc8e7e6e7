// Reference solver: sparse Cholesky (CHOLMOD, through Eigen's CholmodSupport). CHOLMOD picks
// the method from the pattern: supernodal on a surface, the paper's TAUCS family; simplicial
// LDL^T on the chains of held curves, 3x faster there (their supernodes are too small for BLAS).
#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

#include "gls.h"

namespace gls {

SolveReport solve_direct(const SparseMatrix& m, const std::vector<double>& rhs, std::vector<double>& x) {
    using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, SuiteSparse_long>;
    const auto n = static_cast<SuiteSparse_long>(m.rows);
    SolveReport report;
    if (n == 0) return report;
    // The matrix is symmetric, so its compressed rows are its compressed columns.
    Matrix a(n, n);
    a.resizeNonZeros(static_cast<SuiteSparse_long>(m.values.size()));
    std::copy(m.row_offsets.begin(), m.row_offsets.end(), a.outerIndexPtr());
    std::copy(m.columns.begin(), m.columns.end(), a.innerIndexPtr());
    std::copy(m.values.begin(), m.values.end(), a.valuePtr());
    Eigen::CholmodDecomposition<Matrix, Eigen::Lower> factor(a);
    if (factor.info() != Eigen::Success) throw SolverError("direct solve: the GLS matrix is not positive definite");
    Eigen::MatrixX3d b(n, 3);
    for (SuiteSparse_long i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) b(i, c) = rhs[3 * i + c];
    const Eigen::MatrixX3d solution = factor.solve(b);
    x.resize(3 * n);
    for (SuiteSparse_long i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) x[3 * i + c] = solution(i, c);
    const Eigen::MatrixX3d residual = b - a.selfadjointView<Eigen::Lower>() * solution;
    report.residual = b.norm() > 0 ? residual.norm() / b.norm() : 0.0;
    return report;
}

}  // namespace gls
