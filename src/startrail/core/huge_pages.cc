#include "startrail/core/huge_pages.h"

#include <cstdint>
#include <cstdlib>

#if defined(__GLIBC__) && defined(__linux__)
#include <malloc.h>
#include <sys/mman.h>
#endif

namespace startrail {

bool use_huge_pages_for_heap(std::size_t reserve_bytes) {
#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_HUGEPAGE) && \
    !defined(__SANITIZE_ADDRESS__)  // AddressSanitizer has its own allocator
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  // Every block from the main heap (brk): large ones too (they would each get a fresh mmap,
  // faulted page by page), those of other threads too (their arenas are separate mmaps).
  mallopt(M_MMAP_MAX, 0);  // no block gets its own mmap
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_TRIM_THRESHOLD, -1);  // never give the heap's top back (it would lose the advice)
  // Grow the heap by the reserve (malloc writes only the block's header) and mark its 2 MB
  // aligned part for huge pages. Then shrink the block in place to end just where that part
  // begins, so the heap's free top starts there: later blocks, from the first, are in huge
  // pages (with the whole reserve freed, the first up to 2 MB would be 4 KB pages, up to
  // 512 faults). The kept head is never written: address space, not memory.
  void* block = std::malloc(reserve_bytes);
  if (!block) return false;
  const auto at = reinterpret_cast<std::uintptr_t>(block);
  const auto begin = (at + kHuge) & ~(kHuge - 1);
  const auto end = (at + reserve_bytes) & ~(kHuge - 1);
  if (!(end > begin) || madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE) != 0) {
    std::free(block);
    return false;
  }
  // glibc's chunk of a block starts 16 bytes before it and is 8 bytes longer than asked.
  static void* head = nullptr;  // kept for the process's life (reachable: no leak report)
  head = std::realloc(block, begin - at + 8);
  return head != nullptr;
#else
  (void)reserve_bytes;
  return false;
#endif
}

}  // namespace startrail
