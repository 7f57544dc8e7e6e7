// PLY headers: parsed line by line (each keyword its own method) and written back with
// every comment, obj_info line and type spelling where it was.
#include <charconv>

#include "detail/ply_detail.h"

namespace gls {

using namespace ply_detail;

namespace {

std::vector<std::string> split_words(const std::string& line) {
    std::vector<std::string> words;
    for (std::size_t i = 0; i < line.size();) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        if (j > i) words.emplace_back(line.substr(i, j - i));
        i = j;
    }
    return words;
}

// One header's parse, line by line; fail() names the file and the line.
class HeaderParser {
public:
    HeaderParser(const std::uint8_t* bytes, std::size_t size, const std::string& name, bool at_end)
        : bytes_(bytes), size_(size), name_(name), at_end_(at_end) {}

    // Parses the header at the start of the bytes. If they end before end_header and more
    // may follow (not at_end), returns body_offset 0: the caller retries with more bytes.
    HeaderResult parse() {
        HeaderResult result;
        std::string line;
        for (;;) {
            if (!next_line(line)) return HeaderResult{};
            if (line_number_ == 1) {
                if (line != "ply") throw InputError(name_ + ": not a PLY file (first line is not 'ply')");
                continue;
            }
            const std::vector<std::string> words = split_words(line);
            if (words.empty()) continue;
            const std::string& key = words[0];
            if (key == "comment" || key == "obj_info")
                result.ply.header_lines.push_back({result.ply.elements.size(), line});
            else if (key == "format") format_line(words, result.ply);
            else if (key == "element") element_line(words, result.ply);
            else if (key == "property") property_line(words, result.ply);
            else if (key == "end_header") {
                if (!have_format_) fail("end_header before a format line");
                result.body_offset = pos_;
                return result;
            } else {
                fail("unknown keyword '" + key + "'");
            }
        }
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(name_ + ": header line " + std::to_string(line_number_) + ": " + what);
    }

    // The next line without its end; false if the bytes end first and more may follow.
    bool next_line(std::string& line) {
        ++line_number_;
        if (pos_ >= size_) {
            if (!at_end_) return false;
            if (line_number_ == 1) throw InputError(name_ + ": empty file, not a PLY file");
            throw InputError(name_ + ": header has no end_header line");
        }
        const std::size_t limit = std::min(size_, pos_ + max_header_line + 2);
        const auto* eol = static_cast<const std::uint8_t*>(std::memchr(bytes_ + pos_, '\n', limit - pos_));
        if (!eol) {
            if (limit - pos_ > max_header_line) fail("line longer than 1 MB");
            if (!at_end_) return false;
            throw InputError(name_ + ": header has no end_header line");
        }
        line.assign(reinterpret_cast<const char*>(bytes_ + pos_), eol - (bytes_ + pos_));
        pos_ = static_cast<std::size_t>(eol - bytes_) + 1;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.size() > max_header_line) fail("line longer than 1 MB");
        return true;
    }

    void format_line(const std::vector<std::string>& words, PlyFile& ply) {
        if (words.size() != 3) fail("expected 'format <encoding> 1.0'");
        if (words[1] == "ascii") ply.format = PlyFormat::ascii;
        else if (words[1] == "binary_little_endian") ply.format = PlyFormat::binary_little_endian;
        else if (words[1] == "binary_big_endian") ply.format = PlyFormat::binary_big_endian;
        else fail("unknown format '" + words[1] + "'");
        if (words[2] != "1.0") fail("unsupported PLY version '" + words[2] + "'");
        have_format_ = true;
    }

    void element_line(const std::vector<std::string>& words, PlyFile& ply) const {
        if (words.size() != 3) fail("expected 'element <name> <count>'");
        PlyElement element;
        element.name = words[1];
        const char* first = words[2].data();
        const char* last = first + words[2].size();
        auto [end, ec] = std::from_chars(first, last, element.count);
        if (ec == std::errc::result_out_of_range) fail("element count '" + words[2] + "' overflows 64 bits");
        if (ec != std::errc() || end != last) fail("bad element count '" + words[2] + "'");
        for (const auto& other : ply.elements)
            if (other.name == element.name) fail("element '" + element.name + "' declared twice");
        ply.elements.push_back(std::move(element));
    }

    void property_line(const std::vector<std::string>& words, PlyFile& ply) const {
        if (ply.elements.empty()) fail("property before any element");
        PlyProperty property;
        if (words.size() >= 2 && words[1] == "list") {
            if (words.size() != 5) fail("expected 'property list <count type> <item type> <name>'");
            property.is_list = true;
            if (!parse_type(words[2], property.count_type)) fail("unknown type '" + words[2] + "'");
            if (!is_integer(property.count_type)) fail("list count type '" + words[2] + "' is not an integer type");
            if (!parse_type(words[3], property.type)) fail("unknown type '" + words[3] + "'");
            property.count_type_spelling = words[2];
            property.type_spelling = words[3];
            property.name = words[4];
        } else {
            if (words.size() != 3) fail("expected 'property <type> <name>'");
            if (!parse_type(words[1], property.type)) fail("unknown type '" + words[1] + "'");
            property.type_spelling = words[1];
            property.name = words[2];
        }
        auto& element = ply.elements.back();
        if (element.find(property.name) >= 0)
            fail("property '" + property.name + "' declared twice in element '" + element.name + "'");
        element.properties.push_back(std::move(property));
    }

    const std::uint8_t* bytes_;
    std::size_t size_;
    const std::string& name_;
    bool at_end_;
    std::size_t pos_ = 0, line_number_ = 0;
    bool have_format_ = false;
};

}  // namespace

namespace ply_detail {

HeaderResult parse_header(const std::uint8_t* bytes, std::size_t size, const std::string& name, bool at_end) {
    return HeaderParser(bytes, size, name, at_end).parse();
}

// Reads the header from `in` and leaves `in` at the first body byte.
PlyFile read_header(ByteInput& in, const std::string& name) {
    for (std::size_t size = 64u << 10;; size *= 2) {
        const std::size_t available = in.want(size);
        HeaderResult header = parse_header(in.data(), available, name, available < size);
        if (header.body_offset == 0) continue;  // the header goes on past what was read
        in.advance(header.body_offset);
        return std::move(header.ply);
    }
}

}  // namespace ply_detail

std::string ply_header(const PlyFile& ply, PlyFormat format) {
    static const char* format_names[] = {"ascii", "binary_little_endian", "binary_big_endian"};
    std::string text = "ply\nformat ";
    text += format_names[static_cast<int>(format)];
    text += " 1.0\n";
    auto lines_before = [&](std::size_t index) {
        for (const auto& line : ply.header_lines)
            if (line.before_element == index) text += line.text + "\n";
    };
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
        lines_before(e);
        const auto& element = ply.elements[e];
        text += "element " + element.name + " " + std::to_string(element.count) + "\n";
        for (const auto& property : element.properties) {
            auto spelling = [](const std::string& kept, PlyType type) {
                return kept.empty() ? std::string(default_spelling(type)) : kept;
            };
            if (property.is_list)
                text += "property list " + spelling(property.count_type_spelling, property.count_type) + " " +
                        spelling(property.type_spelling, property.type) + " " + property.name + "\n";
            else text += "property " + spelling(property.type_spelling, property.type) + " " + property.name + "\n";
        }
    }
    for (const auto& line : ply.header_lines)
        if (line.before_element >= ply.elements.size()) text += line.text + "\n";
    text += "end_header\n";
    return text;
}

}  // namespace gls
