// gls stream, internal: the records the passes write raw into spill files and read back
// (possibly on another machine of the same architecture, in a staged run). Their layout is
// part of the work-directory format: changing one means changing work_format_version.
#pragma once

#include <cstdint>
#include <type_traits>

namespace gls::stream_detail {

/// Version of the work directory's files (manifest keys and the raw records below).
/// 5: lambda_from_noise; 6: smooth_fan_rims, rim_vertices; 7: crease_guided_iterations;
/// 8: triangle_records (P.fac of a triangle mesh holds its corners alone).
constexpr int work_format_version = 8;

/// VertexRecord::flags bits.
constexpr std::uint32_t home_flag = 1, feature_flag = 2, fixed_flag = 4;

/// A vertex routed to a patch (patches/P.vtx): its global id, flags (home_flag: the patch's
/// core) and input position.
struct VertexRecord {
    std::uint32_t id;
    std::uint32_t flags;
    double position[3];
};

/// A vertex's solved position from one patch (passK/P.res), with its blend weight.
struct ResultRecord {
    std::uint32_t id;
    std::uint32_t held;  // 1: a held position, copied exactly rather than blended
    double weight;
    double position[3];
};

/// Start of each patch result file, before its ResultRecords.
struct ResultHeader {
    std::int64_t iterations = 0;
    double residual = 0;
    std::uint64_t region = 0, truncated = 0, features = 0, fixed = 0;
    double seconds = 0;  // the patch's assembly and solve, whichever process ran it
};

static_assert(sizeof(VertexRecord) == 32 && std::is_trivially_copyable_v<VertexRecord>);
static_assert(sizeof(ResultRecord) == 40 && std::is_trivially_copyable_v<ResultRecord>);
static_assert(sizeof(ResultHeader) == 56 && std::is_trivially_copyable_v<ResultHeader>);

}  // namespace gls::stream_detail
