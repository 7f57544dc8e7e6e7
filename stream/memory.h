// gls stream: how much memory a run may use. The default budget follows what the machine,
// the container and the batch job allow, and the budget bounds the whole process: the code
// and libraries' resident pages are set aside before the buffers are sized.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

namespace gls {

/// Memory this process may use: the smallest of physical memory, the cgroup's limit (v2
/// `memory.max`, v1 `memory.limit_in_bytes`, of the cgroup in /proc/self/cgroup and its
/// ancestors) and this task's share of the Slurm job (`SLURM_MEM_PER_NODE` MiB divided among
/// the node's tasks, or `SLURM_MEM_PER_CPU` MiB x `SLURM_CPUS_PER_TASK`, else x the node's
/// CPUs divided among its tasks).
std::uint64_t available_memory();
/// The same from given sources, for tests: `physical` bytes, the text of /proc/self/cgroup,
/// the cgroup file system's root (/sys/fs/cgroup) and an environment lookup.
std::uint64_t available_memory(std::uint64_t physical, const std::string& proc_self_cgroup,
                               const std::string& cgroup_root,
                               const std::function<const char*(const char*)>& environment);
/// A quarter of available_memory().
std::uint64_t default_memory_budget();
/// `budget`, or default_memory_budget() when it is 0.
std::uint64_t resolve_memory_budget(std::uint64_t budget);

/// Resident bytes that gls's code, libraries, thread stacks and runtime take before any mesh
/// is read (measured: 21-24 MiB for `gls smooth` on a tiny mesh with 2 threads); fixed, so
/// that nothing sized from the budget depends on the machine's state.
constexpr std::uint64_t process_overhead_bytes = 32ull << 20;
/// What the out-of-core buffers may use of `budget`: the budget less process_overhead_bytes
/// (half the budget when it is below twice that).
std::uint64_t working_budget(std::uint64_t budget);

}  // namespace gls
