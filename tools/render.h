// gls tools: pictures of meshes without a display or GPU, to look at a result before trusting a
// batch of them. A software z-buffer, flat-shaded so that noise shows, one panel per mesh side by
// side under the same camera, optionally colour-mapped with a colour bar.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gls {

enum class RenderColour : std::uint8_t {
    shade,         ///< grey, lit from the camera
    displacement,  ///< panels after the first: each vertex's distance from the first mesh's (same vertices)
    quality,       ///< the vertex property "quality" (e.g. gls compare --per-vertex), signed, 0 white
};

struct RenderOptions {
    int width = 640, height = 640;  ///< pixels of each panel
    double azimuth_degrees = 30;    ///< about the up axis, from the front (+z when y is up)
    double elevation_degrees = 20;  ///< above the horizon
    int up_axis = 1;                ///< 0 x, 1 y (scans), 2 z (terrain, CAD)
    RenderColour colour = RenderColour::shade;
};

/// Parses a view: front, back, left, right, top, bottom, iso, or "AZIMUTH,ELEVATION" in
/// degrees, into `options`; throws gls::InputError otherwise.
void parse_view(const std::string& view, RenderOptions& options);

struct RenderReport {
    std::uint64_t triangles = 0;  ///< drawn over all panels (polygons fanned)
    /// The colour bar's range, [0, max] or [-max, max] in model units: the 99th percentile of
    /// the values' magnitudes (larger ones take the end colour).
    double colour_max = 0;
};

/// Draws each of `files` (PLY streamed: positions kept as floats, faces rasterised as they are
/// read, so a scan of any size is drawn; OBJ, OFF, STL read whole) into one PNG at `png`, one
/// panel per file left to right, all under the camera that frames them all (orthographic).
/// Throws gls::InputError on a bad file or a colour that does not apply (displacement needs
/// equal vertex counts, quality the property), gls::IoError when the PNG cannot be written.
RenderReport render_meshes(const std::vector<std::string>& files, const std::string& png, const RenderOptions& options);

}  // namespace gls
