// gls stream, read pass: the input's vertices to positions.bin and flags.bin, with the
// bounding box, and its faces measured (edge lengths, open sides) through a block cache.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "../core/geometry.h"
#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

namespace {

// The header's part: elements, counts, face source, normals; refuses what cannot stream.
void inspect_header(InputScan& scan, const StreamOptions& options) {
    PlyReader reader(scan.input);
    const PlyFile& header = reader.header();
    const std::int64_t v = header.find("vertex");
    if (v < 0) throw InputError(scan.name + ": no 'vertex' element");
    scan.vertex_element = static_cast<std::size_t>(v);
    scan.vertices = header.elements[scan.vertex_element].count;
    const FaceSource source = face_source(header);
    scan.faces_from = face_source_name(source.kind);
    if (source.kind == FaceSource::Kind::range_grid)
        throw InputError(scan.name +
                         ": its faces are a range_grid, which is triangulated in core only (a range scan "
                         "fits in memory): run without --out-of-core");
    scan.has_faces = source.element >= 0;
    scan.face_element = scan.has_faces ? static_cast<std::size_t>(source.element) : 0;
    scan.face_records = scan.has_faces ? header.elements[scan.face_element].count : 0;
    scan.output_normals = has_normals(header.elements[scan.vertex_element]);
    for (const std::string* property : {&options.feature_property, &options.confidence_property})
        if (!property->empty() && header.elements[scan.vertex_element].find(*property) < 0)
            throw InputError(scan.name + ": vertex element has no property '" + *property + "'");
    scan.confidence = !options.confidence_property.empty();
}

std::vector<std::uint64_t> sorted(std::vector<std::uint64_t> list) {
    std::sort(list.begin(), list.end());
    return list;
}

// Vertex chunks -> positions.bin, flags.bin (when constrained) and the bounding box.
class VertexSpill {
public:
    VertexSpill(InputScan& scan, const WorkDirectory& work, const StreamOptions& options)
        : scan_(scan),
          work_(work),
          options_(options),
          features_(sorted(options.feature_vertices)),
          fixed_(sorted(options.fixed_vertices)),
          positions_(work.file("positions.bin")) {
        for (const auto* list : {&features_, &fixed_})
            if (!list->empty() && list->back() >= scan.vertices)
                throw InputError("vertex " + std::to_string(list->back()) + " is outside 0.." +
                                 std::to_string(scan.vertices ? scan.vertices - 1 : 0) + " of " + scan.name);
        scan.any_feature = !features_.empty() || !options.feature_property.empty();
        scan.constrained = scan.any_feature || !fixed_.empty();
        if (scan.constrained) flags_ = std::make_unique<FileWriter>(work.file("flags.bin"));
        if (scan.confidence) confidence_ = std::make_unique<FileWriter>(work.file("confidence.bin"));
        if (scan.vertices == 0) finish();
    }
    void add(const PlyElement& chunk, std::uint64_t first) {
        const std::uint64_t n = scan_.vertices;
        // After the reader's own checks on the first chunk (a count the file cannot hold).
        if (n >= std::numeric_limits<std::uint32_t>::max())
            throw InputError(scan_.name + ": " + std::to_string(n) + " vertices: at most 2^32 - 2 are supported");
        if (first == 0) check_free_space(work_, 32.0 * static_cast<double>(n), "before reading");
        xyz_.clear();
        append_positions(chunk, scan_.name, first, xyz_);
        std::vector<double> property;
        if (!options_.feature_property.empty())
            property = element_property(chunk, options_.feature_property, scan_.name);
        flags_of_chunk_.assign(chunk.count, 0);
        for (std::uint64_t k = 0; k < chunk.count; ++k) {
            scan_.box.add(&xyz_[3 * k]);
            flags_of_chunk_[k] = flags_of(first + k, property.empty() ? 0.0 : property[k]);
        }
        if (confidence_) {
            const std::vector<double> confidence = element_property(chunk, options_.confidence_property, scan_.name);
            check_confidence(confidence.data(), chunk.count, first, scan_.name);
            for (double c : confidence) scan_.confidence_sum += c;
            confidence_->write(confidence.data(), confidence.size() * sizeof(double));
        }
        positions_.write(xyz_.data(), xyz_.size() * sizeof(double));
        if (flags_) flags_->write(flags_of_chunk_.data(), flags_of_chunk_.size() * sizeof(std::uint32_t));
        if (first + chunk.count == n) finish();
        report_progress(options_, "read",
                        0.5 * static_cast<double>(first + chunk.count) / std::max<std::uint64_t>(1, n));
    }

private:
    std::uint32_t flags_of(std::uint64_t id, double property) {
        std::uint32_t flags = 0;
        while (next_feature_ < features_.size() && features_[next_feature_] == id) {
            flags |= feature_flag;
            ++next_feature_;
        }
        while (next_fixed_ < fixed_.size() && fixed_[next_fixed_] == id) {
            flags |= fixed_flag;
            ++next_fixed_;
        }
        if (property != 0) flags |= feature_flag;
        return flags;
    }
    void finish() {
        positions_.close();
        if (flags_) flags_->close();
        if (confidence_) confidence_->close();
    }
    InputScan& scan_;
    const WorkDirectory& work_;
    const StreamOptions& options_;
    const std::vector<std::uint64_t> features_, fixed_;
    std::size_t next_feature_ = 0, next_fixed_ = 0;
    FileWriter positions_;
    std::unique_ptr<FileWriter> flags_, confidence_;
    std::vector<double> xyz_;
    std::vector<std::uint32_t> flags_of_chunk_;
};

// Face chunks -> edge lengths and open sides, corners from positions.bin; the noise sample.
class FaceMeasure {
public:
    FaceMeasure(InputScan& scan, const WorkDirectory& work, const StreamOptions& options, const WorkBudget& budget,
                NoiseSampler& noise)
        : scan_(scan), work_(work), options_(options), budget_(budget), noise_(noise) {}
    void add(const ReadChunk& chunk) {
        if (!cache_)
            cache_ =
                std::make_unique<PositionCache>(work_.file("positions.bin"), scan_.vertices, budget_.position_cache());
        auto measure = [this](const std::uint32_t* corners, std::uint32_t count) { face(corners, count); };
        visit_faces(chunk, measure);
        report_progress(options_, "read",
                        0.5 + 0.5 * static_cast<double>(chunk.first + chunk.records.count) /
                                  std::max<std::uint64_t>(1, scan_.face_records));
    }

private:
    void face(const std::uint32_t* corners, std::uint32_t count) {
        ++scan_.polygons;
        noise_.read_face(corners, count);
        corners_.resize(3 * std::size_t{count});
        pointers_.resize(count);
        for (std::uint32_t c = 0; c < count; ++c) {
            std::memcpy(&corners_[3 * std::size_t{c}], cache_->get(corners[c]), 3 * sizeof(double));
            pointers_[c] = &corners_[3 * std::size_t{c}];
        }
        scan_.thin_faces += face_aspect(pointers_.data(), count) > thin_face_aspect;
        const double* previous = pointers_[count - 1];
        for (std::uint32_t c = 0; c < count; ++c) {
            const std::uint32_t a = corners[c == 0 ? count - 1 : c - 1], b = corners[c];
            scan_.unpaired_sides += side_hash(a, b) - side_hash(b, a);
            const double* p = pointers_[c];
            const double length =
                std::sqrt((p[0] - previous[0]) * (p[0] - previous[0]) + (p[1] - previous[1]) * (p[1] - previous[1]) +
                          (p[2] - previous[2]) * (p[2] - previous[2]));
            scan_.sides.add(length);
            scan_.edge_max = std::max(scan_.edge_max, length);
            previous = p;
        }
    }
    InputScan& scan_;
    const WorkDirectory& work_;
    const StreamOptions& options_;
    const WorkBudget& budget_;
    NoiseSampler& noise_;
    std::unique_ptr<PositionCache> cache_;
    std::vector<double> corners_;
    std::vector<const double*> pointers_;
};

}  // namespace

InputScan read_pass(const std::string& input_path, const WorkDirectory& work, const StreamOptions& options,
                    const WorkBudget& budget, NoiseSampler& noise, StreamReport& report) {
    const auto start = std::chrono::steady_clock::now();
    InputScan scan;
    // Pipes, FIFOs and process substitutions are read once, into the work directory.
    const bool spooled = !is_rereadable(input_path);
    scan.input = spooled ? work.file("input.ply") : input_path;
    scan.name = input_path == "-" ? std::string("<stdin>") : input_path;
    report_progress(options, "read", 0);
    if (spooled) spool_input(input_path, scan.input);
    inspect_header(scan, options);
    report.vertices = scan.vertices;
    noise = NoiseSampler(scan.vertices);
    {
        VertexSpill vertices(scan, work, options);
        FaceMeasure faces(scan, work, options, budget, noise);
        // Faces before vertices (allowed, rare): decoded and measured in a second read, after
        // the vertices, as every error of the first read is reported first.
        constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
        const std::size_t faces_element = scan.has_faces ? scan.face_element : none;
        const bool faces_first = faces_element != none && faces_element < scan.vertex_element;
        const auto is = [](const ReadChunk& chunk, std::size_t element) {
            return element != none && chunk.element == static_cast<std::int64_t>(element);
        };
        for_each_chunk(scan.input, faces_first ? none : faces_element, scan.vertices, scan.name,
                       [&](const ReadChunk& chunk) {
                           if (is(chunk, scan.vertex_element)) vertices.add(chunk.records, chunk.first);
                           else if (!faces_first && is(chunk, faces_element)) faces.add(chunk);
                       });
        if (faces_first)
            for_each_chunk(scan.input, faces_element, scan.vertices, scan.name, [&](const ReadChunk& chunk) {
                if (is(chunk, faces_element)) faces.add(chunk);
            });
    }
    noise.end_of_read();
    report.read_seconds = seconds_since(start);
    // The output would be the input: say so instead.
    if (scan.polygons == 0 && scan.vertices > 0) throw InputError(scan.name + ": no faces: nothing to smooth");
    report.faces = scan.polygons;
    return scan;
}

}  // namespace gls::stream_detail
