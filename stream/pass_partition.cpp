// gls stream, partition and route passes: positions.bin counted into a sparse voxel grid and
// bisected into patches, then every vertex and face copied to each patch whose halo may hold
// it. The halo is loaded by distance: a vertex within R + 1 rings of a core is within R + 1
// edge lengths of it, so routing by (R + 2) edge lengths loads every ring exactly; edges over
// 3x the mean length are not allowed for in that bound, and a vertex whose neighbourhood
// falls outside what was loaded is held like the rim (reported as truncated).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

namespace {

// Patches of at most `cap` vertices: at least 4, an even number, so that two threads finish
// together.
std::uint64_t patch_vertices_below(std::uint64_t n, std::uint64_t cap) {
    std::uint64_t count = std::max<std::uint64_t>((n + cap - 1) / cap, 4);
    count += count % 2;
    return std::max<std::uint64_t>(1000, (n + count - 1) / count);
}

// The first default patch size: as large as the budget allows two in flight before their
// halos are counted (the halo costs less: on a 1M torus 10 patches solve 1.39M region
// vertices, 2 patches 1.08M), up to 2M (staged: 200k, so that a shard fits a small task
// whatever machine partitioned).
std::uint64_t first_patch_vertices(std::uint64_t n, const WorkBudget& budget, bool staged) {
    return patch_vertices_below(
        n, std::min(budget.default_patch_cap(), staged ? staged_patch_cap : std::uint64_t{2000000}));
}

// The largest patch's planned bytes (WorkBudget::planned_patch_bytes()), `partition` split
// into patches of `size` vertices with halos of `rings` set.
std::uint64_t largest_patch_bytes(const SpatialPartition& partition, std::uint64_t size, int rings,
                                  const WorkBudget& budget) {
    std::uint64_t largest = 0;
    for (const std::uint64_t routed : partition.routed_per_patch())
        largest = std::max(largest, budget.planned_patch_bytes(size, rings, routed));
    return largest;
}

struct Split {
    std::uint64_t patch_vertices;
    std::uint32_t patches;
    std::uint64_t largest_bytes;
    std::uint64_t too_large;  // the least size tried whose patches did not fit (or the first)
};

// Splits `partition` into patches of `first` vertices, with halos of `margin`. Unless the size
// is `given`, smaller ones follow until two of the largest patch fit in flight: halved until
// two fit (the halo's share grows as the core shrinks), then the largest size between that
// and the last that did not, in three bisections. Never from the thread count, as the output
// must not depend on it.
Split split_patches(SpatialPartition& partition, std::uint64_t n, std::uint64_t first, bool given, int rings,
                    double margin, const WorkBudget& budget) {
    auto attempt = [&](std::uint64_t size) {
        const std::uint32_t patches = partition.split(size);
        partition.set_halo(margin);
        return Split{size, patches, largest_patch_bytes(partition, size, rings, budget), 0};
    };
    auto fits = [&](const Split& split) { return budget.fits_two_patches(split.largest_bytes); };
    Split tried = attempt(first);
    std::uint64_t too_large = first;
    while (!given && !fits(tried) && tried.patch_vertices > 1000) {
        too_large = tried.patch_vertices;
        tried = attempt(patch_vertices_below(n, std::max<std::uint64_t>(1000, too_large / 2)));
    }
    tried.too_large = too_large;
    if (given || !fits(tried) || too_large == tried.patch_vertices) return tried;
    Split best = tried;
    for (int step = 0; step < 3; ++step) {
        const auto middle = patch_vertices_below(
            n, static_cast<std::uint64_t>(std::sqrt(static_cast<double>(best.patch_vertices) * too_large)));
        if (middle <= best.patch_vertices || middle >= too_large) break;
        tried = attempt(middle);
        if (fits(tried)) best = tried;
        else too_large = middle;
    }
    // The partition holds the last split tried.
    if (tried.patch_vertices != best.patch_vertices) best = attempt(best.patch_vertices);
    best.too_large = too_large;
    return best;
}

// The patches' vertex and face copies (each face about as often as its corners), the results
// and blended positions of two passes (blend zones overlap less than halos; older passes are
// deleted) and the normals; with the files of the read pass still there.
std::uint64_t disk_estimate(const InputScan& scan, const SpatialPartition& partition, int passes) {
    const double copies = static_cast<double>(partition.routed_vertices());
    const double share = scan.vertices ? copies / static_cast<double>(scan.vertices) : 1.0;
    const double corners =
        scan.polygons ? static_cast<double>(scan.sides.count) / static_cast<double>(scan.polygons) : 3.0;
    const double face_words = (scan.triangles_only() ? 0.0 : 1.0) + corners;  // Settings::triangle_records
    const double vertices = static_cast<double>(scan.vertices), faces = static_cast<double>(scan.polygons);
    return static_cast<std::uint64_t>(
        32.0 * vertices + copies * sizeof(VertexRecord) + share * faces * 4.0 * face_words +
        std::min(passes, 2) * vertices * (std::min(share, 2.0) * sizeof(ResultRecord) + 24.0) + 24.0 * vertices);
}

// Vertices to patches/P.vtx (flagged home in their own patch), and each vertex's voxel to
// voxels.bin for the faces.
void route_vertices(const InputScan& scan, const WorkDirectory& work, SpatialPartition& partition,
                    const Settings& settings, const WorkBudget& budget, const StreamOptions& options) {
    const std::uint64_t n = scan.vertices;
    const std::uint32_t files = scan.confidence ? 2 : 1;
    Buckets vertex_buckets(work.file("patches"), "vtx", settings.patches, budget.bucket_bytes(settings.patches, files));
    SequentialValues positions(work.file("positions.bin"));
    FileWriter voxels(work.file("voxels.bin"));
    SequentialFlags flags(work.file("flags.bin"), scan.constrained);
    // Each routed vertex's confidence goes to patches/P.cnf, in the order of P.vtx.
    std::unique_ptr<SequentialValues> confidence;
    std::unique_ptr<Buckets> confidence_buckets;
    if (scan.confidence) {
        confidence = std::make_unique<SequentialValues>(work.file("confidence.bin"), 1);
        confidence_buckets = std::make_unique<Buckets>(work.file("patches"), "cnf", settings.patches,
                                                       budget.bucket_bytes(settings.patches, files));
    }
    std::vector<std::uint32_t> chunk_voxels;
    for (std::uint64_t first = 0; first < n; first += chunk_records) {
        const std::uint64_t count = std::min(chunk_records, n - first);
        const double* p = positions.next(count);
        const std::uint32_t* chunk_flags = flags.next(count);
        const double* chunk_confidence = confidence ? confidence->next(count) : nullptr;
        chunk_voxels.resize(count);
        for (std::uint64_t k = 0; k < count; ++k) {
            VertexRecord record{
                static_cast<std::uint32_t>(first + k), chunk_flags[k], {p[3 * k], p[3 * k + 1], p[3 * k + 2]}};
            const std::uint32_t voxel = partition.voxel_of(record.position);
            chunk_voxels[k] = voxel;
            const std::uint32_t home = partition.patch_of_voxel(voxel);
            const auto [near, near_count] = partition.near(voxel);
            for (std::size_t j = 0; j < near_count; ++j) {
                record.flags = chunk_flags[k] | (near[j] == home ? home_flag : 0);
                vertex_buckets.add(near[j], &record, sizeof record);
                if (confidence_buckets) confidence_buckets->add(near[j], &chunk_confidence[k], sizeof(double));
            }
        }
        voxels.write(chunk_voxels.data(), count * sizeof(std::uint32_t));
        report_progress(options, "route", 0.5 * static_cast<double>(first + count) / n);
    }
    vertex_buckets.finish();
    if (confidence_buckets) confidence_buckets->finish();
    voxels.close();
}

// Faces to patches/P.fac: to the union of their corners' voxel lists. A face is its corner
// count and corners, or with Settings::triangle_records its 3 corners alone.
void route_faces(const InputScan& scan, const WorkDirectory& work, const SpatialPartition& partition,
                 const Settings& settings, const WorkBudget& budget, const StreamOptions& options,
                 NoiseSampler& noise) {
    Buckets face_buckets(work.file("patches"), "fac", settings.patches, budget.bucket_bytes(settings.patches));
    VoxelCache voxels(work.file("voxels.bin"), scan.vertices, budget.voxel_cache());
    std::vector<std::uint32_t> targets, merged, record;
    std::uint64_t done = 0;
    for_each_face(scan.input, scan.face_element, scan.name, scan.vertices,
                  [&](const std::uint32_t* corners, std::uint32_t count) {
                      noise.route_face(corners, count);
                      // Corners nearly always share their voxel, and so their list.
                      std::uint32_t last_voxel = *voxels.get(corners[0]);
                      const auto [first_near, first_count] = partition.near(last_voxel);
                      targets.assign(first_near, first_near + first_count);
                      for (std::uint32_t c = 1; c < count; ++c) {
                          const std::uint32_t voxel = *voxels.get(corners[c]);
                          if (voxel == last_voxel) continue;
                          last_voxel = voxel;
                          const auto [near, near_count] = partition.near(voxel);
                          merged.clear();
                          std::set_union(targets.begin(), targets.end(), near, near + near_count,
                                         std::back_inserter(merged));
                          targets.swap(merged);
                      }
                      record.clear();
                      // The read pass counted triangles only; a changed input must not be
                      // misread as corner triples.
                      if (settings.triangle_records && count != 3)
                          throw InputError(scan.name + ": the faces changed between two reads of the input");
                      if (!settings.triangle_records) record.push_back(count);
                      record.insert(record.end(), corners, corners + count);
                      for (std::uint32_t q : targets)
                          face_buckets.add(q, record.data(), record.size() * sizeof(std::uint32_t));
                      if (++done % (1u << 20) == 0)
                          report_progress(options, "route", 0.5 + 0.5 * static_cast<double>(done) / scan.face_records);
                  });
    face_buckets.finish();
}

}  // namespace

SpatialPartition partition_pass(const InputScan& scan, const WorkDirectory& work, const StreamOptions& options,
                                Settings& settings, const WorkBudget& budget, StreamReport& report, bool staged) {
    const std::uint64_t n = scan.vertices;
    const std::uint64_t given = options.patches.patch_vertices;
    const std::uint64_t first = given ? given : first_patch_vertices(n, budget, staged);
    const auto start = std::chrono::steady_clock::now();
    report_progress(options, "partition", 0);
    const double margin = (settings.rings + 2) * std::min(scan.edge_max, 3 * scan.mean_edge());
    const double origin[3] = {0, 0, 0};
    const bool empty = scan.box.empty();
    // Voxels of about a 64th of a patch of `size`, a halo's eighth to half wide.
    auto counted = [&](std::uint64_t size) {
        SpatialPartition partition(empty ? origin : scan.box.lo, empty ? origin : scan.box.hi,
                                   std::max<std::uint64_t>(n, 1), size, margin / 8, margin / 2);
        SequentialValues positions(work.file("positions.bin"));
        for (std::uint64_t at = 0; at < n; at += chunk_records) {
            const std::uint64_t count = std::min(chunk_records, n - at);
            partition.count(positions.next(count), count);
        }
        return partition;
    };
    SpatialPartition partition = counted(first);
    Split split = split_patches(partition, n, first, given != 0, settings.rings, margin, budget);
    // Voxels sized for the first patches are too coarse for patches 8x smaller (they would be
    // a voxel or two): counted again for them, and the search made again from there.
    if (!given && split.patch_vertices * 8 < first) {
        { const SpatialPartition coarse = std::move(partition); }  // not two grids at once
        partition = counted(split.patch_vertices);
        split = split_patches(partition, n, split.too_large, false, settings.rings, margin, budget);
    }
    report.patch_vertices = split.patch_vertices;
    settings.patches = split.patches;
    settings.patch_bytes = split.largest_bytes;
    report.patches = settings.patches;
    report.partition_seconds = seconds_since(start);
    report.disk_estimate_bytes = disk_estimate(scan, partition, options.patches.passes);
    check_free_space(work, static_cast<double>(report.disk_estimate_bytes) - 32.0 * static_cast<double>(n),
                     "after partitioning");
    return partition;
}

void route_pass(const InputScan& scan, const WorkDirectory& work, SpatialPartition& partition, const Settings& settings,
                const WorkBudget& budget, const StreamOptions& options, NoiseSampler& noise) {
    report_progress(options, "route", 0);
    route_vertices(scan, work, partition, settings, budget, options);
    // Everything later reads the patches: dropped now, these pages need never reach the disk.
    work.discard("flags.bin");
    work.discard("confidence.bin");
    route_faces(scan, work, partition, settings, budget, options, noise);
    work.discard("voxels.bin");
}

}  // namespace gls::stream_detail
