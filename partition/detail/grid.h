// The grid behind SpatialPartition, implemented in module libgls-vdb.so (partition_vdb.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace gls::detail {

/// SpatialPartition's methods, as partition.h documents them.
class PartitionGrid {
public:
    virtual ~PartitionGrid() = default;
    virtual void count(const double* positions, std::uint64_t n) = 0;
    virtual std::uint32_t split(std::uint64_t patch_vertices) = 0;
    virtual double voxel_size() const = 0;
    virtual void set_halo(double margin) = 0;
    virtual std::uint32_t voxel_of(const double* position) = 0;
    virtual std::uint32_t patch_of_voxel(std::uint32_t voxel) const = 0;
    virtual std::pair<const std::uint32_t*, std::size_t> near(std::uint32_t voxel) const = 0;
    virtual std::vector<std::uint64_t> routed_per_patch() const = 0;
};

/// The module's entry, gls_make_partition_grid_2 (the 2 for this interface: a module of
/// another one is not found, so never called through the wrong slots): SpatialPartition's
/// constructor.
using MakePartitionGrid = PartitionGrid* (*)(const double lo[3], const double hi[3], std::uint64_t vertex_count,
                                             std::uint64_t patch_vertices, double min_voxel, double max_voxel);

}  // namespace gls::detail
