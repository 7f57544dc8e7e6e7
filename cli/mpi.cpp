// MpiSession over Open MPI (module mpi, mpi_module.cpp, loaded only under an MPI launcher), or
// a single-rank stand-in when gls is built without MPI.
#include "mpi.h"

#include <cstdlib>

#include "core/module.h"

namespace gls {
namespace {

template <typename Function>
Function mpi_function(const char* symbol) {
    return reinterpret_cast<Function>(module_function("mpi", symbol, "runs under mpirun (Open MPI)"));
}

}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
#ifdef GLS_MPI
    if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMIX_RANK") && !std::getenv("PMI_RANK")) return;
    const auto init = mpi_function<void (*)(int*, char***, int*, int*)>("gls_mpi_init");
    finalize_ = mpi_function<void (*)()>("gls_mpi_finalize");
    all_ = mpi_function<int (*)(int)>("gls_mpi_all");
    broadcast_ = mpi_function<void (*)(std::string*)>("gls_mpi_broadcast");
    init(&argc, &argv, &rank_, &size_);
    active_ = true;
#else
    (void)argc;
    (void)argv;
#endif
}

MpiSession::~MpiSession() {
    if (active_) finalize_();
}

bool MpiSession::all(bool ok) const { return active_ ? all_(ok ? 1 : 0) != 0 : ok; }

std::string MpiSession::broadcast(const std::string& text) const {
    if (!active_) return text;
    std::string copy = text;
    broadcast_(&copy);
    return copy;
}

}  // namespace gls
