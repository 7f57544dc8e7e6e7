// Replaying a report's options (see replay.h). nlohmann/json stays in this file.
#include "replay.h"

#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "options.h"
#include "solve/gls.h"

namespace gls::cli {
namespace {

// Where the command line gives `flag` (`--flag`, `--flag VALUE` or `--flag=VALUE`), before
// any "--"; given.size() if nowhere.
std::size_t given_at(const std::vector<std::string>& given, const std::string& flag) {
    std::size_t i = 0;
    while (i < given.size() && given[i] != "--" && given[i] != flag && given[i].rfind(flag + "=", 0) != 0) ++i;
    return i < given.size() && given[i] != "--" ? i : given.size();
}

bool user_sets(const std::vector<std::string>& given, const std::string& flag) {
    return given_at(given, flag) < given.size();
}

// The value the command line gives `flag`, or "" if none.
std::string given_value(const std::vector<std::string>& given, const std::string& flag) {
    const std::size_t i = given_at(given, flag);
    if (i == given.size()) return "";
    if (given[i] != flag) return given[i].substr(flag.size() + 1);
    return i + 1 < given.size() ? given[i + 1] : "";
}

std::string text_of(const nlohmann::json& value) {
    if (value.is_string()) return value.get<std::string>();
    if (value.is_number_integer()) return std::to_string(value.get<std::int64_t>());
    if (value.is_number_unsigned()) return std::to_string(value.get<std::uint64_t>());
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", value.get<double>());
    return text;
}

// Appends to `arguments` the options of `options` (a report's "options") that `given` leaves open.
void replay_options(const nlohmann::json& options, const std::string& report_file,
                    const std::vector<std::string>& given, std::vector<std::string>& arguments) {
    // Options with a value: the report's key is the option's name, '_' for '-'.
    static const char* const valued[] = {
        "lambda",   "omega", "weights",    "tolerance",     "max_iterations", "preconditioner", "solver",
        "features", "fixed", "confidence", "memory_budget", "patch_vertices", "halo_rings",     "passes"};
    // Set by --features auto, or only from the library: replayed only at their defaults.
    SmoothOptions defaults;
    std::map<std::string, nlohmann::json> library_only;
    for_each_smoothing_field(defaults, [&](const char* key, const char*, auto& value) {
        if (std::string(key).rfind("crease", 0) == 0) library_only[key] = value;
    });
    // The crease options matter only to a run that finds creases (--features auto, given here
    // or in the report): a plain run replays whatever they say, as in an older version's report.
    const auto in_report = [&](const char* key) { return options.contains(key) ? options[key] : nlohmann::json(); };
    const bool creases = (user_sets(given, "--features") ? given_value(given, "--features") == "auto"
                                                         : in_report("features") == "auto") ||
                         in_report("creases") == true;
    for (const auto& [key, value] : options.items()) {
        if (value.is_null()) continue;
        const bool known_valued = std::find(std::begin(valued), std::end(valued), key) != std::end(valued);
        if (known_valued) {
            std::string flag = "--" + key;
            std::replace(flag.begin(), flag.end(), '_', '-');
            const std::string text = text_of(value);
            // Empty: not set (no fixed file, no confidence property).
            if (!text.empty() && !user_sets(given, flag)) arguments.insert(arguments.end(), {flag, text});
        } else if (key == "smooth_boundaries") {
            if (value == false && !user_sets(given, "--no-boundary")) arguments.push_back("--no-boundary");
        } else if (key == "smooth_fan_rims") {
            if (value == false && !user_sets(given, "--no-fan-rims")) arguments.push_back("--no-fan-rims");
        } else if (key == "mode") {
            const std::string mode = value.get<std::string>();
            if (mode != "auto" && !user_sets(given, "--in-core") && !user_sets(given, "--out-of-core"))
                arguments.push_back("--" + mode);
        } else if (key == "output") {
            const std::string output = value.get<std::string>();
            const char* flag = output == "ascii" ? "--ascii" : output == "binary_little_endian" ? "--binary" : nullptr;
            if (output != "input" && !flag)
                throw UsageError("--options: " + report_file + ": output " + output +
                                 " cannot be set from the command line");
            if (flag && !user_sets(given, "--ascii") && !user_sets(given, "--binary")) arguments.push_back(flag);
        } else if (library_only.count(key)) {
            if (key == "creases" || !creases) continue;  // --features auto says so
            if (value != library_only[key])
                throw UsageError("--options: " + report_file + ": " + key + " " + value.dump() +
                                 " is not this version's " + library_only[key].dump() +
                                 " (set through the library, or by another version of gls); the command line has "
                                 "only the default");
        } else {
            throw UsageError("--options: " + report_file + ": unknown option '" + key + "'");
        }
    }
}

}  // namespace

std::vector<std::string> replayed_arguments(const std::string& report_file, const std::vector<std::string>& given) {
    std::ifstream in(report_file);
    if (!in) throw UsageError("--options: cannot read " + report_file);
    nlohmann::json report;
    try {
        in >> report;
    } catch (const nlohmann::json::exception& e) {
        throw UsageError("--options: " + report_file + " is not JSON (" + e.what() + ")");
    }
    if (!report.is_object() || !report.contains("options") || !report["options"].is_object())
        throw UsageError("--options: " + report_file + " has no \"options\" (a report of gls smooth --report)");
    std::vector<std::string> arguments;
    try {
        replay_options(report["options"], report_file, given, arguments);
    } catch (const nlohmann::json::exception& e) {
        throw UsageError("--options: " + report_file + ": an option of the wrong type (" + e.what() + ")");
    }
    return arguments;
}

}  // namespace gls::cli
