// Sparse-grid vertex counts and recursive coordinate bisection: module libgls-vdb.so (see
// core/module.h), with the "8" test shape the only code of gls that uses OpenVDB.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <openvdb/openvdb.h>

#include "core/error.h"
#include "detail/grid.h"

namespace gls {

namespace {

struct Voxel {
    openvdb::Coord at;
    std::int64_t count;
};

// Splits voxels[first, last) into `parts` patches numbered from `next`.
void bisect(std::vector<Voxel>& voxels, std::size_t first, std::size_t last, std::uint32_t parts, std::uint32_t& next,
            openvdb::Int32Grid::Accessor& out) {
    if (parts <= 1 || last - first <= 1) {
        for (std::size_t i = first; i < last; ++i) out.setValue(voxels[i].at, static_cast<std::int32_t>(next));
        ++next;
        return;
    }
    openvdb::Coord lo = voxels[first].at, hi = lo;
    for (std::size_t i = first; i < last; ++i) {
        lo.minComponent(voxels[i].at);
        hi.maxComponent(voxels[i].at);
    }
    const openvdb::Coord extent = hi - lo;
    const int axis = extent[0] >= extent[1] && extent[0] >= extent[2] ? 0 : extent[1] >= extent[2] ? 1 : 2;
    std::sort(voxels.begin() + first, voxels.begin() + last, [axis](const Voxel& a, const Voxel& b) {
        if (a.at[axis] != b.at[axis]) return a.at[axis] < b.at[axis];
        return a.at < b.at;
    });
    std::int64_t total = 0;
    for (std::size_t i = first; i < last; ++i) total += voxels[i].count;
    const std::uint32_t left_parts = parts / 2;
    const double left_share = static_cast<double>(left_parts) / parts;
    std::int64_t running = 0;
    std::size_t cut = first;
    while (cut < last - 1 && static_cast<double>(running + voxels[cut].count) <= left_share * total)
        running += voxels[cut++].count;
    if (cut == first) cut = first + 1;
    bisect(voxels, first, cut, left_parts, next, out);
    bisect(voxels, cut, last, parts - left_parts, next, out);
}

class VdbGrid final : public detail::PartitionGrid {
public:
    VdbGrid(const double lo[3], const double hi[3], std::uint64_t vertex_count, std::uint64_t patch_vertices,
            double min_voxel, double max_voxel);
    void count(const double* positions, std::uint64_t n) override;
    std::uint32_t split(std::uint64_t patch_vertices) override;
    double voxel_size() const override { return voxel_width; }
    void set_halo(double margin) override;
    std::uint32_t voxel_of(const double* position) override;
    std::uint32_t patch_of_voxel(std::uint32_t voxel) const override { return voxel_patch[voxel]; }
    std::pair<const std::uint32_t*, std::size_t> near(std::uint32_t voxel) const override;
    std::vector<std::uint64_t> routed_per_patch() const override;

private:
    openvdb::Int64Grid::Ptr counts;
    openvdb::Int32Grid::Ptr patch_grid;
    openvdb::Int32Grid::Ptr near_index;  // voxel -> its list in near_offsets
    std::unique_ptr<openvdb::Int32Grid::ConstAccessor> lookup;
    std::vector<std::uint32_t> voxel_patch;
    std::vector<std::uint64_t> near_offsets;
    std::vector<std::uint32_t> near_patches;
    std::uint32_t patch_count = 0;
    double origin[3];
    double voxel_width;

    openvdb::Coord coord(const double* p) const {
        return openvdb::Coord(static_cast<int>(std::floor((p[0] - origin[0]) / voxel_width)),
                              static_cast<int>(std::floor((p[1] - origin[1]) / voxel_width)),
                              static_cast<int>(std::floor((p[2] - origin[2]) / voxel_width)));
    }
};

}  // namespace

VdbGrid::VdbGrid(const double lo[3], const double hi[3], std::uint64_t vertex_count, std::uint64_t patch_vertices,
                 double min_voxel, double max_voxel) {
    openvdb::initialize();
    if (patch_vertices == 0) throw InputError("patch size must be at least 1 vertex");
    double diagonal2 = 0;
    for (int c = 0; c < 3; ++c) {
        origin[c] = lo[c];
        diagonal2 += (hi[c] - lo[c]) * (hi[c] - lo[c]);
    }
    // Aim at about 1/64 of a patch per occupied voxel, taking the surface area as about the
    // squared diagonal; the split works for any ratio, this only sets its granularity.
    const double per_voxel = std::max(1.0, static_cast<double>(patch_vertices) / 64.0);
    const double voxel =
        std::sqrt(diagonal2 * per_voxel / static_cast<double>(std::max<std::uint64_t>(1, vertex_count)));
    voxel_width = voxel > 0 && std::isfinite(voxel) ? voxel : 1.0;
    if (max_voxel > 0 && std::isfinite(max_voxel)) voxel_width = std::min(voxel_width, max_voxel);
    if (min_voxel > 0 && std::isfinite(min_voxel)) voxel_width = std::max(voxel_width, min_voxel);
    // Coordinates must fit OpenVDB's 32-bit voxel indices.
    voxel_width = std::max(voxel_width, std::sqrt(diagonal2) / 1e9);
    counts = openvdb::Int64Grid::create(0);
    patch_grid = openvdb::Int32Grid::create(-1);
}

void VdbGrid::count(const double* positions, std::uint64_t n) {
    auto accessor = counts->getAccessor();
    for (std::uint64_t v = 0; v < n; ++v) {
        const openvdb::Coord at = coord(positions + 3 * v);
        accessor.setValue(at, accessor.getValue(at) + 1);
    }
}

std::uint32_t VdbGrid::split(std::uint64_t patch_vertices) {
    if (patch_vertices == 0) throw InputError("patch size must be at least 1 vertex");
    std::vector<Voxel> voxels;
    std::int64_t total = 0;
    for (auto it = counts->cbeginValueOn(); it; ++it) {
        voxels.push_back({it.getCoord(), *it});
        total += *it;
    }
    if (voxels.empty()) return 0;
    std::sort(voxels.begin(), voxels.end(), [](const Voxel& a, const Voxel& b) { return a.at < b.at; });
    const auto parts = static_cast<std::uint32_t>(std::max<std::int64_t>(
        1, (total + static_cast<std::int64_t>(patch_vertices) - 1) / static_cast<std::int64_t>(patch_vertices)));
    std::uint32_t next = 0;
    auto accessor = patch_grid->getAccessor();
    bisect(voxels, 0, voxels.size(), parts, next, accessor);
    patch_count = next;
    return next;
}

void VdbGrid::set_halo(double margin) {
    const int reach = static_cast<int>(std::min(64.0, std::ceil(std::max(0.0, margin) / voxel_width)));
    auto patches = patch_grid->getConstAccessor();
    near_index = openvdb::Int32Grid::create(-1);
    auto index = near_index->getAccessor();
    std::int32_t voxels = 0;
    voxel_patch.clear();
    for (auto it = counts->cbeginValueOn(); it; ++it) {
        index.setValue(it.getCoord(), voxels++);
        voxel_patch.push_back(static_cast<std::uint32_t>(patches.getValue(it.getCoord())));
    }
    // (voxel, patch) pairs: every voxel receives the patch of every occupied voxel within reach.
    std::vector<std::pair<std::int32_t, std::uint32_t>> pairs;
    for (auto it = counts->cbeginValueOn(); it; ++it) {
        const openvdb::Coord at = it.getCoord();
        const auto patch = static_cast<std::uint32_t>(patches.getValue(at));
        for (int dx = -reach; dx <= reach; ++dx)
            for (int dy = -reach; dy <= reach; ++dy)
                for (int dz = -reach; dz <= reach; ++dz) {
                    const std::int32_t other = index.getValue(at.offsetBy(dx, dy, dz));
                    if (other >= 0) pairs.emplace_back(other, patch);
                }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    near_offsets.assign(static_cast<std::size_t>(voxels) + 1, 0);
    near_patches.resize(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        ++near_offsets[pairs[i].first + 1];
        near_patches[i] = pairs[i].second;
    }
    for (std::int32_t v = 0; v < voxels; ++v) near_offsets[v + 1] += near_offsets[v];
    lookup = std::make_unique<openvdb::Int32Grid::ConstAccessor>(near_index->getConstAccessor());
}

std::uint32_t VdbGrid::voxel_of(const double* position) {
    const std::int32_t voxel = lookup->getValue(coord(position));
    if (voxel < 0) throw Error("partition: position outside the counted voxels");
    return static_cast<std::uint32_t>(voxel);
}

std::vector<std::uint64_t> VdbGrid::routed_per_patch() const {
    std::vector<std::uint64_t> routed(patch_count, 0);
    std::size_t voxel = 0;
    for (auto it = counts->cbeginValueOn(); it; ++it, ++voxel)
        for (std::uint64_t k = near_offsets[voxel]; k < near_offsets[voxel + 1]; ++k)
            routed[near_patches[k]] += static_cast<std::uint64_t>(*it);
    return routed;
}

std::pair<const std::uint32_t*, std::size_t> VdbGrid::near(std::uint32_t voxel) const {
    const std::uint64_t begin = near_offsets[voxel], end = near_offsets[voxel + 1];
    return {near_patches.data() + begin, static_cast<std::size_t>(end - begin)};
}

}  // namespace gls

extern "C" gls::detail::PartitionGrid* gls_make_partition_grid_2(const double lo[3], const double hi[3],
                                                                 std::uint64_t vertex_count,
                                                                 std::uint64_t patch_vertices, double min_voxel,
                                                                 double max_voxel) {
    return new gls::VdbGrid(lo, hi, vertex_count, patch_vertices, min_voxel, max_voxel);
}
