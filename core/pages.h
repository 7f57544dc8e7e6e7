// gls core: big buffers backed by memory on every thread. On these virtual machines the first
// write to a fresh page costs far more than the passes over it (0.3-0.8 GB/s on one thread,
// about twice that on two; a cold 1M-vertex run spent a quarter of its CPU clearing pages),
// and std::vector clears what it grows into on one thread.
#pragma once

#include <cstddef>
#include <vector>

namespace gls {

/// Has the kernel back [data, data + bytes) with pages now, the range split across the
/// threads (madvise MADV_POPULATE_WRITE, Linux 5.14). The bytes are not read or written. Does
/// nothing below 8 MiB, where starting the threads costs more, or where the kernel refuses.
void populate_pages(void* data, std::size_t bytes);

/// `v.resize(count)`: new elements value-initialised (zero for numbers), after the storage
/// it grows into has been populated by every thread (populate_pages()). For buffers sized
/// once: it reserves exactly `count`, without std::vector's geometric growth.
template <typename T>
void resize_populated(std::vector<T>& v, std::size_t count) {
    if (count > v.capacity()) {
        v.reserve(count);
        populate_pages(v.data() + v.size(), (count - v.size()) * sizeof(T));
    }
    v.resize(count);
}

/// `count` value-initialised elements, their storage populated by every thread.
template <typename T>
std::vector<T> populated(std::size_t count) {
    std::vector<T> v;
    resize_populated(v, count);
    return v;
}

}  // namespace gls
