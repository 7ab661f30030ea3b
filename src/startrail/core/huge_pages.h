#pragma once
// Process-wide: large buffers in memory backed by transparent huge pages (2 MB), for a
// command-line process that reads a few frames and exits.
//
// Why: the first write to each fresh 4 KB page is a page fault, and on this project's
// (virtual) machines a fault costs 5–19 µs; a 1024² frame's buffers (the file's bytes,
// 2 MB, and the float image, 4 MB, each written once) are ~2,700 pages, 15–50 ms of a
// one-frame `startrail extract` whose extraction takes 2 ms. Measured (8 MB, first write,
// loaded machine): 38 ms in 4 KB pages, 19 ms pre-faulted with MAP_POPULATE, 0.8–1.3 ms in
// 2 MB pages.
//
// How (glibc without AddressSanitizer; elsewhere a no-op): allocations of any size come from the
// main heap (no per-block mmap, one arena for all threads, no trimming), and the heap is grown once
// by `reserve_bytes` of address space marked MADV_HUGEPAGE, not touched: pages are only made when
// written, so memory use grows only by what is used (in 2 MB steps). Where the kernel's THP mode is
// "never", or the heap cannot be grown, nothing changes but the malloc settings. Call it first in
// main(), before any thread starts; never from library code.
#include <cstddef>

namespace startrail {

// Returns whether the huge-page range was set up.
bool use_huge_pages_for_heap(std::size_t reserve_bytes = std::size_t{512} << 20);

}  // namespace startrail
