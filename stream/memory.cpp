// Memory limits of the machine, the container and the batch job.
#include "memory.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

namespace gls {
namespace {

constexpr std::uint64_t unlimited = std::numeric_limits<std::uint64_t>::max();

std::uint64_t physical_memory() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 8ull << 30;
}

// A limit file's number; "max", a missing file or garbage: no limit.
std::uint64_t limit_in(const std::string& file) {
    std::ifstream in(file);
    std::string text;
    if (!(in >> text)) return unlimited;
    char* end = nullptr;
    const unsigned long long value = std::strtoull(text.c_str(), &end, 10);
    return *end == '\0' && value > 0 ? value : unlimited;
}

// The cgroup limits of every line of /proc/self/cgroup ("ID:CONTROLLERS:PATH"): v2 has an
// empty controller list, v1 names "memory".
std::uint64_t cgroup_limit(const std::string& proc_self_cgroup, const std::string& root) {
    std::uint64_t limit = unlimited;
    std::istringstream lines(proc_self_cgroup);
    for (std::string line; std::getline(lines, line);) {
        const auto first = line.find(':'), second = line.find(':', first + 1);
        if (first == std::string::npos || second == std::string::npos) continue;
        const std::string controllers = line.substr(first + 1, second - first - 1), path = line.substr(second + 1);
        if (controllers.empty()) {
            limit = std::min({limit, limit_in(root + path + "/memory.max"), limit_in(root + "/unified" + path + "/memory.max")});
        } else if (("," + controllers + ",").find(",memory,") != std::string::npos) {
            limit = std::min(limit, limit_in(root + "/memory" + path + "/memory.limit_in_bytes"));
        }
    }
    return limit;
}

std::uint64_t mebibytes(const char* text) {
    if (!text || !*text) return unlimited;
    char* end = nullptr;
    const unsigned long long value = std::strtoull(text, &end, 10);
    // Slurm may append a unit letter; its plain numbers are MiB.
    const std::string unit = end;
    const std::uint64_t scale = unit == "G" ? 1ull << 30 : unit == "T" ? 1ull << 40 : unit.empty() || unit == "M" ? 1ull << 20 : 0;
    return value > 0 && scale ? value * scale : unlimited;
}

std::uint64_t slurm_limit(const std::function<const char*(const char*)>& environment) {
    const std::uint64_t per_node = mebibytes(environment("SLURM_MEM_PER_NODE"));
    const std::uint64_t per_cpu = mebibytes(environment("SLURM_MEM_PER_CPU"));
    const char* cpus = environment("SLURM_CPUS_ON_NODE");
    const std::uint64_t cpu_count = cpus && *cpus ? std::strtoull(cpus, nullptr, 10) : 0;
    return std::min(per_node, per_cpu != unlimited && cpu_count > 0 ? per_cpu * cpu_count : unlimited);
}

}  // namespace

std::uint64_t available_memory(std::uint64_t physical, const std::string& proc_self_cgroup,
                               const std::string& cgroup_root,
                               const std::function<const char*(const char*)>& environment) {
    return std::min({physical, cgroup_limit(proc_self_cgroup, cgroup_root), slurm_limit(environment)});
}

std::uint64_t available_memory() {
    std::ifstream in("/proc/self/cgroup");
    std::stringstream text;
    text << in.rdbuf();
    return available_memory(physical_memory(), text.str(), "/sys/fs/cgroup",
                            [](const char* name) { return static_cast<const char*>(std::getenv(name)); });
}

std::uint64_t default_memory_budget() { return available_memory() / 4; }

std::uint64_t resolve_memory_budget(std::uint64_t budget) { return budget ? budget : default_memory_budget(); }

std::uint64_t working_budget(std::uint64_t budget) {
    // Below twice the overhead (tests with absurdly small buffers), half of it.
    return budget > 2 * process_overhead_bytes ? budget - process_overhead_bytes : budget / 2;
}

}  // namespace gls
