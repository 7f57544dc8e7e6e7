// The MPI form of `gls smooth`: rank 0 partitions into a work directory on a file system all
// ranks share, every rank solves its shard of each pass, rank 0 blends and writes. The
// library knows nothing of MPI; this drives its staged functions (stream/stream.h). Built
// only with Open MPI found (GLS_MPI); otherwise a single-rank stand-in.
#pragma once

#include <string>

namespace gls {

class MpiSession {
public:
    /// Initialises MPI when the process was started by an MPI launcher (mpirun sets
    /// OMPI_COMM_WORLD_SIZE or PMIX_RANK); otherwise rank 0 of 1 with no MPI calls.
    MpiSession(int& argc, char**& argv);
    ~MpiSession();
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    int rank() const { return rank_; }
    int size() const { return size_; }
    /// True on every rank if `ok` is true on every rank (a barrier).
    bool all(bool ok) const;
    /// Rank 0's `text` on every rank.
    std::string broadcast(const std::string& text) const;

private:
    int rank_ = 0, size_ = 1;
    bool active_ = false;
};

}  // namespace gls
