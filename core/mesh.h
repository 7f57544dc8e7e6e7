// gls core: the mesh every stage exchanges, as plain arrays.
#pragma once

#include <cstdint>
#include <vector>

namespace gls {

/// Polygon mesh as plain arrays: what the solver stages exchange.
struct Mesh {
    std::vector<double> positions;            ///< 3 * vertex_count, x y z interleaved
    std::vector<std::uint64_t> face_offsets;  ///< face_count + 1 offsets into face_indices
    std::vector<std::uint32_t> face_indices;  ///< corners of every face, back to back

    std::uint64_t vertex_count() const { return positions.size() / 3; }
    std::uint64_t face_count() const { return face_offsets.empty() ? 0 : face_offsets.size() - 1; }
};

}  // namespace gls
