// Global operator new of the endoproto programs (linked into each executable, never into a
// stage library): blocks of 4 MiB and more are advised for transparent huge pages (madvise
// MADV_HUGEPAGE, the kernel's "madvise" THP mode, Debian's default), as numpy does for its large
// arrays. The programs' big buffers (volumes, masks, distance grids, the bytes of a file as
// read) are each written once from end to end: with 4 KiB pages every page is a fault, which on
// a virtual machine costs ~10 us (a 512^3 float grid: 131,072 faults, seconds), with 2 MiB pages
// 512 times fewer. Measured on the 512^3 devoxelise benchmark: 18.3 s -> 9.0 s, the EDT
// 4.1 -> 1.8 s; centreline on the aorta: ~60 ms of a ~120 ms run.
// Such a block comes from aligned_alloc on a 2 MiB boundary, rounded up to whole 2 MiB pages (at
// most 2 MiB more per block), and goes back through free like any other; the advice only marks
// its pages eligible, so it is a no-op where THP is off. The same bytes, the same results. Left
// out under AddressSanitizer, whose own operator new checks new/delete pairing.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ENDOPROTO_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define ENDOPROTO_ASAN 1
#endif

#if !defined(ENDOPROTO_ASAN)
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;
constexpr std::size_t kAdviseFrom = std::size_t{4} << 20;

std::size_t whole_huge_pages(std::size_t n) { return (n + kHugePage - 1) & ~(kHugePage - 1); }

}  // namespace

void* operator new(std::size_t n) {
  if (n == 0) n = 1;
  for (;;) {
    // A big block starts on a 2 MiB boundary and spans whole 2 MiB pages: then all of it can be
    // huge pages (malloc's own placement left a few MiB of 4 KiB pages at its ends, and on a
    // virtual machine 4 KiB pages cost even once touched: a 9 MB grid zeroed and read in 5 ms
    // aligned, 12-15 ms not). free() takes aligned blocks as it takes any other.
    const bool big = n >= kAdviseFrom;
    void* p = big ? std::aligned_alloc(kHugePage, whole_huge_pages(n)) : std::malloc(n);
    if (p) {
      if (big) (void)::madvise(p, whole_huge_pages(n), MADV_HUGEPAGE);
      return p;
    }
    const std::new_handler handler = std::get_new_handler();
    if (!handler) throw std::bad_alloc();
    handler();
  }
}

void* operator new[](std::size_t n) { return ::operator new(n); }

void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return ::operator new(n);
  } catch (...) {
    return nullptr;
  }
}

void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return ::operator new(n);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

#endif  // !ENDOPROTO_ASAN
