// gls stream, internal: the records the passes write raw into spill files and read back
// (possibly on another machine of the same architecture, in a staged run). Their layout is
// part of the work-directory format: changing one means changing work_format_version.
#pragma once

#include <cstdint>
#include <type_traits>

namespace gls::stream_detail {

/// Version of the work directory's files (manifest keys and the raw records below).
/// 5: lambda_from_noise; 6: smooth_fan_rims, rim_vertices; 7: crease_guided_iterations;
/// 8: triangle_records (P.fac of a triangle mesh holds its corners alone); 9: ResultRecord
/// holds the ring, not the weight; 10: patch_bytes.
constexpr int work_format_version = 10;

/// VertexRecord::flags bits.
constexpr std::uint32_t home_flag = 1, feature_flag = 2, fixed_flag = 4;

/// A vertex routed to a patch (patches/P.vtx): its global id, flags (home_flag: the patch's
/// core) and input position.
struct VertexRecord {
    std::uint32_t id;
    std::uint32_t flags;
    double position[3];
};

/// A vertex's solved position from one patch (passK/P.res), with its ring from the patch's
/// core, which gives its blend weight (blend_weight()): 8 bytes less than the weight itself, a
/// gigabyte of spill files at 100M vertices.
struct ResultRecord {
    std::uint32_t id;
    std::uint32_t ring_held;  // ring << 1, | 1 for a held position (copied exactly rather than blended)
    double position[3];
    static std::uint32_t pack(std::int32_t ring, bool held) { return static_cast<std::uint32_t>(ring) << 1 | held; }
    int ring() const { return static_cast<int>(ring_held >> 1); }
    bool held() const { return (ring_held & 1) != 0; }
};

/// Start of each patch result file, before its ResultRecords.
struct ResultHeader {
    std::int64_t iterations = 0;
    double residual = 0;
    std::uint64_t region = 0, truncated = 0, features = 0, fixed = 0;
    double seconds = 0;  // the patch's assembly and solve, whichever process ran it
};

static_assert(sizeof(VertexRecord) == 32 && std::is_trivially_copyable_v<VertexRecord>);
static_assert(sizeof(ResultRecord) == 32 && std::is_trivially_copyable_v<ResultRecord>);
static_assert(sizeof(ResultHeader) == 56 && std::is_trivially_copyable_v<ResultHeader>);

}  // namespace gls::stream_detail
