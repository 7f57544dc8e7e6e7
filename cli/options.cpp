// gls command line: the option table (see options.h).
#include "options.h"

#include <algorithm>
#include <cctype>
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

std::string Arguments::take(const std::string& option) {
    for (std::size_t i = position_; i < items_.size() && items_[i] != "--"; ++i) {
        if (items_[i] == option) {
            if (i + 1 >= items_.size()) throw UsageError(option + " needs a value");
            std::string value = items_[i + 1];
            items_.erase(items_.begin() + static_cast<std::ptrdiff_t>(i),
                         items_.begin() + static_cast<std::ptrdiff_t>(i + 2));
            return value;
        }
        if (items_[i].rfind(option + "=", 0) == 0) {
            std::string value = items_[i].substr(option.size() + 1);
            items_.erase(items_.begin() + static_cast<std::ptrdiff_t>(i));
            return value;
        }
    }
    return {};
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
    if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0])) || *end != '\0' || errno != 0)
        throw UsageError(option + ": '" + text + "' is not a whole number");
    return value;
}

std::uint64_t parse_size(const std::string& option, const std::string& text) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    double scale = 1;
    const std::string unit = end ? std::string(end) : "";
    const char* const prefixes = "kmgt";
    const std::size_t power =
        unit.empty() ? std::string::npos
                     : std::string(prefixes).find(static_cast<char>(std::tolower(static_cast<unsigned char>(unit[0]))));
    const std::string suffix = unit.size() > 1 ? unit.substr(1) : "";
    if (power != std::string::npos && (suffix.empty() || suffix == "iB" || suffix == "B"))
        scale = std::pow(suffix == "B" ? 1000.0 : 1024.0, static_cast<double>(power + 1));
    else if (!unit.empty()) throw UsageError(option + ": '" + text + "' is not a size like 512M, 8G or 2GB");
    if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0])) || !(value > 0) || !std::isfinite(value))
        throw UsageError(option + ": '" + text + "' is not a size like 512M, 8G or 2GB");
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

std::string closest(const std::string& given, const std::vector<std::string>& candidates) {
    std::string best;
    std::size_t best_distance = std::min<std::size_t>(3, given.size() / 3) + 1;
    for (const std::string& candidate : candidates) {
        // Levenshtein distance, one row at a time.
        std::vector<std::size_t> row(candidate.size() + 1);
        for (std::size_t j = 0; j <= candidate.size(); ++j) row[j] = j;
        for (std::size_t i = 1; i <= given.size(); ++i) {
            std::size_t diagonal = row[0];
            row[0] = i;
            for (std::size_t j = 1; j <= candidate.size(); ++j) {
                const std::size_t above = row[j];
                row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (given[i - 1] != candidate[j - 1])});
                diagonal = above;
            }
        }
        if (row[candidate.size()] < best_distance) {
            best_distance = row[candidate.size()];
            best = candidate;
        }
    }
    return best;
}

bool OptionTable::parse(Arguments& args, const char* command, const char* usage,
                        std::vector<std::string>& plain) const {
    bool options_end = false;
    while (!args.empty()) {
        const std::string argument = args.next();
        if (options_end || argument.size() < 2 || argument[0] != '-') {
            plain.push_back(argument);
            continue;
        }
        if (argument == "--") {
            options_end = true;
            continue;
        }
        if (argument == "--help" || argument == "-h") {
            std::fputs(help(usage).c_str(), stdout);
            return false;
        }
        const std::size_t equals = argument.find('=');
        const std::string name = argument.substr(0, equals);
        const Option* found = nullptr;
        std::vector<std::string> names;
        for (const Option& option : options_)
            if (!option.is_heading) {
                names.push_back(option.name);
                if (option.name == name) found = &option;
            }
        if (!found) {
            const std::string near = closest(name, names);
            throw UsageError(std::string(command) + ": unknown option '" + name + "'" +
                             (near.empty() ? "" : " (did you mean " + near + "?)"));
        }
        if (found->value_name.empty() && equals != std::string::npos)
            throw UsageError(std::string(command) + ": " + name + " takes no value");
        found->set(name, found->value_name.empty()     ? std::string()
                         : equals != std::string::npos ? argument.substr(equals + 1)
                                                       : args.value(name));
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
