// gls stream, internal: every share of the memory budget the out-of-core passes use, in one
// place, so that what they hold together stays within the budget.
#pragma once

#include <algorithm>
#include <cstdint>

#include "../memory.h"

namespace gls::stream_detail {

/// Largest default patch core of a staged run (gls partition): its shards may run in tasks
/// of about 1 GB whatever machine partitioned.
constexpr std::uint64_t staged_patch_cap = 200000;

/// Full routing buffers a Buckets queues for its writing thread (a WriteBehind), which holds
/// two more: writer_bucket_buffers besides the patches' buffers.
constexpr std::size_t queued_bucket_buffers = 4;
constexpr std::size_t writer_bucket_buffers = queued_bucket_buffers + 2;

class WorkBudget {
public:
    /// Resident bytes per core vertex of a patch being solved (its halo, mesh, solver and
    /// IC(0) factor included), measured; with creases 4x (their 57-ring halo, face rings,
    /// guides and filtered normals): the 1M cube peaked at 409 MiB under 256M with the plain
    /// figure, at 245 MiB with this one (266 MiB under 512M).
    static constexpr std::uint64_t patch_bytes_per_vertex = 3000, crease_patch_bytes_per_vertex = 12000;

    /// From the whole process's budget (working_budget(): less the fixed overhead); `creases`
    /// as SmoothOptions::smooth_creases.
    explicit WorkBudget(std::uint64_t process_budget, bool creases = false)
        : bytes_(working_budget(process_budget)),
          patch_bytes_(creases ? crease_patch_bytes_per_vertex : patch_bytes_per_vertex) {}
    std::uint64_t bytes() const { return bytes_; }

    /// Block cache of positions (read pass edge lengths, normals pass corners): an eighth.
    std::uint64_t position_cache() const { return bytes_ / 8; }
    /// Block cache of vertex voxels while faces are routed: an eighth.
    std::uint64_t voxel_cache() const { return bytes_ / 8; }
    /// Each patch's routing buffer: an eighth shared by the patches, the buffers each
    /// Buckets holds for its writing thread, and the `files` spill files written at once per
    /// patch (vertices, and their confidences), at most 1 MiB.
    std::size_t bucket_bytes(std::uint32_t patches, std::uint32_t files = 1) const {
        const std::uint64_t buffers = std::uint64_t{patches} + writer_bucket_buffers;
        return static_cast<std::size_t>(
            std::min<std::uint64_t>(1u << 20, bytes_ / 8 / buffers / std::max<std::uint32_t>(1, files)));
    }
    /// Largest default core: two patches in flight, between 1000 and 2M vertices (past that
    /// the halo's share is a few percent, and a patch still finishes often enough for progress
    /// and resuming).
    std::uint64_t default_patch_cap() const {
        return std::clamp<std::uint64_t>(bytes_ / (2 * patch_bytes_), 1000, 2000000);
    }
    /// Patches solved at once: as many as the budget holds, at most `threads`.
    int patches_in_flight(std::uint64_t patch_vertices, int threads) const {
        return static_cast<int>(
            std::clamp<std::uint64_t>(bytes_ / (patch_bytes_ * std::max<std::uint64_t>(1, patch_vertices)), 1,
                                      static_cast<std::uint64_t>(threads)));
    }
    /// Each solving thread's block cache of the previous pass's positions: a sixteenth shared.
    std::uint64_t previous_cache(int in_flight) const { return bytes_ / 16 / static_cast<std::uint64_t>(in_flight); }
    /// Vertices blended at once: 57 bytes each (sums, weights, held positions and flags) in a quarter.
    std::uint64_t blend_range() const { return std::max<std::uint64_t>(1, bytes_ / 4 / 57); }
    /// Vertices whose normals are summed at once: 24 bytes each in a quarter.
    std::uint64_t normals_range() const { return std::max<std::uint64_t>(1, bytes_ / 4 / 24); }

private:
    std::uint64_t bytes_;
    std::uint64_t patch_bytes_;
};

}  // namespace gls::stream_detail
