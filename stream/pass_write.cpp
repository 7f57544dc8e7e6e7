// gls stream, normals and write passes: vertex normals from the blended positions (if the
// output has nx, ny, nz), then the input again, record by record, with x y z and the normals
// replaced and everything else as it was.
#include <chrono>
#include <cstring>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

namespace {

// normals.bin: area-weighted normals of the faces around each vertex, in vertex ranges (each
// range reads the faces again).
void normals_pass(const Manifest& manifest, const WorkDirectory& work, const std::string& result,
                  const WorkBudget& budget, const StreamOptions& options) {
    const std::uint64_t n = manifest.vertices;
    report_progress(options, "normals", 0);
    FileWriter normals_out(work.file("normals.bin"));
    PositionCache cache(result, n, budget.position_cache());
    const std::uint64_t range = budget.normals_range();
    std::vector<double> normals, corners;
    std::vector<const double*> pointers;
    for (std::uint64_t first = 0; first < n; first += range) {
        const std::uint64_t count = std::min(range, n - first);
        normals.assign(3 * count, 0.0);
        auto in_range = [&](std::uint32_t v) { return v >= first && v < first + count; };
        for_each_face(manifest.input, manifest.face_element, manifest.name, n,
                      [&](const std::uint32_t* face, std::uint32_t k) {
                          bool touches = false;
                          for (std::uint32_t c = 0; c < k && !touches; ++c) touches = in_range(face[c]);
                          if (!touches) return;
                          corners.resize(3 * std::size_t{k});
                          pointers.resize(k);
                          for (std::uint32_t c = 0; c < k; ++c) {
                              std::memcpy(&corners[3 * std::size_t{c}], cache.get(face[c]), 3 * sizeof(double));
                              pointers[c] = &corners[3 * std::size_t{c}];
                          }
                          double normal[3] = {0, 0, 0};
                          add_face_normal(pointers.data(), k, normal);
                          for (std::uint32_t c = 0; c < k; ++c)
                              if (in_range(face[c]))
                                  for (int j = 0; j < 3; ++j) normals[3 * (face[c] - first) + j] += normal[j];
                      });
        normalize_normals(normals.data(), count);
        normals_out.write(normals.data(), normals.size() * sizeof(double));
        report_progress(options, "normals", static_cast<double>(first + count) / n);
    }
    normals_out.close();
}

}  // namespace

void write_pass(const Manifest& manifest, const WorkDirectory& work, const std::string& output,
                const WorkBudget& budget, const StreamOptions& options, StreamReport& report) {
    auto start = std::chrono::steady_clock::now();
    const std::uint64_t n = manifest.vertices;
    const std::string result = work.file("positions-" + std::to_string(manifest.passes) + ".bin");
    if (manifest.output_normals) normals_pass(manifest, work, result, budget, options);
    report.blend_seconds += seconds_since(start);

    start = std::chrono::steady_clock::now();
    report_progress(options, "write", 0);
    OutputFile out(output);
    PlyReader reader(manifest.input);
    PlyFile header = reader.header();
    if (manifest.output_format >= 0) header.format = static_cast<PlyFormat>(manifest.output_format);
    const std::string text = ply_header(header, header.format);
    out.write(text.data(), text.size());
    SequentialValues positions(result);
    std::unique_ptr<SequentialValues> normals;
    if (manifest.output_normals) normals = std::make_unique<SequentialValues>(work.file("normals.bin"));
    PlyElement chunk;
    std::uint64_t written = 0;
    for (std::int64_t e; (e = reader.read(chunk, chunk_records)) >= 0;) {
        if (static_cast<std::size_t>(e) == manifest.vertex_element) {
            const double* p = positions.next(chunk.count);
            store_chunk_positions(chunk, p, normals ? normals->next(chunk.count) : nullptr);
            written += chunk.count;
            report_progress(options, "write", static_cast<double>(written) / std::max<std::uint64_t>(1, n));
        }
        const auto bytes = encode_element(chunk, header.format);
        out.write(bytes.data(), bytes.size());
    }
    out.commit();
    work.discard("normals.bin");
    report.write_seconds = seconds_since(start);
}

}  // namespace gls::stream_detail
