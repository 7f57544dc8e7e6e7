// gls stream, internal: the work directory and its manifest (what the passes after partition
// need, so that separate processes and machines can run them), the boundary curves' solved
// positions, and the checks a staged run makes before it touches a directory.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "../stream.h"
#include "patch.h"
#include "records.h"

namespace gls::stream_detail {

/// A fresh directory for spill files, removed at the end (and on fatal signals) unless kept;
/// or an existing one (a staged run's), created if needed and never removed.
class WorkDirectory {
public:
    WorkDirectory(const std::string& parent, bool keep);
    explicit WorkDirectory(const std::string& path);
    WorkDirectory(const WorkDirectory&) = delete;
    WorkDirectory& operator=(const WorkDirectory&) = delete;
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }
    /// Removes a spill file or directory that is no longer needed (unless kept): deleted
    /// early, its pages never have to reach the disk.
    void discard(const std::string& name) const;

private:
    std::unique_ptr<TemporaryDirectory> owned_;
    std::string path_;
    bool keep_;
};

/// Refuses to start what the spill file system cannot hold (`needed` bytes), rather than
/// fill it and fail; `when` says at which point of the run.
void check_free_space(const WorkDirectory& work, double needed, const char* when);

/// The work directory's `manifest` (text, "key value" lines).
struct Manifest {
    int format = work_format_version;
    std::string version;  ///< of the gls that partitioned
    std::string input, name;
    std::uint64_t input_bytes = 0, input_checksum = 0;  // 0: not recorded
    std::uint64_t vertices = 0, faces = 0, thin_faces = 0, vertex_element = 0, face_element = 0;
    bool has_faces = false, output_normals = false;
    std::string faces_from = "none";  // face_source_name() of the input's faces
    int output_format = -1, passes = 1;
    std::uint64_t patch_vertices = 0, boundary_vertices = 0, rim_vertices = 0, boundary_curves = 0;
    std::uint64_t constraints_checksum = 0;  // of the feature and fixed vertex lists
    double noise_h = 0;                      ///< the scan's noise estimate
    double rim_lambda = 0;                   ///< the held curves' lambda where there are fan rims
    double read_seconds = 0, partition_seconds = 0, boundary_seconds = 0;  // of the partition stage
    Settings settings;
};

/// The manifest fields that follow from the options alone (what a partition with them
/// records); throws InputError for options no out-of-core run accepts.
Manifest plan(const StreamOptions& options);
void save_manifest(const std::string& path, const Manifest& manifest);
/// Throws InputError naming the directory when it holds no manifest, one of another gls
/// version or format, or a damaged one.
Manifest load_manifest(const std::string& directory);
/// Refuses (InputError) a work directory partitioned from another input or with other
/// options than `planned`.
void check_same_run(const Manifest& found, const Manifest& planned, const std::string& directory);
/// The figures a manifest holds, copied into a report.
void fill_report(const Manifest& manifest, StreamReport& report);
/// The weighting the patches use: the requested one resolved over the whole scan's faces
/// (resolve_weights()), so that every patch, shard and rank uses the same.
LaplacianWeights weights_used(const Manifest& manifest);

void save_boundary(const std::string& path, const Boundary& boundary);
Boundary load_boundary(const std::string& path);

/// A 64-bit mix (splitmix64's finaliser) of a directed side a -> b.
std::uint64_t side_hash(std::uint32_t a, std::uint32_t b);

}  // namespace gls::stream_detail
