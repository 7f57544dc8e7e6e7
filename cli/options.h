// gls command line: options declared once, each with its value's name, its help and what it
// sets, so that one table drives both the parser and --help (as PDAL declares its options).
#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace gls::cli {

/// Bad usage (exit status 2): an unknown option, a missing or malformed value. `command` is
/// the subcommand whose --help the message points to (empty: gls --help).
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
    std::string command;
};

/// Of `candidates`, the one closest to `given` by edit distance, if it is close enough to be a
/// typo (at most a third of its length, and at most 3 edits); empty otherwise.
std::string closest(const std::string& given, const std::vector<std::string>& candidates);

/// The arguments after the command name, consumed in order.
class Arguments {
public:
    Arguments(int argc, char** argv, int first);
    bool empty() const { return position_ >= items_.size(); }
    std::string next() { return items_[position_++]; }
    /// The value of `option`: the next argument, which must exist.
    std::string value(const std::string& option);
    /// Removes `option VALUE` or `option=VALUE` from the arguments not yet consumed (before a
    /// "--") and returns VALUE; "" if it is not there.
    std::string take(const std::string& option);
    /// The arguments not yet consumed.
    std::vector<std::string> remaining() const {
        return {items_.begin() + static_cast<std::ptrdiff_t>(position_), items_.end()};
    }
    /// Puts `items` before the arguments not yet consumed.
    void prepend(const std::vector<std::string>& items) {
        items_.insert(items_.begin() + static_cast<std::ptrdiff_t>(position_), items.begin(), items.end());
    }

private:
    std::vector<std::string> items_;
    std::size_t position_ = 0;
};

double parse_double(const std::string& option, const std::string& text);
/// A whole number >= 0, digits only.
std::uint64_t parse_count(const std::string& option, const std::string& text);
/// "512M", "8G", "1.5GiB", "2GB", "100000000": bytes, at least 16 MiB. K, M, G, T and KiB ..
/// TiB are powers of 1024 (as Slurm's --mem), kB, MB, GB and TB powers of 1000.
std::uint64_t parse_size(const std::string& option, const std::string& text);

class OptionTable {
public:
    /// An option with a value: `--name VALUE`. `help` is wrapped at print time; a '\n' in it
    /// starts a new line.
    OptionTable& value(const char* name, const char* value_name, const std::string& help,
                       std::function<void(const std::string& option, const std::string& value)> set);
    /// An option without a value.
    OptionTable& flag(const char* name, const std::string& help, std::function<void()> set);
    /// A heading line in the help, before the options that follow it.
    OptionTable& heading(const char* text);

    /// Consumes every argument: options through their setters (`--name VALUE` or
    /// `--name=VALUE`), the rest returned in order; after `--` every argument is plain.
    /// Returns false, after printing `usage` and the option list, if --help or -h is given.
    /// Throws UsageError naming `command` for an unknown option, with the closest name.
    bool parse(Arguments& args, const char* command, const char* usage, std::vector<std::string>& plain) const;
    /// `usage`, then every option with its help, as --help prints them.
    std::string help(const char* usage) const;
    /// The options' names, comma separated ("--lambda, --omega, ...").
    std::string names() const;

private:
    struct Option {
        std::string name, value_name, help;
        std::function<void(const std::string&, const std::string&)> set;
        bool is_heading = false;
    };
    std::vector<Option> options_;
};

}  // namespace gls::cli
