// The huge-page hint (common/core/huge_pages.h) keeps every value and only moves storage; where the kernel takes
// the hint (THP in madvise or always mode), the advised storage is backed by huge pages once written.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/core/huge_pages.h"

namespace rsmref {
namespace {

// The kB of AnonHugePages in this process's mapping that holds address p (/proc/self/smaps), or -1 where it
// cannot be read.
long hugeKilobytesAt(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  if (!smaps) return -1;
  const uintptr_t a = reinterpret_cast<uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  }
  return -1;
}

std::string thpMode() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string s;
  std::getline(f, s);
  return s;
}

TEST(HugePages, ResizeKeepsTheValuesAndValueInitialisesTheRest) {
  std::vector<uint32_t> v = {7, 8, 9};
  resizeAdvisingHugePages(v, size_t(3) << 20);  // 12 MiB: storage moves
  ASSERT_EQ(v.size(), size_t(3) << 20);
  EXPECT_EQ(v[0], 7u);
  EXPECT_EQ(v[1], 8u);
  EXPECT_EQ(v[2], 9u);
  size_t nonzero = 0;
  for (size_t i = 3; i < v.size(); ++i) nonzero += v[i] != 0;
  EXPECT_EQ(nonzero, 0u);
  const uint32_t* storage = v.data();
  resizeAdvisingHugePages(v, 5);  // shrinking keeps the storage, as resize does
  EXPECT_EQ(v.data(), storage);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[2], 9u);
  EXPECT_EQ(v[4], 0u);
}

TEST(HugePages, MoveKeepsTheValues) {
  std::vector<float> v(size_t(1) << 20);  // 4 MiB
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i) * 0.5f;
  const std::vector<float> before = v;
  moveToHugePages(v);
  EXPECT_EQ(v, before);
  std::vector<float> small = {1.0f, 2.0f};  // below one huge page: left where it is
  const float* storage = small.data();
  moveToHugePages(small);
  EXPECT_EQ(small.data(), storage);
}

TEST(HugePages, AdvisedStorageIsBackedByHugePagesWhereTheKernelTakesTheHint) {
  const std::string mode = thpMode();
  if (mode.find("[never]") != std::string::npos || mode.empty())
    GTEST_SKIP() << "transparent huge pages are off here (" << (mode.empty() ? "no THP" : mode) << ")";
  std::vector<uint8_t> v;
  resizeAdvisingHugePages(v, size_t(16) << 20);  // written (zeroed) after the advice
  const long kb = hugeKilobytesAt(v.data() + (size_t(8) << 20));
  if (kb < 0) GTEST_SKIP() << "/proc/self/smaps is not readable";
  // The kernel may decline under memory pressure (no free 2 MiB block), so at least one of the seven whole huge
  // pages inside 16 MiB, not all.
  EXPECT_GE(kb, 2048) << "THP mode " << mode;
}

}  // namespace
}  // namespace rsmref
