// Fresh memory costs 0.3-0.8 GB/s to touch on these virtual machines and about twice that
// with transparent huge pages, which glibc's malloc only requests when the tunable
// glibc.malloc.hugetlb=1 is set before the process starts. So the programs re-execute
// themselves once with it set; if that fails they simply go on.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace gls {

inline void reexec_with_huge_pages(char** argv) {
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
    std::string value = tunables && *tunables ? std::string(tunables) + ":" : std::string();
    value += "glibc.malloc.hugetlb=1";
    if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
    execv("/proc/self/exe", argv);
}

}  // namespace gls
