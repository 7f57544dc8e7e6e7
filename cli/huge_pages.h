// Fresh memory costs 0.3-0.8 GB/s to touch on these virtual machines and about twice that
// with transparent huge pages, which glibc's malloc only requests when the tunable
// glibc.malloc.hugetlb=1 is set before the process starts. So the programs re-execute
// themselves once with it set (if that fails they simply go on) — but only when the run will
// touch enough memory to repay a second start of the process (about 0.1 s here).
#pragma once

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

inline void reexec_with_huge_pages(char** argv) {
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
    std::string value = tunables && *tunables ? std::string(tunables) + ":" : std::string();
    value += "glibc.malloc.hugetlb=1";
    if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
    execv("/proc/self/exe", argv);
}

}  // namespace gls
