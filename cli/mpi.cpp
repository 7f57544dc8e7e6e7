// MpiSession over Open MPI, or a single-rank stand-in when gls is built without MPI.
#include "mpi.h"

#include <cstdlib>
#include <vector>

#ifdef GLS_MPI
#include <mpi.h>
#endif

namespace gls {

MpiSession::MpiSession(int& argc, char**& argv) {
#ifdef GLS_MPI
    if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMIX_RANK") && !std::getenv("PMI_RANK")) return;
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    active_ = true;
#else
    (void)argc;
    (void)argv;
#endif
}

MpiSession::~MpiSession() {
#ifdef GLS_MPI
    if (active_) MPI_Finalize();
#endif
}

bool MpiSession::all(bool ok) const {
#ifdef GLS_MPI
    if (active_) {
        int mine = ok ? 1 : 0, every = 0;
        MPI_Allreduce(&mine, &every, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
        return every != 0;
    }
#endif
    return ok;
}

std::string MpiSession::broadcast(const std::string& text) const {
#ifdef GLS_MPI
    if (active_) {
        unsigned long long size = text.size();
        MPI_Bcast(&size, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
        std::vector<char> bytes(text.begin(), text.end());
        bytes.resize(size);
        MPI_Bcast(bytes.data(), static_cast<int>(size), MPI_CHAR, 0, MPI_COMM_WORLD);
        return std::string(bytes.begin(), bytes.end());
    }
#endif
    return text;
}

}  // namespace gls
