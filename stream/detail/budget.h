// gls stream, internal: every share of the memory budget the out-of-core passes use, in one
// place, so that what they hold together stays within the budget.
#pragma once

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <set>

#include "../../solve/gls.h"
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
    /// Resident bytes of a patch: while it is read, per vertex routed to it (its record,
    /// position, faces, incidences and index); while it is solved, per vertex within its
    /// halo's rings (the region) by the solver's needs, and per routed vertex still held (its
    /// record and ring). Fitted to gls solve-patches' peaks (less the process's 32 MiB) with
    /// two patches in flight, against the largest patch's region and routed vertices: tori of
    /// 5M and 20M vertices at lambda 0.05 (340-470 per region vertex), at 0.01 with IC(0)
    /// (790-870), cubes of 1M and 5M vertices with creases (550-780).
    static constexpr std::uint64_t jacobi_region_bytes = 500, incomplete_cholesky_region_bytes = 900,
                                   crease_region_bytes = 800, routed_read_bytes = 160, routed_held_bytes = 40;

    /// From the whole process's budget (working_budget(): less the fixed overhead), for
    /// patches solved with `smooth`.
    WorkBudget(std::uint64_t process_budget, const SmoothOptions& smooth)
        : bytes_(working_budget(process_budget)),
          region_bytes_(smooth.smooth_creases              ? crease_region_bytes
                        : uses_incomplete_cholesky(smooth) ? incomplete_cholesky_region_bytes
                                                           : jacobi_region_bytes) {}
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
    /// Largest default core, before its halo is known: two patches of that many vertices in
    /// flight, between 1000 and 2M (past that the halo's share is a few percent, and a patch
    /// still finishes often enough for progress and resuming).
    std::uint64_t default_patch_cap() const {
        return std::clamp<std::uint64_t>(patch_share() / (2 * (region_bytes_ + routed_held_bytes)), 1000, 2000000);
    }
    /// A patch's resident bytes, read or solved: `region` vertices within its halo's rings,
    /// `routed` copied to it (core and halo).
    std::uint64_t patch_bytes(std::uint64_t region, std::uint64_t routed) const {
        return std::max(routed_read_bytes * routed, region_bytes_ * region + routed_held_bytes * routed);
    }
    /// patch_bytes() as planned before the region is known, for a core of `core` vertices
    /// with `rings` halo rings and `routed` vertices: the region taken as (sqrt(core) + 3.5
    /// rings)^2, at most `routed`. Measured on tori of 1M-20M vertices and cubes, cores of
    /// 1000-322k vertices: 3.2-3.9 in place of 3.5 at 22 rings, once 4.9; 2.8-3.75 at 48 and
    /// 57 (a disc would be sqrt(3)). A patch that needs more waits for room (PatchMemory).
    std::uint64_t planned_patch_bytes(std::uint64_t core, int rings, std::uint64_t routed) const {
        const double side = std::sqrt(static_cast<double>(core)) + 3.5 * rings;
        return patch_bytes(std::min(routed, static_cast<std::uint64_t>(side * side)), routed);
    }
    /// What the patches in flight share: all but the previous pass's caches.
    std::uint64_t patch_share() const { return bytes_ - bytes_ / 16; }
    /// Whether two patches of at most `patch_bytes` each fit in flight.
    bool fits_two_patches(std::uint64_t patch_bytes) const { return 2 * patch_bytes <= patch_share(); }
    /// Patches solved at once, the largest of `patch_bytes`: as many as the budget holds, at
    /// least 1, at most `threads`.
    int patches_in_flight(std::uint64_t patch_bytes, int threads) const {
        return static_cast<int>(std::clamp<std::uint64_t>(patch_share() / std::max<std::uint64_t>(1, patch_bytes), 1,
                                                          static_cast<std::uint64_t>(threads)));
    }
    /// Each solving thread's block cache of the previous pass's positions: a sixteenth shared.
    std::uint64_t previous_cache(int in_flight) const { return bytes_ / 16 / static_cast<std::uint64_t>(in_flight); }
    /// Vertices blended at once: 57 bytes each (sums, weights, held positions and flags) in a quarter.
    std::uint64_t blend_range() const { return std::max<std::uint64_t>(1, bytes_ / 4 / 57); }
    /// Vertices whose normals are summed at once: 24 bytes each in a quarter.
    std::uint64_t normals_range() const { return std::max<std::uint64_t>(1, bytes_ / 4 / 24); }

private:
    std::uint64_t bytes_, region_bytes_;
};

/// The bytes the patches in flight hold, within a limit. A patch is admitted once its bytes
/// fit beside the others' (or nothing else is held), and may then grow to what it turns out to
/// need once there is room. The oldest in flight grows past the limit only when every other
/// patch waits to grow too, so that patches never wait for each other.
class PatchMemory {
public:
    explicit PatchMemory(std::uint64_t limit) : limit_(limit) {}
    /// Waits for room for `bytes`; returns the patch's ticket.
    std::uint64_t admit(std::uint64_t bytes) {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return held_ == 0 || held_ + bytes <= limit_; });
        held_ += bytes;
        active_.insert(next_);
        return next_++;
    }
    /// The patch of `ticket`, holding `from` bytes, holds `to`.
    void resize(std::uint64_t ticket, std::uint64_t from, std::uint64_t to) {
        std::unique_lock<std::mutex> lock(mutex_);
        if (to > from) {
            ++waiting_;
            changed_.notify_all();  // an oldest patch waiting on this one may go on now
            changed_.wait(lock, [&] {
                return held_ + (to - from) <= limit_ || (*active_.begin() == ticket && waiting_ == active_.size());
            });
            --waiting_;
        }
        held_ = held_ + to - from;
        lock.unlock();
        changed_.notify_all();
    }
    std::uint64_t held() const {
        const std::lock_guard<std::mutex> lock(mutex_);
        return held_;
    }
    /// The patch of `ticket` ends, holding `bytes`.
    void release(std::uint64_t ticket, std::uint64_t bytes) {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            held_ -= std::min(bytes, held_);
            active_.erase(ticket);
        }
        changed_.notify_all();
    }

private:
    std::uint64_t limit_, held_ = 0, next_ = 0, waiting_ = 0;
    std::set<std::uint64_t> active_;
    mutable std::mutex mutex_;
    std::condition_variable changed_;
};

}  // namespace gls::stream_detail
