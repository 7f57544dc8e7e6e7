// gls stream, solve pass: each patch loaded from its spill files, its rings found, its system
// solved with the rim held, and its contributions to the blend written atomically.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <limits>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

namespace fs = std::filesystem;

namespace {

// Global id -> index into `vertices`: open addressing, at most half full. A slot holds the id
// and the index together, so a probe reads one slot and not the vertex record.
class LocalIndex {
public:
    explicit LocalIndex(const std::vector<VertexRecord>& vertices) {
        const std::uint64_t n = vertices.size();
        while (slots_ < 2 * n) slots_ *= 2;
        while ((std::uint64_t{64} << run_bits_) < slots_) ++run_bits_;
        table_.assign(slots_, empty);
        for (std::uint64_t i = 0; i < n; ++i) {
            std::uint64_t h = slot_of(vertices[i].id);
            while (table_[h] != empty) h = (h + 1) & (slots_ - 1);
            table_[h] = std::uint64_t{vertices[i].id} << 32 | i;
        }
    }
    /// The index of `id`, or `none`.
    std::uint32_t find(std::uint32_t id) const {
        for (std::uint64_t h = slot_of(id);; h = (h + 1) & (slots_ - 1)) {
            const std::uint64_t slot = table_[h];
            if (slot == empty) return none;
            if (slot >> 32 == id) return static_cast<std::uint32_t>(slot);
        }
    }
    static constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();

private:
    static constexpr std::uint64_t empty = std::numeric_limits<std::uint64_t>::max();  // no index is 2^32 - 1
    // Runs of 64 consecutive ids share one run of slots (a scan's faces name nearby ids, so
    // the probes stay in cache); the runs are scattered by a multiplicative hash's high bits
    // (its low bits repeat for strided runs).
    std::uint64_t slot_of(std::uint32_t id) const {
        const std::uint64_t product = (std::uint64_t{id} >> 6) * 0x9e3779b97f4a7c15ull;  // wraps on purpose
        const std::uint64_t run = run_bits_ ? product >> (64 - run_bits_) : 0;
        return (run << 6 | (id & 63u)) & (slots_ - 1);
    }
    std::uint64_t slots_ = 2;
    int run_bits_ = 0;  // log2(slots_ / 64), 0 for small tables
    std::vector<std::uint64_t> table_;
};

// `region_known` is told the region's vertex count before the solve.
ResultHeader solve_patch(const std::string& directory, std::uint32_t patch, const std::string& result_path,
                         PositionCache* previous, const Boundary& boundary, const Settings& settings,
                         const std::function<void(std::uint64_t)>& region_known) {
    PatchInput input = load_patch(directory, patch, settings.triangle_records);
    VertexFaces incidence = vertex_faces(input.mesh);
    std::vector<std::uint8_t> core(input.vertices.size());
    for (std::size_t i = 0; i < core.size(); ++i) core[i] = (input.vertices[i].flags & home_flag) != 0;
    const std::vector<std::int32_t> ring = patch_rings(input.mesh, incidence, core, settings.rings + 1);
    PreviousPositions held;
    if (previous) held = [previous](std::uint32_t id) { return previous->get(id); };
    const PatchSystem system = patch_system(input, incidence, ring, boundary, held, settings);
    // Only the ids and rings of what was routed are read after this: the routed mesh goes
    // before the region's solve needs its memory.
    input.mesh = Mesh();
    std::vector<std::uint8_t>().swap(input.truncated);
    std::vector<double>().swap(input.confidence);
    std::vector<std::uint8_t>().swap(core);
    incidence = VertexFaces();
    region_known(system.region.size());

    SmoothOptions options = settings.smooth;
    options.smooth_boundaries = false;  // done for the whole scan first
    options.smooth_fan_rims = false;
    options.progress = nullptr;
    const SmoothResult solved = smooth(system.mesh, system.constraints, options);
    ResultHeader stats = system.stats;
    stats.iterations = solved.iterations;
    stats.residual = solved.residual;
    stats.region = system.region.size();
    stats.seconds = solved.assemble_seconds + solved.solve_seconds;

    const std::vector<ResultRecord> results =
        patch_contributions(input, system, ring, solved.positions, settings.blend_rings);
    OutputFile out(result_path);
    out.write(&stats, sizeof stats);
    out.write(results.data(), results.size() * sizeof(ResultRecord));
    out.commit();
    return stats;
}

}  // namespace

PatchInput load_patch(const std::string& directory, std::uint32_t patch, bool triangle_records) {
    PatchInput input;
    input.vertices = read_records<VertexRecord>(patch_path(directory, patch, "vtx"));
    const std::uint64_t n = input.vertices.size();
    input.mesh.positions.resize(3 * n);
    for (std::uint64_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) input.mesh.positions[3 * i + c] = input.vertices[i].position[c];
    input.truncated.assign(n, 0);
    input.mesh.face_offsets.push_back(0);
    const std::string confidence = patch_path(directory, patch, "cnf");
    if (fs::exists(confidence)) {
        input.confidence = read_records<double>(confidence);
        if (input.confidence.size() != n) throw IoError(confidence + ": spill file does not match its patch");
    }
    const std::string faces = patch_path(directory, patch, "fac");
    if (!fs::exists(faces)) return input;
    const LocalIndex index(input.vertices);
    const std::vector<std::uint32_t> records = read_records<std::uint32_t>(faces);
    input.mesh.face_indices.reserve(records.size());
    std::vector<std::uint32_t> local;
    for (std::size_t at = 0; at < records.size();) {
        const std::uint32_t count = triangle_records ? 3 : records[at++];
        if (count > records.size() - at) throw IoError(faces + ": spill file ends early");
        local.clear();
        for (std::uint32_t c = 0; c < count; ++c) {
            const std::uint32_t i = index.find(records[at + c]);
            if (i != LocalIndex::none) local.push_back(i);
        }
        at += count;
        if (local.size() < count) {
            for (std::uint32_t v : local) input.truncated[v] = 1;
            continue;
        }
        input.mesh.face_indices.insert(input.mesh.face_indices.end(), local.begin(), local.end());
        input.mesh.face_offsets.push_back(input.mesh.face_indices.size());
    }
    return input;
}

namespace {

// Bytes a patch holds of a PatchMemory while it lives, released when it ends.
class HeldBytes {
public:
    HeldBytes(PatchMemory& memory, std::uint64_t bytes)
        : memory_(memory), bytes_(bytes), ticket_(memory.admit(bytes)) {}
    ~HeldBytes() { memory_.release(ticket_, bytes_); }
    HeldBytes(const HeldBytes&) = delete;
    HeldBytes& operator=(const HeldBytes&) = delete;
    void resize(std::uint64_t bytes) {
        memory_.resize(ticket_, bytes_, bytes);
        bytes_ = bytes;
    }

private:
    PatchMemory& memory_;
    std::uint64_t bytes_, ticket_;
};

}  // namespace

std::uint64_t routed_vertices(const std::string& directory, std::uint32_t patch) {
    std::error_code error;
    const auto bytes = fs::file_size(patch_path(directory, patch, "vtx"), error);
    return error ? 0 : bytes / sizeof(VertexRecord);
}

void solve_pass(const Manifest& manifest, const WorkDirectory& work, int pass,
                const std::vector<std::uint32_t>& patches, const WorkBudget& budget, const StreamOptions& options,
                StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    const std::string pass_directory = work.file("pass" + std::to_string(pass));
    fs::create_directories(pass_directory);
    const std::string previous = work.file("positions-" + std::to_string(pass - 1) + ".bin");
    if (pass > 1 && !fs::exists(previous))
        throw InputError(work.path() + ": pass " + std::to_string(pass - 1) + " is not blended yet (no " + previous +
                         ")");
    const Boundary boundary = load_boundary(work.file("boundary.bin"));
    const int threads = std::max(1, omp_get_max_threads());
    const std::string patch_directory = work.file("patches");
    // As many in flight as the largest patch allows, and no more than there are patches: a
    // thread given none would leave its share of the threads idle (one patch of a 1M CAD
    // plate took 2.2x as long on 2 threads).
    const int in_flight = static_cast<int>(std::min<std::uint64_t>(
        static_cast<std::uint64_t>(budget.patches_in_flight(manifest.settings.patch_bytes, threads)),
        std::max<std::uint64_t>(patches.size(), 1)));
    std::uint64_t done = 0;
    // Fewer patches in flight than threads (large patches, a tight budget): the rest of the
    // threads work inside each patch's solve. The process's nesting level is put back after.
    struct NestedLevels {
        int saved = omp_get_max_active_levels();
        NestedLevels() { omp_set_max_active_levels(std::max(saved, 2)); }
        ~NestedLevels() { omp_set_max_active_levels(saved); }
        NestedLevels(const NestedLevels&) = delete;
        NestedLevels& operator=(const NestedLevels&) = delete;
    } nested;
    Settings settings = manifest.settings;
    settings.smooth.weights = weights_used(manifest);
    report_progress(options, "solve", 0);  // the phase starts now, not when a patch is done
    PatchMemory memory(budget.patch_share());
    FirstError error;
#pragma omp parallel num_threads(in_flight)
    {
        omp_set_num_threads(std::max(1, threads / in_flight));
        std::unique_ptr<PositionCache> cache;
        if (pass > 1)
            error.run([&] {
                cache = std::make_unique<PositionCache>(previous, manifest.vertices, budget.previous_cache(in_flight));
            });
#pragma omp for schedule(dynamic, 1)
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(patches.size()); ++k)
            error.run([&] {
                const std::uint32_t patch = patches[k];
                const std::string result = patch_path(pass_directory, patch, "res");
                if (!fs::exists(result)) {
                    // Held from before the patch is read as the partition planned it, then as
                    // its region needs.
                    const std::uint64_t routed = routed_vertices(patch_directory, patch);
                    HeldBytes held(memory, budget.planned_patch_bytes(manifest.patch_vertices, settings.rings, routed));
                    solve_patch(patch_directory, patch, result, cache.get(), boundary, settings,
                                [&](std::uint64_t region) { held.resize(budget.patch_bytes(region, routed)); });
                }
#pragma omp critical(gls_patch_progress)
                report_progress(options, "solve", static_cast<double>(++done) / static_cast<double>(patches.size()));
            });
    }
    error.rethrow();
    report.solve_seconds += seconds_since(start);
}

}  // namespace gls::stream_detail
