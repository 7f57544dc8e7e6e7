// Open MPI behind MpiSession (module libgls-mpi.so, see core/module.h; mpi.cpp has the rest).
// A module because Open MPI's libraries (hwloc, libevent, PMIx, udev) would otherwise be
// loaded at every start of gls, though only runs under an MPI launcher use them.
#include <mpi.h>

#include <string>
#include <vector>

extern "C" void gls_mpi_init(int* argc, char*** argv, int* rank, int* size) {
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
}

extern "C" void gls_mpi_finalize() { MPI_Finalize(); }

// 1 if `ok` is 1 on every rank.
extern "C" int gls_mpi_all(int ok) {
    int every = 0;
    MPI_Allreduce(&ok, &every, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
    return every;
}

// Rank 0's `text` on every rank.
extern "C" void gls_mpi_broadcast(std::string* text) {
    unsigned long long size = text->size();
    MPI_Bcast(&size, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
    std::vector<char> bytes(text->begin(), text->end());
    bytes.resize(size);
    MPI_Bcast(bytes.data(), static_cast<int>(size), MPI_CHAR, 0, MPI_COMM_WORLD);
    text->assign(bytes.begin(), bytes.end());
}
