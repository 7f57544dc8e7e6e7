// gls command line: the option table (see options.h).
#include "options.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace gls::cli {

Arguments::Arguments(int argc, char** argv, int first) {
    for (int i = first; i < argc; ++i) items_.emplace_back(argv[i]);
}

std::string Arguments::value(const std::string& option) {
    if (empty()) throw UsageError(option + " needs a value");
    return next();
}

double parse_double(const std::string& option, const std::string& text) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(value))
        throw UsageError(option + ": '" + text + "' is not a number");
    return value;
}

std::uint64_t parse_count(const std::string& option, const std::string& text) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long value = std::strtoull(text.c_str(), &end, 10);
    if (text.empty() || text[0] == '-' || *end != '\0' || errno != 0)
        throw UsageError(option + ": '" + text + "' is not a whole number");
    return value;
}

std::uint64_t parse_size(const std::string& option, const std::string& text) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    double scale = 1;
    const std::string unit = end ? std::string(end) : "";
    if (unit == "K" || unit == "k" || unit == "KiB") scale = 1024.0;
    else if (unit == "M" || unit == "m" || unit == "MiB") scale = 1024.0 * 1024;
    else if (unit == "G" || unit == "g" || unit == "GiB") scale = 1024.0 * 1024 * 1024;
    else if (unit == "T" || unit == "t" || unit == "TiB") scale = 1024.0 * 1024 * 1024 * 1024;
    else if (!unit.empty()) throw UsageError(option + ": '" + text + "' is not a size like 512M or 8G");
    if (text.empty() || end == text.c_str() || !(value > 0) || !std::isfinite(value))
        throw UsageError(option + ": '" + text + "' is not a size like 512M or 8G");
    const double bytes = value * scale;
    if (bytes < 16.0 * 1024 * 1024) throw UsageError(option + ": at least 16M is needed");
    if (bytes >= 0x1p63) throw UsageError(option + ": '" + text + "' is more memory than any machine has");
    return static_cast<std::uint64_t>(bytes);
}

OptionTable& OptionTable::value(const char* name, const char* value_name, const std::string& help,
                                std::function<void(const std::string&, const std::string&)> set) {
    options_.push_back({name, value_name, help, std::move(set)});
    return *this;
}

OptionTable& OptionTable::flag(const char* name, const std::string& help, std::function<void()> set) {
    options_.push_back({name, "", help, [set = std::move(set)](const std::string&, const std::string&) { set(); }});
    return *this;
}

OptionTable& OptionTable::heading(const char* text) {
    Option option;
    option.help = text;
    option.is_heading = true;
    options_.push_back(option);
    return *this;
}

bool OptionTable::parse(Arguments& args, const char* command, const char* usage,
                        std::vector<std::string>& plain) const {
    while (!args.empty()) {
        const std::string a = args.next();
        if (a == "--help" || a == "-h") {
            std::fputs(help(usage).c_str(), stdout);
            return false;
        }
        const Option* found = nullptr;
        for (const Option& option : options_)
            if (!option.is_heading && option.name == a) found = &option;
        if (found) found->set(a, found->value_name.empty() ? std::string() : args.value(a));
        else if (a.size() > 1 && a[0] == '-') throw UsageError(std::string(command) + ": unknown option '" + a + "'");
        else plain.push_back(a);
    }
    return true;
}

namespace {

// `text` wrapped to `width` columns, continuation lines indented by `indent`.
std::string wrapped(const std::string& text, std::size_t first_column, std::size_t indent, std::size_t width) {
    std::string out;
    std::size_t column = first_column;
    std::size_t at = 0;
    while (at < text.size()) {
        if (text[at] == '\n') {
            out += "\n" + std::string(indent, ' ');
            column = indent;
            ++at;
            continue;
        }
        const std::size_t end = text.find_first_of(" \n", at);
        const std::string word = text.substr(at, end == std::string::npos ? std::string::npos : end - at);
        if (column > indent && column + 1 + word.size() > width) {
            out += "\n" + std::string(indent, ' ');
            column = indent;
        } else if (column > indent) {
            out += ' ';
            ++column;
        }
        out += word;
        column += word.size();
        at = end == std::string::npos ? text.size() : (text[end] == ' ' ? end + 1 : end);
    }
    return out;
}

}  // namespace

std::string OptionTable::help(const char* usage) const {
    constexpr std::size_t indent = 21, width = 96;
    std::string out = usage;
    for (const Option& option : options_) {
        if (option.is_heading) {
            out += "\n" + option.help + "\n";
            continue;
        }
        std::string left = "  " + option.name + (option.value_name.empty() ? "" : " " + option.value_name);
        left += left.size() + 1 < indent ? std::string(indent - left.size(), ' ') : " ";
        out += left + wrapped(option.help, left.size(), indent, width) + "\n";
    }
    return out;
}

std::string OptionTable::names() const {
    std::string out;
    for (const Option& option : options_)
        if (!option.is_heading) out += (out.empty() ? "" : ", ") + option.name;
    return out;
}

}  // namespace gls::cli
