// Reference solver: sparse Cholesky of the assembled system. On a surface CHOLMOD's supernodal
// LL^T, the paper's TAUCS family; on the chains of held curves (about 5 entries a row, against
// about 19 on a surface) Eigen's simplicial LL^T, 3x faster there: their supernodes are too
// small for BLAS. Both stop at a pivot <= 0, so a matrix that is not positive definite is refused.
#include <Eigen/CholmodSupport>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "gls.h"

namespace gls {
namespace {

using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, SuiteSparse_long>;

template <typename Factor>
Eigen::MatrixX3d solve_factored(const Matrix& a, const Eigen::MatrixX3d& b) {
    const Factor factor(a);
    if (factor.info() != Eigen::Success) throw SolverError("direct solve: the GLS matrix is not positive definite");
    return factor.solve(b);
}

}  // namespace

SolveReport solve_direct(const SparseMatrix& m, const std::vector<double>& rhs, std::vector<double>& x) {
    const auto n = static_cast<SuiteSparse_long>(m.rows);
    SolveReport report;
    if (n == 0) return report;
    // The matrix is symmetric, so its compressed rows are its compressed columns.
    Matrix a(n, n);
    a.resizeNonZeros(static_cast<SuiteSparse_long>(m.values.size()));
    std::copy(m.row_offsets.begin(), m.row_offsets.end(), a.outerIndexPtr());
    std::copy(m.columns.begin(), m.columns.end(), a.innerIndexPtr());
    std::copy(m.values.begin(), m.values.end(), a.valuePtr());
    Eigen::MatrixX3d b(n, 3);
    for (SuiteSparse_long i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) b(i, c) = rhs[3 * i + c];
    std::uint64_t longest = 0;
    for (std::uint64_t i = 0; i < m.rows; ++i) longest = std::max(longest, m.row_offsets[i + 1] - m.row_offsets[i]);
    const bool chains = longest <= direct_chain_entries;
    const Eigen::MatrixX3d solution =
        chains ? solve_factored<Eigen::SimplicialLLT<Matrix, Eigen::Lower, Eigen::AMDOrdering<SuiteSparse_long>>>(a, b)
               : solve_factored<Eigen::CholmodSupernodalLLT<Matrix, Eigen::Lower>>(a, b);
    x.resize(3 * n);
    for (SuiteSparse_long i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) x[3 * i + c] = solution(i, c);
    const Eigen::MatrixX3d residual = b - a.selfadjointView<Eigen::Lower>() * solution;
    report.residual = b.norm() > 0 ? residual.norm() / b.norm() : 0.0;
    return report;
}

}  // namespace gls
