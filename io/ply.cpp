// PLY types, elements and what the reader, writer and mesh extraction share. Greg Turk, "The
// PLY Polygon File Format" (1994).
#include "ply.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "detail/ply_detail.h"

namespace gls {

using namespace ply_detail;

namespace ply_detail {

bool host_is_little_endian() {
    const std::uint16_t one = 1;
    std::uint8_t first;
    std::memcpy(&first, &one, 1);
    return first == 1;
}

struct TypeName {
    const char* name;
    PlyType type;
};
constexpr std::array<TypeName, 16> type_names{{
    {"char", PlyType::int8},
    {"uchar", PlyType::uint8},
    {"short", PlyType::int16},
    {"ushort", PlyType::uint16},
    {"int", PlyType::int32},
    {"uint", PlyType::uint32},
    {"float", PlyType::float32},
    {"double", PlyType::float64},
    {"int8", PlyType::int8},
    {"uint8", PlyType::uint8},
    {"int16", PlyType::int16},
    {"uint16", PlyType::uint16},
    {"int32", PlyType::int32},
    {"uint32", PlyType::uint32},
    {"float32", PlyType::float32},
    {"float64", PlyType::float64},
}};

bool parse_type(const std::string& word, PlyType& type) {
    for (const auto& entry : type_names)
        if (word == entry.name) {
            type = entry.type;
            return true;
        }
    return false;
}

const char* default_spelling(PlyType type) { return type_names[static_cast<std::size_t>(type)].name; }

bool is_integer(PlyType type) { return type != PlyType::float32 && type != PlyType::float64; }

double load_value(const std::uint8_t* p, PlyType type) {
    switch (type) {
    case PlyType::int8: return load_as<std::int8_t>(p);
    case PlyType::uint8: return *p;
    case PlyType::int16: return load_as<std::int16_t>(p);
    case PlyType::uint16: return load_as<std::uint16_t>(p);
    case PlyType::int32: return load_as<std::int32_t>(p);
    case PlyType::uint32: return load_as<std::uint32_t>(p);
    case PlyType::float32: return load_as<float>(p);
    case PlyType::float64: return load_as<double>(p);
    }
    return 0;
}

// Integer-valued load for list counts and indices (exact for all 32-bit types).
std::int64_t load_integer(const std::uint8_t* p, PlyType type) {
    switch (type) {
    case PlyType::int8: return load_as<std::int8_t>(p);
    case PlyType::uint8: return *p;
    case PlyType::int16: return load_as<std::int16_t>(p);
    case PlyType::uint16: return load_as<std::uint16_t>(p);
    case PlyType::int32: return load_as<std::int32_t>(p);
    case PlyType::uint32: return load_as<std::uint32_t>(p);
    case PlyType::float32: {
        const float v = load_as<float>(p);
        return std::isfinite(v) ? static_cast<std::int64_t>(v) : -1;
    }
    case PlyType::float64: {
        const double v = load_as<double>(p);
        return std::isfinite(v) ? static_cast<std::int64_t>(v) : -1;
    }
    }
    return -1;
}

void store_value(std::uint8_t* p, PlyType type, double value) {
    // Rounded and clamped to the type's range (NaN as 0), so the cast below is defined.
    auto integer = [&](double lo, double hi) {
        return std::isnan(value) ? 0.0 : std::min(std::max(std::round(value), lo), hi);
    };
    switch (type) {
    case PlyType::int8: store_as(p, static_cast<std::int8_t>(integer(-128, 127))); break;
    case PlyType::uint8: store_as(p, static_cast<std::uint8_t>(integer(0, 255))); break;
    case PlyType::int16: store_as(p, static_cast<std::int16_t>(integer(-32768, 32767))); break;
    case PlyType::uint16: store_as(p, static_cast<std::uint16_t>(integer(0, 65535))); break;
    case PlyType::int32: store_as(p, static_cast<std::int32_t>(integer(-2147483648.0, 2147483647.0))); break;
    case PlyType::uint32: store_as(p, static_cast<std::uint32_t>(integer(0, 4294967295.0))); break;
    case PlyType::float32: store_as(p, static_cast<float>(value)); break;
    case PlyType::float64: store_as(p, value); break;
    }
}

void byteswap(std::uint8_t* p, std::size_t size) { std::reverse(p, p + size); }

std::string where(const std::string& name, const PlyElement& element, std::uint64_t record) {
    return name + ": element '" + element.name + "' record " + std::to_string(record) + ": ";
}

bool swapped(PlyFormat format) {
    return format != PlyFormat::ascii && (format == PlyFormat::binary_big_endian) == host_is_little_endian();
}

std::string declares(const std::string& name, const PlyElement& element) {
    return name + ": element '" + element.name + "' declares " + std::to_string(element.count) + " records";
}

}  // namespace ply_detail

std::size_t ply_type_size(PlyType type) {
    static const std::size_t sizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
    const auto index = static_cast<std::size_t>(type);
    return index < 8 ? sizes[index] : 0;
}

bool PlyElement::has_lists() const {
    return std::any_of(properties.begin(), properties.end(), [](const PlyProperty& p) { return p.is_list; });
}

std::int64_t PlyElement::find(const std::string& property_name) const {
    for (std::size_t i = 0; i < properties.size(); ++i)
        if (properties[i].name == property_name) return static_cast<std::int64_t>(i);
    return -1;
}

std::size_t PlyElement::record_size() const {
    std::size_t size = 0;
    for (const auto& property : properties) size += ply_type_size(property.type);
    return size;
}

std::int64_t PlyFile::find(const std::string& element_name) const {
    for (std::size_t i = 0; i < elements.size(); ++i)
        if (elements[i].name == element_name) return static_cast<std::int64_t>(i);
    return -1;
}

}  // namespace gls
