// libFuzzer target for the PLY reader: any bytes either parse or raise gls::Error; whatever
// parses must extract, serialise in every encoding and parse back to the same records.
#include <cstdint>
#include <cstdlib>

#include "io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    gls::PlyFile ply;
    try {
        ply = gls::parse_ply(data, size, "fuzz");
    } catch (const gls::Error&) {
        return 0;
    }
    try {
        const gls::Mesh mesh = gls::extract_mesh(ply, "fuzz");
        if (mesh.face_offsets.empty() || mesh.face_offsets.back() != mesh.face_indices.size()) std::abort();
        for (std::uint32_t v : mesh.face_indices)
            if (v >= mesh.vertex_count()) std::abort();
    } catch (const gls::Error&) {}
    for (gls::PlyFormat format :
         {gls::PlyFormat::ascii, gls::PlyFormat::binary_little_endian, gls::PlyFormat::binary_big_endian}) {
        const auto bytes = gls::serialize_ply(ply, format);
        const gls::PlyFile back = gls::parse_ply(bytes.data(), bytes.size(), "fuzz round trip");
        if (back.elements.size() != ply.elements.size()) std::abort();
        for (std::size_t e = 0; e < ply.elements.size(); ++e) {
            if (back.elements[e].count != ply.elements[e].count) std::abort();
            // NaN payloads may print differently in ASCII; compare records only in binary.
            if (format != gls::PlyFormat::ascii && back.elements[e].data != ply.elements[e].data) std::abort();
        }
    }
    return 0;
}
