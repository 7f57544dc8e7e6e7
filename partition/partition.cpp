// SpatialPartition over the OpenVDB grid of module libgls-vdb.so, loaded on first use.
#include "partition.h"

#include <numeric>

#include "core/module.h"
#include "detail/grid.h"

namespace gls {

struct SpatialPartition::Grids {
    std::unique_ptr<detail::PartitionGrid> grid;
};

SpatialPartition::SpatialPartition(const double lo[3], const double hi[3], std::uint64_t vertex_count,
                                   std::uint64_t patch_vertices, double min_voxel, double max_voxel)
    : grids_(std::make_unique<Grids>()) {
    static const auto make = reinterpret_cast<detail::MakePartitionGrid>(module_function(
        "vdb", "gls_make_partition_grid_2", "spatial partitioning (OpenVDB), which out-of-core runs use"));
    grids_->grid.reset(make(lo, hi, vertex_count, patch_vertices, min_voxel, max_voxel));
}

SpatialPartition::~SpatialPartition() = default;
SpatialPartition::SpatialPartition(SpatialPartition&&) noexcept = default;
SpatialPartition& SpatialPartition::operator=(SpatialPartition&&) noexcept = default;

void SpatialPartition::count(const double* positions, std::uint64_t n) { grids_->grid->count(positions, n); }
std::uint32_t SpatialPartition::split(std::uint64_t patch_vertices) { return grids_->grid->split(patch_vertices); }
double SpatialPartition::voxel_size() const { return grids_->grid->voxel_size(); }
void SpatialPartition::set_halo(double margin) { grids_->grid->set_halo(margin); }
std::uint32_t SpatialPartition::voxel_of(const double* position) { return grids_->grid->voxel_of(position); }
std::uint32_t SpatialPartition::patch_of_voxel(std::uint32_t voxel) const {
    return grids_->grid->patch_of_voxel(voxel);
}
std::pair<const std::uint32_t*, std::size_t> SpatialPartition::near(std::uint32_t voxel) const {
    return grids_->grid->near(voxel);
}
std::vector<std::uint64_t> SpatialPartition::routed_per_patch() const { return grids_->grid->routed_per_patch(); }
std::uint64_t SpatialPartition::routed_vertices() const {
    const std::vector<std::uint64_t> routed = routed_per_patch();
    return std::accumulate(routed.begin(), routed.end(), std::uint64_t{0});
}

}  // namespace gls
