#include "startrail/core/huge_pages.h"

#include <cstdint>
#include <cstdlib>

#if defined(__GLIBC__) && defined(__linux__)
#include <malloc.h>
#include <sys/mman.h>
#endif

namespace startrail {

bool use_huge_pages_for_heap(std::size_t reserve_bytes) {
#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  // Every block from the main heap (brk): large ones too (they would each get a fresh mmap,
  // faulted page by page), those of other threads too (their arenas are separate mmaps).
  mallopt(M_MMAP_MAX, 0);  // no block gets its own mmap
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_TRIM_THRESHOLD, -1);  // never give the heap's top back (it would lose the advice)
  // Grow the heap by the reserve (malloc writes only the block's header), mark the 2 MB
  // aligned part of it for huge pages, and give it back to the heap's free top.
  void* block = std::malloc(reserve_bytes);
  if (!block) return false;
  const auto begin = (reinterpret_cast<std::uintptr_t>(block) + kHuge) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(block) + reserve_bytes) & ~(kHuge - 1);
  const bool ok =
      end > begin && madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE) == 0;
  std::free(block);
  return ok;
#else
  (void)reserve_bytes;
  return false;
#endif
}

}  // namespace startrail
