#include "pages.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>

namespace gls {

void populate_pages(void* data, std::size_t bytes) {
#ifdef MADV_POPULATE_WRITE
    constexpr std::size_t min_bytes = std::size_t{8} << 20, chunk = std::size_t{2} << 20;
    if (bytes < min_bytes) return;
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    // Whole pages inside the range: a page it shares with its neighbours is theirs to touch.
    const std::uintptr_t first = (reinterpret_cast<std::uintptr_t>(data) + page - 1) / page * page;
    const std::uintptr_t last = (reinterpret_cast<std::uintptr_t>(data) + bytes) / page * page;
    if (last <= first) return;
    const auto chunks = static_cast<std::int64_t>((last - first + chunk - 1) / chunk);
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < chunks; ++k) {
        const std::uintptr_t begin = first + static_cast<std::uintptr_t>(k) * chunk;
        const std::uintptr_t end = begin + chunk < last ? begin + chunk : last;
        // A refusal (an old kernel, no memory yet) leaves the pages to be touched later.
        ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_POPULATE_WRITE);
    }
#else
    (void)data;
    (void)bytes;
#endif
}

}  // namespace gls
