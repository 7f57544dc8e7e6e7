// gls partition: split a scan into spatially compact patches of about N vertices.
//
// Vertices are counted per voxel of a sparse OpenVDB grid (K. Museth, "VDB: High-Resolution
// Sparse Volumes with Dynamic Topology", ACM TOG 2013), so a thin scan of a building or a
// terrain costs memory only where it has points. The occupied voxels are then split by
// recursive coordinate bisection at count-weighted medians (M. Berger, S. Bokhari, "A
// Partitioning Strategy for Nonuniform Problems on Multiprocessors", IEEE ToC 1987) into
// ceil(vertices / N) patches. Two passes over the positions, so it works on a stream.
#pragma once

#include <cstdint>
#include <memory>

namespace gls {

class SpatialPartition {
public:
    /// `lo`/`hi`: bounding box of all positions; `vertex_count` of them; patches of about
    /// `patch_vertices` (>= 1).
    SpatialPartition(const double lo[3], const double hi[3], std::uint64_t vertex_count, std::uint64_t patch_vertices);
    ~SpatialPartition();
    SpatialPartition(SpatialPartition&&) noexcept;
    SpatialPartition& operator=(SpatialPartition&&) noexcept;

    /// First pass: count `n` positions (3n doubles).
    void count(const double* positions, std::uint64_t n);
    /// Splits the counted voxels into patches; returns the patch count.
    std::uint32_t split();
    /// Second pass: `patches[v]` = patch of position v of `positions` (3n), which were counted.
    void assign(const double* positions, std::uint64_t n, std::uint32_t* patches) const;
    /// Edge length of the counting voxels, model units.
    double voxel_size() const;

private:
    struct Grids;
    std::unique_ptr<Grids> grids_;
};

}  // namespace gls
