// gls partition: split a scan into spatially compact patches of about N vertices.
//
// Vertices are counted per voxel of a sparse OpenVDB grid (K. Museth, "VDB: High-Resolution
// Sparse Volumes with Dynamic Topology", ACM TOG 2013), so a thin scan of a building or a
// terrain costs memory only where it has points. The occupied voxels are then split by
// recursive coordinate bisection at count-weighted medians (M. Berger, S. Bokhari, "A
// Partitioning Strategy for Nonuniform Problems on Multiprocessors", IEEE ToC 1987) into
// ceil(vertices / N) patches. Two passes over the positions, so it works on a stream.
//
// For halos, each occupied voxel also lists the patches that have a voxel within a given
// distance of it (a dilation of every patch by whole voxels), so a stream of positions can
// be routed to every patch whose halo may contain them.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace gls {

class SpatialPartition {
public:
    /// `lo`/`hi`: bounding box of all positions; `vertex_count` of them; patches of about
    /// `patch_vertices` (>= 1). Voxels are at least `min_voxel` wide (model units), which
    /// bounds the work of near() set up for halos of width up to 8 * min_voxel, and, where
    /// that allows, at most `max_voxel` (0: no bound), which bounds how far past a halo's
    /// width routing reaches (it routes whole voxels).
    SpatialPartition(const double lo[3], const double hi[3], std::uint64_t vertex_count, std::uint64_t patch_vertices,
                     double min_voxel = 0, double max_voxel = 0);
    ~SpatialPartition();
    SpatialPartition(SpatialPartition&&) noexcept;
    SpatialPartition& operator=(SpatialPartition&&) noexcept;

    /// First pass: count `n` positions (3n doubles).
    void count(const double* positions, std::uint64_t n);
    /// Splits the counted voxels into patches of about `patch_vertices` (>= 1; the
    /// constructor's sets only the voxels' size); returns the patch count. It may be called
    /// again, with set_halo() after each.
    std::uint32_t split(std::uint64_t patch_vertices);
    /// Edge length of the counting voxels, model units.
    double voxel_size() const;
    /// After split(): prepares the voxel lists for halos of width `margin` (model units).
    void set_halo(double margin);
    /// Index of the voxel of a counted position (after set_halo). Not thread-safe: it keeps
    /// the grid's access path from the previous call, as neighbours share it.
    std::uint32_t voxel_of(const double* position);
    /// Patch of the vertices in voxel `voxel`.
    std::uint32_t patch_of_voxel(std::uint32_t voxel) const;
    /// Ascending patches that may have a vertex within the halo width of a vertex in
    /// `voxel`, its own patch included: every patch with a voxel within
    /// ceil(margin / voxel size) voxels (Chebyshev) of it.
    std::pair<const std::uint32_t*, std::size_t> near(std::uint32_t voxel) const;
    /// After set_halo(): the vertices routed to each patch, core and halo (the sum over the
    /// voxels whose near() list holds it of their counts).
    std::vector<std::uint64_t> routed_per_patch() const;
    /// After set_halo(): the copies of vertices routing makes, routed_per_patch() summed.
    std::uint64_t routed_vertices() const;

private:
    struct Grids;
    std::unique_ptr<Grids> grids_;
};

}  // namespace gls
