// Fresh memory costs 0.3-0.8 GB/s to touch on these virtual machines and about twice that
// with transparent huge pages, which glibc's malloc only requests when the tunable
// glibc.malloc.hugetlb=1 is set before the process starts. So the programs re-execute
// themselves once with it set (if that fails they simply go on) — but only when the run will
// touch enough memory to repay a second start of the process (about 0.1 s here).
#pragma once

#include <malloc.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace gls {

/// Whether `gls` with these arguments touches enough memory for huge pages to pay: a command
/// over a work directory, or one whose arguments name standard input or a file of at least
/// `min_input_bytes` (about 200k vertices).
inline bool wants_huge_pages(int argc, char** argv, std::uint64_t min_input_bytes = 8u << 20) {
    if (argc < 2) return false;
    const std::string command = argv[1];
    if (command == "solve-patches" || command == "blend") return true;
    if (command != "smooth" && command != "partition") return false;
    for (int i = 2; i < argc; ++i) {
        if (std::strcmp(argv[i], "-") == 0) return true;
        struct stat status {};
        if (::stat(argv[i], &status) == 0 && S_ISREG(status.st_mode) &&
            static_cast<std::uint64_t>(status.st_size) >= min_input_bytes)
            return true;
    }
    return false;
}

/// The allocator's settings for gls's way of using memory; before any thread starts.
/// - Patches allocate and free buffers of the same sizes over and over: freed memory stays in
///   the heap, since touching fresh pages costs more here than the solve's own passes.
/// - One arena for every thread: the threads' own arenas get no huge pages, so out of core,
///   where each thread solves its own patches, a 1M torus took 37,000 page faults against
///   1,500 (1.83 s against 1.60 s, medians of 5 alternating; in core 1.11 s either way).
inline void tune_allocator() {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    mallopt(M_ARENA_MAX, 1);
}

inline void reexec_with_huge_pages(char** argv) {
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
    std::string value = tunables && *tunables ? std::string(tunables) + ":" : std::string();
    value += "glibc.malloc.hugetlb=1";
    if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
    execv("/proc/self/exe", argv);
}

}  // namespace gls
