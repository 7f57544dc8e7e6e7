// CHOLMOD's supernodal sparse Cholesky (module libgls-cholmod.so, see core/module.h; direct.cpp
// has the rest). Paper: Y. Chen, T. A. Davis, W. W. Hager, S. Rajamanickam, "Algorithm 887:
// CHOLMOD, Supernodal Sparse Cholesky Factorization and Update/Downdate", ACM TOMS 35(3), 2008.
// A module because CHOLMOD brings METIS, LAPACK, BLAS and Fortran's runtime: linked into every
// program they would cost each start their loading, and only direct solves of surfaces use them.
#include <cstdint>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

// Solves A x = b for the symmetric `n` x `n` matrix A, compressed columns (offsets, rows,
// values; the lower triangle is read) and 3 right-hand sides (`b` and `x` column-major, n x 3).
// Returns 0, or 1 if A is not positive definite.
extern "C" int gls_cholmod_solve(std::int64_t n, const std::int64_t* offsets, const std::int64_t* rows,
                                 const double* values, const double* b, double* x) {
    using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, SuiteSparse_long>;
    static_assert(sizeof(SuiteSparse_long) == sizeof(std::int64_t), "CHOLMOD's long indices are 64-bit");
    const Matrix a = Eigen::Map<const Matrix>(n, n, offsets[n], reinterpret_cast<const SuiteSparse_long*>(offsets),
                                              reinterpret_cast<const SuiteSparse_long*>(rows), values);
    const Eigen::CholmodSupernodalLLT<Matrix, Eigen::Lower> factor(a);
    if (factor.info() != Eigen::Success) return 1;
    Eigen::Map<Eigen::MatrixX3d>(x, n, 3) = factor.solve(Eigen::Map<const Eigen::MatrixX3d>(b, n, 3));
    return 0;
}
