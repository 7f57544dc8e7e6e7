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

// The smallest limit `file` sets on the cgroup `path` or any of its ancestors (a systemd slice,
// a Slurm job above its steps, a Kubernetes pod above its containers).
std::uint64_t hierarchy_limit(const std::string& root, std::string path, const std::string& file) {
    std::uint64_t limit = unlimited;
    for (;;) {
        limit = std::min(limit, limit_in(root + (path == "/" ? "" : path) + "/" + file));
        if (path.empty() || path == "/") return limit;
        const auto slash = path.find_last_of('/');
        path = slash == 0 || slash == std::string::npos ? "/" : path.substr(0, slash);
    }
}

// The cgroup limits of every line of /proc/self/cgroup ("ID:CONTROLLERS:PATH"): v2 has an
// empty controller list, v1 names "memory". A path missing under the mount (v1 in a
// container without a cgroup namespace) still reaches the mount's own limit.
std::uint64_t cgroup_limit(const std::string& proc_self_cgroup, const std::string& root) {
    std::uint64_t limit = unlimited;
    std::istringstream lines(proc_self_cgroup);
    for (std::string line; std::getline(lines, line);) {
        const auto first = line.find(':'), second = line.find(':', first + 1);
        if (first == std::string::npos || second == std::string::npos) continue;
        const std::string controllers = line.substr(first + 1, second - first - 1), path = line.substr(second + 1);
        if (controllers.empty()) {
            limit = std::min({limit, hierarchy_limit(root, path, "memory.max"),
                              hierarchy_limit(root + "/unified", path, "memory.max")});
        } else if (("," + controllers + ",").find(",memory,") != std::string::npos) {
            limit = std::min(limit, hierarchy_limit(root + "/memory", path, "memory.limit_in_bytes"));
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
    const std::uint64_t scale = unit == "G"                   ? 1ull << 30
                                : unit == "T"                 ? 1ull << 40
                                : unit.empty() || unit == "M" ? 1ull << 20
                                                              : 0;
    return value > 0 && scale ? value * scale : unlimited;
}

std::uint64_t count_in(const char* text) {
    return text && *text ? std::strtoull(text, nullptr, 10) : 0;  // "2(x3)" reads as 2
}

// This task's share of the job's memory on this node: per node divided among the node's tasks,
// or per CPU times the task's CPUs.
std::uint64_t slurm_limit(const std::function<const char*(const char*)>& environment) {
    std::uint64_t tasks = count_in(environment("SLURM_NTASKS_PER_NODE"));
    if (tasks == 0) tasks = count_in(environment("SLURM_TASKS_PER_NODE"));
    tasks = std::max<std::uint64_t>(tasks, 1);
    const std::uint64_t per_node = mebibytes(environment("SLURM_MEM_PER_NODE"));
    const std::uint64_t per_cpu = mebibytes(environment("SLURM_MEM_PER_CPU"));
    std::uint64_t cpus = count_in(environment("SLURM_CPUS_PER_TASK"));
    if (cpus == 0) cpus = count_in(environment("SLURM_CPUS_ON_NODE")) / tasks;
    return std::min(per_node == unlimited ? unlimited : per_node / tasks,
                    per_cpu != unlimited && cpus > 0 ? per_cpu * cpus : unlimited);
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
