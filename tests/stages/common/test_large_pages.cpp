// The programs' operator new (stages/common/large_pages.cpp) places blocks of 4 MiB and more on
// 2 MiB boundaries and advises them for transparent huge pages. Truth: the kernel's own account of
// the mapping, the VmFlags line of /proc/self/smaps ("hg" = MADV_HUGEPAGE), at the block's ends.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/sanitizers.hpp"

namespace {

// The VmFlags of the mapping that holds `address`, empty when none does.
[[maybe_unused]] std::string vm_flags_at(const void* address) {
  const auto a = reinterpret_cast<std::uintptr_t>(address);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = a >= lo && a < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line.substr(8) + " ";
  }
  return {};
}

[[maybe_unused]] const void* first_huge_page(const void* p) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  return reinterpret_cast<const void*>((reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1));
}

}  // namespace

TEST(LargePages, BigBlocksAreAdvisedSmallOnesAreNot) {
#if defined(ENDOPROTO_TEST_ASAN)
  GTEST_SKIP() << "AddressSanitizer keeps its own operator new";
#else
  std::ifstream probe("/proc/self/smaps");
  if (!probe) GTEST_SKIP() << "no /proc/self/smaps";
  const std::vector<float> grid(std::size_t{4} << 20, 1.5f);  // 16 MiB through operator new
  ASSERT_EQ(grid[12345], 1.5f);
  // The block starts on a 2 MiB boundary, so that all of it, ends included, can be huge pages.
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(grid.data()) % (std::uintptr_t{2} << 20), 0u);
  EXPECT_NE(vm_flags_at(grid.data()).find(" hg "), std::string::npos) << vm_flags_at(grid.data());
  EXPECT_NE(vm_flags_at(&grid.back()).find(" hg "), std::string::npos) << vm_flags_at(&grid.back());
  const std::unique_ptr<char[]> block(new char[std::size_t{6} << 20]);
  EXPECT_NE(vm_flags_at(first_huge_page(block.get())).find(" hg "), std::string::npos);
  const std::unique_ptr<char[]> small(new char[std::size_t{1} << 20]);  // below 4 MiB: left alone
  const std::string flags = vm_flags_at(small.get());
  ASSERT_FALSE(flags.empty());
  EXPECT_EQ(flags.find(" hg "), std::string::npos) << flags;
#endif
}
