// gls command line: replaying a run from its report (`gls smooth --options REPORT.json`), as a
// MeshLab filter script or a PDAL pipeline file replays a processing chain.
#pragma once

#include <string>
#include <vector>

namespace gls::cli {

/// The command-line arguments that set the options recorded in `report_file`'s "options"
/// (what `--report` writes), leaving out every option that `given` (the user's own arguments)
/// sets, so that options given on the command line take precedence. Throws UsageError naming
/// the file when it cannot be read, is not JSON, has no "options", or records an option the
/// command line cannot set to a value other than its default.
std::vector<std::string> replayed_arguments(const std::string& report_file, const std::vector<std::string>& given);

}  // namespace gls::cli
