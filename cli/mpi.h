// The MPI form of `gls smooth`: the ranks as the run layer's process group
// (smooth_file_in_group(): rank 0 partitions into a work directory on a file system all ranks
// share, every rank solves its shard of each pass, rank 0 blends and writes). The library
// knows nothing of MPI. Built only with Open MPI found (GLS_MPI); otherwise a single-rank
// stand-in. Open MPI itself is in module mpi, so that runs without a launcher never load it.
#pragma once

#include <string>

#include "run/run.h"

namespace gls {

class MpiSession : public ProcessGroup {
public:
    /// Initialises MPI when the process was started by an MPI launcher (mpirun sets
    /// OMPI_COMM_WORLD_SIZE or PMIX_RANK); otherwise rank 0 of 1 with no MPI calls.
    MpiSession(int& argc, char**& argv);
    ~MpiSession() override;
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    int rank() const override { return rank_; }
    int size() const override { return size_; }
    bool all(bool ok) const override;
    std::string broadcast(const std::string& text) const override;

private:
    int rank_ = 0, size_ = 1;
    bool active_ = false;
    // Open MPI's calls, from module mpi once a launcher started the process.
    void (*finalize_)() = nullptr;
    int (*all_)(int) = nullptr;
    void (*broadcast_)(std::string*) = nullptr;
};

}  // namespace gls
