// Software rendering of meshes into a PNG (see render.h): orthographic camera, z-buffer, flat
// shading with a headlight, colour maps with a bar. PNG: W3C, "Portable Network Graphics (PNG)
// Specification", with stored (uncompressed) deflate blocks, RFC 1950/1951.
#include "render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "../core/error.h"
#include "../io/files.h"
#include "../io/mesh_formats.h"
#include "../io/ply.h"

namespace gls {
namespace {

struct Camera {
    double right[3], up[3], toward[3];  // toward: from the scene to the viewer
    double centre[2] = {0, 0};
    double scale = 1;  // pixels per model unit
};

double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Camera make_camera(const RenderOptions& options) {
    const double az = options.azimuth_degrees * M_PI / 180, el = options.elevation_degrees * M_PI / 180;
    // In a frame where `up` is the up axis and the front looks down -forward.
    const int u = options.up_axis, f = (u + 2) % 3, r = (u + 1) % 3;  // y up: forward z, right x
    double toward[3] = {0, 0, 0}, up_axis[3] = {0, 0, 0};
    toward[f] = std::cos(el) * std::cos(az);
    toward[r] = std::cos(el) * std::sin(az);
    toward[u] = std::sin(el);
    up_axis[u] = 1;
    Camera camera;
    std::copy(toward, toward + 3, camera.toward);
    // right = up_axis x toward (normalised); up = toward x right.
    double right[3] = {up_axis[1] * toward[2] - up_axis[2] * toward[1], up_axis[2] * toward[0] - up_axis[0] * toward[2],
                       up_axis[0] * toward[1] - up_axis[1] * toward[0]};
    double length = std::sqrt(dot(right, right));
    if (length < 1e-9) {  // looking straight down or up: any right will do
        right[0] = right[1] = right[2] = 0;
        right[r] = 1;
        length = 1;
    }
    for (int k = 0; k < 3; ++k) camera.right[k] = right[k] / length;
    const double* t = camera.toward;
    const double* rr = camera.right;
    camera.up[0] = t[1] * rr[2] - t[2] * rr[1];
    camera.up[1] = t[2] * rr[0] - t[0] * rr[2];
    camera.up[2] = t[0] * rr[1] - t[1] * rr[0];
    return camera;
}

struct Image {
    int width, height;
    std::vector<std::uint8_t> rgb;
    std::vector<float> depth;
    Image(int w, int h)
        : width(w),
          height(h),
          rgb(3 * std::size_t(w) * std::size_t(h), 255),
          depth(std::size_t(w) * std::size_t(h), -std::numeric_limits<float>::infinity()) {}
    void set(int x, int y, const std::array<double, 3>& colour) {
        if (x < 0 || y < 0 || x >= width || y >= height) return;  // overlays clipped to the picture
        std::uint8_t* p = &rgb[3 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
        for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::clamp(colour[k], 0.0, 1.0) * 255 + 0.5);
    }
};

// Viridis at a few stops (matplotlib's), interpolated: dark blue (0) to yellow (1).
std::array<double, 3> viridis(double t) {
    static const double stops[5][3] = {{0.267, 0.005, 0.329},
                                       {0.231, 0.322, 0.545},
                                       {0.129, 0.569, 0.549},
                                       {0.369, 0.788, 0.384},
                                       {0.993, 0.906, 0.144}};
    t = std::clamp(t, 0.0, 1.0) * 4;
    const int i = std::min(3, static_cast<int>(t));
    const double w = t - i;
    return {stops[i][0] * (1 - w) + stops[i + 1][0] * w, stops[i][1] * (1 - w) + stops[i + 1][1] * w,
            stops[i][2] * (1 - w) + stops[i + 1][2] * w};
}

// Signed: blue (-1) through white (0) to red (+1).
std::array<double, 3> diverging(double t) {
    t = std::clamp(t, -1.0, 1.0);
    return t < 0 ? std::array<double, 3>{1 + 0.8 * t, 1 + 0.6 * t, 1.0}
                 : std::array<double, 3>{1.0, 1 - 0.7 * t, 1 - 0.8 * t};
}

// One panel's mesh as the renderer holds it: float positions, and the value per vertex.
struct Panel {
    std::string file;
    Mesh whole;  // OBJ, OFF, STL: read once, whole (its faces are drawn from here)
    std::vector<float> positions;
    std::vector<float> values;  // per vertex, for the colour maps (empty: grey)
};

class Rasteriser {
public:
    Rasteriser(Image& image, const Camera& camera, int x0, int panel_width, const RenderOptions& options, double range)
        : image_(image), camera_(camera), x0_(x0), width_(panel_width), options_(options), range_(range) {}

    void triangle(const float* a, const float* b, const float* c, double value, bool has_value) {
        const float* p[3] = {a, b, c};
        double sx[3], sy[3], sz[3];
        for (int k = 0; k < 3; ++k) {
            const double q[3] = {p[k][0], p[k][1], p[k][2]};
            sx[k] = x0_ + width_ * 0.5 + (dot(q, camera_.right) - camera_.centre[0]) * camera_.scale;
            sy[k] = image_.height * 0.5 - (dot(q, camera_.up) - camera_.centre[1]) * camera_.scale;
            sz[k] = dot(q, camera_.toward);
        }
        const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
        const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
        double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        const double length = std::sqrt(dot(n, n));
        if (!(length > 0)) return;
        // Two-sided headlight: facets that face the camera are bright, grazing ones dark.
        const double light = 0.12 + 0.88 * std::abs(dot(n, camera_.toward)) / length;
        std::array<double, 3> colour = {0.85, 0.85, 0.85};
        if (has_value)
            colour = options_.colour == RenderColour::quality ? diverging(value / range_) : viridis(value / range_);
        for (double& k : colour) k *= light;
        const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
        if (std::abs(area) < 1e-12) return;
        const int xmin = std::max(x0_, static_cast<int>(std::floor(std::min({sx[0], sx[1], sx[2]}))));
        const int xmax = std::min(x0_ + width_ - 1, static_cast<int>(std::ceil(std::max({sx[0], sx[1], sx[2]}))));
        const int ymin = std::max(0, static_cast<int>(std::floor(std::min({sy[0], sy[1], sy[2]}))));
        const int ymax = std::min(image_.height - 1, static_cast<int>(std::ceil(std::max({sy[0], sy[1], sy[2]}))));
        for (int y = ymin; y <= ymax; ++y)
            for (int x = xmin; x <= xmax; ++x) {
                const double px = x + 0.5, py = y + 0.5;
                const double w0 = ((sx[1] - px) * (sy[2] - py) - (sx[2] - px) * (sy[1] - py)) / area;
                const double w1 = ((sx[2] - px) * (sy[0] - py) - (sx[0] - px) * (sy[2] - py)) / area;
                const double w2 = 1 - w0 - w1;
                if (w0 < 0 || w1 < 0 || w2 < 0) continue;
                const auto z = static_cast<float>(w0 * sz[0] + w1 * sz[1] + w2 * sz[2]);
                float& depth = image_.depth[std::size_t(y) * std::size_t(image_.width) + std::size_t(x)];
                if (z <= depth) continue;
                depth = z;
                image_.set(x, y, colour);
            }
        ++triangles_;
    }
    std::uint64_t triangles() const { return triangles_; }

private:
    Image& image_;
    const Camera& camera_;
    int x0_, width_;
    const RenderOptions& options_;
    double range_;
    std::uint64_t triangles_ = 0;
};

// The faces of `panel.file` fanned into triangles, in file order: PLY streamed in chunks, other
// formats from the mesh read_vertices() kept.
template <typename Visit>
void for_each_polygon(const Panel& panel, Visit&& visit) {
    const std::string& file = panel.file;
    if (mesh_format_of(file) != MeshFormat::ply) {
        const Mesh& mesh = panel.whole;
        for (std::uint64_t f = 0; f < mesh.face_count(); ++f)
            visit(&mesh.face_indices[mesh.face_offsets[f]], mesh.face_offsets[f + 1] - mesh.face_offsets[f]);
        return;
    }
    PlyReader reader(file);
    const FaceSource source = face_source(reader.header());
    if (source.kind != FaceSource::Kind::polygons)
        throw InputError(file + ": render draws faces of element 'face' (this file has " +
                         face_source_name(source.kind) + ")");
    const std::uint64_t vertices =
        reader.header().elements[static_cast<std::size_t>(reader.header().find("vertex"))].count;
    PlyElement chunk;
    std::uint64_t first = 0;
    for (std::int64_t element; (element = reader.read(chunk, 1 << 16)) >= 0;) {
        if (element != source.element) continue;
        Mesh faces;
        faces.face_offsets.push_back(0);
        append_faces(chunk, file, first, vertices, faces);
        first += chunk.count;
        for (std::uint64_t f = 0; f < faces.face_count(); ++f)
            visit(&faces.face_indices[faces.face_offsets[f]], faces.face_offsets[f + 1] - faces.face_offsets[f]);
    }
}

// Positions (as floats) and, for RenderColour::quality, the property, of `file`.
void read_vertices(Panel& panel, bool quality) {
    if (mesh_format_of(panel.file) != MeshFormat::ply) {
        if (quality) throw InputError(panel.file + ": --colour quality needs a PLY vertex property 'quality'");
        panel.whole = read_mesh_file(panel.file);
        panel.positions.assign(panel.whole.positions.begin(), panel.whole.positions.end());
        return;
    }
    PlyReader reader(panel.file);
    const auto vertex = reader.header().find("vertex");
    if (vertex < 0) throw InputError(panel.file + ": no 'vertex' element");
    // Sized once: growing by doubling would hold up to twice the positions at the peak.
    const std::uint64_t count = reader.header().elements[static_cast<std::size_t>(vertex)].count;
    panel.positions.reserve(3 * count);
    if (quality) panel.values.reserve(count);
    PlyElement chunk;
    std::vector<double> positions;
    for (std::int64_t element; (element = reader.read(chunk, 1 << 16)) >= 0;) {
        if (element != vertex) {
            if (element > vertex) break;
            continue;
        }
        positions.clear();
        append_positions(chunk, panel.file, panel.positions.size() / 3, positions);
        panel.positions.insert(panel.positions.end(), positions.begin(), positions.end());
        if (quality) {
            const std::vector<double> values = element_property(chunk, "quality", panel.file);
            panel.values.insert(panel.values.end(), values.begin(), values.end());
        }
    }
}

// --- PNG -----------------------------------------------------------------------------------

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0) {
    static const auto table = [] {
        std::array<std::uint32_t, 256> t{};
        for (std::uint32_t n = 0; n < 256; ++n) {
            std::uint32_t c = n;
            for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
            t[n] = c;
        }
        return t;
    }();
    crc = ~crc;
    for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xff] ^ (crc >> 8);
    return ~crc;
}

void put32(std::vector<std::uint8_t>& out, std::uint32_t value) {
    for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(value >> shift));
}

void chunk(std::vector<std::uint8_t>& png, const char* type, const std::vector<std::uint8_t>& data) {
    put32(png, static_cast<std::uint32_t>(data.size()));
    const std::size_t start = png.size();
    png.insert(png.end(), type, type + 4);
    png.insert(png.end(), data.begin(), data.end());
    put32(png, crc32(&png[start], png.size() - start));
}

void write_png(const Image& image, const std::string& path) {
    std::vector<std::uint8_t> raw;  // each row: filter 0, then RGB
    const std::size_t row = 3 * std::size_t(image.width);
    raw.reserve((row + 1) * std::size_t(image.height));
    for (int y = 0; y < image.height; ++y) {
        raw.push_back(0);
        raw.insert(raw.end(), image.rgb.begin() + static_cast<std::ptrdiff_t>(row * std::size_t(y)),
                   image.rgb.begin() + static_cast<std::ptrdiff_t>(row * std::size_t(y + 1)));
    }
    std::vector<std::uint8_t> zlib = {0x78, 0x01};
    std::uint32_t a = 1, b = 0;  // Adler-32
    for (std::uint8_t byte : raw) {
        a = (a + byte) % 65521;
        b = (b + a) % 65521;
    }
    for (std::size_t at = 0; at < raw.size() || at == 0; at += 65535) {
        const std::size_t size = std::min<std::size_t>(65535, raw.size() - at);
        zlib.push_back(at + size >= raw.size() ? 1 : 0);  // BFINAL, stored
        zlib.push_back(static_cast<std::uint8_t>(size));
        zlib.push_back(static_cast<std::uint8_t>(size >> 8));
        zlib.push_back(static_cast<std::uint8_t>(~size));
        zlib.push_back(static_cast<std::uint8_t>(~size >> 8));
        zlib.insert(zlib.end(), raw.begin() + static_cast<std::ptrdiff_t>(at),
                    raw.begin() + static_cast<std::ptrdiff_t>(at + size));
        if (raw.empty()) break;
    }
    put32(zlib, (b << 16) | a);
    std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    std::vector<std::uint8_t> header;
    put32(header, static_cast<std::uint32_t>(image.width));
    put32(header, static_cast<std::uint32_t>(image.height));
    header.insert(header.end(), {8, 2, 0, 0, 0});  // 8-bit RGB, deflate, no filter choice, no interlace
    chunk(png, "IHDR", header);
    // The zlib stream in IDAT chunks of at most 1 MiB (a chunk's length is below 2^31).
    for (std::size_t at = 0; at < zlib.size(); at += 1u << 20)
        chunk(png, "IDAT",
              std::vector<std::uint8_t>(
                  zlib.begin() + static_cast<std::ptrdiff_t>(at),
                  zlib.begin() + static_cast<std::ptrdiff_t>(std::min(zlib.size(), at + (1u << 20)))));
    chunk(png, "IEND", {});
    OutputFile out(path);
    out.write(png.data(), png.size());
    out.commit();
}

// --- The colour bar's labels: digits in a 3 x 5 bitmap font ----------------------------------

void draw_text(Image& image, int x, int y, const std::string& text, int scale) {
    static const char* glyphs = "0123456789.-e";
    static const std::uint16_t bits[13] = {0x7b6f, 0x2492, 0x73e7, 0x73cf, 0x5bc9, 0x79cf, 0x79ef,
                                           0x7249, 0x7bef, 0x7bcf, 0x0002, 0x01c0, 0x3be3};
    for (char c : text) {
        const char* at = std::strchr(glyphs, c);
        if (at && *at) {
            const std::uint16_t glyph = bits[at - glyphs];
            for (int row = 0; row < 5; ++row)
                for (int column = 0; column < 3; ++column)
                    if (glyph >> (14 - 3 * row - column) & 1)
                        for (int dy = 0; dy < scale; ++dy)
                            for (int dx = 0; dx < scale; ++dx) {
                                const int px = x + column * scale + dx, py = y + row * scale + dy;
                                image.set(px, py, {0.1, 0.1, 0.1});
                            }
        }
        x += 4 * scale;
    }
}

void draw_colour_bar(Image& image, int x0, int width, const RenderOptions& options, double range) {
    const int bar_width = width * 3 / 5, left = x0 + (width - bar_width) / 2, top = image.height - 28, height = 10;
    const bool signed_values = options.colour == RenderColour::quality;
    for (int x = 0; x < bar_width; ++x) {
        const double t = static_cast<double>(x) / (bar_width - 1);
        const auto colour = signed_values ? diverging(2 * t - 1) : viridis(t);
        for (int y = 0; y < height; ++y) image.set(left + x, top + y, colour);
    }
    char low[32], high[32];
    std::snprintf(low, sizeof low, "%.3g", signed_values ? -range : 0.0);
    std::snprintf(high, sizeof high, "%.3g", range);
    draw_text(image, left, top + height + 3, low, 2);
    draw_text(image, left + bar_width - 8 * static_cast<int>(std::strlen(high)), top + height + 3, high, 2);
}

}  // namespace

void parse_view(const std::string& view, RenderOptions& options) {
    static const struct {
        const char* name;
        double azimuth, elevation;
    } named[] = {{"front", 0, 0}, {"back", 180, 0},   {"left", -90, 0}, {"right", 90, 0},
                 {"top", 0, 90},  {"bottom", 0, -90}, {"iso", 30, 20}};
    for (const auto& v : named)
        if (view == v.name) {
            options.azimuth_degrees = v.azimuth;
            options.elevation_degrees = v.elevation;
            return;
        }
    double azimuth = 0, elevation = 0;
    char end = 0;
    if (std::sscanf(view.c_str(), "%lf,%lf%c", &azimuth, &elevation, &end) != 2 || !std::isfinite(azimuth) ||
        !(std::abs(elevation) <= 90))
        throw InputError(
            "view '" + view +
            "': front, back, left, right, top, bottom, iso or AZIMUTH,ELEVATION in degrees (|elevation| <= 90)");
    options.azimuth_degrees = azimuth;
    options.elevation_degrees = elevation;
}

RenderReport render_meshes(const std::vector<std::string>& files, const std::string& png,
                           const RenderOptions& options) {
    if (files.empty()) throw InputError("render: no mesh to draw");
    if (options.width < 16 || options.height < 16 || options.width > 16384 || options.height > 16384)
        throw InputError("render: panels are 16 to 16384 pixels wide and high");
    const bool quality = options.colour == RenderColour::quality;
    std::vector<Panel> panels(files.size());
    Camera camera = make_camera(options);
    double lo[2] = {HUGE_VAL, HUGE_VAL}, hi[2] = {-HUGE_VAL, -HUGE_VAL};
    RenderReport report;
    for (std::size_t i = 0; i < files.size(); ++i) {
        panels[i].file = files[i];
        read_vertices(panels[i], quality);
        for (std::size_t v = 0; v < panels[i].positions.size(); v += 3) {
            const double q[3] = {panels[i].positions[v], panels[i].positions[v + 1], panels[i].positions[v + 2]};
            const double s[2] = {dot(q, camera.right), dot(q, camera.up)};
            for (int k = 0; k < 2; ++k) {
                lo[k] = std::min(lo[k], s[k]);
                hi[k] = std::max(hi[k], s[k]);
            }
        }
        if (options.colour == RenderColour::displacement && i > 0) {
            if (panels[i].positions.size() != panels[0].positions.size())
                throw InputError(files[i] + ": --colour displacement needs the vertices of " + files[0] + " (" +
                                 std::to_string(panels[0].positions.size() / 3) + "), it has " +
                                 std::to_string(panels[i].positions.size() / 3));
            panels[i].values.resize(panels[i].positions.size() / 3);
            for (std::size_t v = 0; v < panels[i].values.size(); ++v) {
                double d2 = 0;
                for (int k = 0; k < 3; ++k) {
                    const double d = double(panels[i].positions[3 * v + k]) - panels[0].positions[3 * v + k];
                    d2 += d * d;
                }
                panels[i].values[v] = static_cast<float>(std::sqrt(d2));
            }
        }
    }
    // The bar spans the 99th percentile of |value|, so that a few outliers do not darken the rest.
    std::vector<float> magnitudes;
    for (const Panel& panel : panels)
        for (float value : panel.values) magnitudes.push_back(std::abs(value));
    if (!magnitudes.empty()) {
        const auto at = magnitudes.begin() + static_cast<std::ptrdiff_t>(0.99 * double(magnitudes.size() - 1));
        std::nth_element(magnitudes.begin(), at, magnitudes.end());
        report.colour_max = *at;
    }
    if (!(hi[0] >= lo[0])) throw InputError(files[0] + ": no vertices to draw");
    camera.centre[0] = 0.5 * (lo[0] + hi[0]);
    camera.centre[1] = 0.5 * (lo[1] + hi[1]);
    const bool bar = options.colour != RenderColour::shade;
    const double room_y = options.height * (bar ? 0.82 : 0.92);
    camera.scale =
        std::min(options.width * 0.92 / std::max(hi[0] - lo[0], 1e-300), room_y / std::max(hi[1] - lo[1], 1e-300));
    Image image(options.width * static_cast<int>(files.size()), options.height);
    const double range = report.colour_max > 0 ? report.colour_max : 1.0;
    if (bar) camera.centre[1] -= 0.05 * options.height / camera.scale;  // room for the bar below
    for (std::size_t i = 0; i < panels.size(); ++i) {
        const Panel& panel = panels[i];
        Rasteriser raster(image, camera, options.width * static_cast<int>(i), options.width, options, range);
        const std::uint64_t n = panel.positions.size() / 3;
        for_each_polygon(panel, [&](const std::uint32_t* corners, std::uint64_t count) {
            for (std::uint64_t c = 0; c < count; ++c)
                if (corners[c] >= n) throw InputError(panel.file + ": a face index is out of range");
            for (std::uint64_t c = 1; c + 1 < count; ++c) {
                double value = 0;
                if (!panel.values.empty())
                    value = (panel.values[corners[0]] + panel.values[corners[c]] + panel.values[corners[c + 1]]) / 3.0;
                raster.triangle(&panel.positions[3 * std::size_t{corners[0]}],
                                &panel.positions[3 * std::size_t{corners[c]}],
                                &panel.positions[3 * std::size_t{corners[c + 1]}], value, !panel.values.empty());
            }
        });
        report.triangles += raster.triangles();
        if (bar && (!panel.values.empty()))
            draw_colour_bar(image, options.width * static_cast<int>(i), options.width, options, range);
    }
    write_png(image, png);
    return report;
}

}  // namespace gls
