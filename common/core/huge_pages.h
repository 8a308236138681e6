#pragma once
// Transparent huge pages for the rasterizer's large arrays, read at random (textures without mipmaps, whose
// lookups jump across rows; the scene's vertices through the triangles' indices; the transformed vertices) or
// written once per frame (the RSM and G-buffer channels): with 4 KiB pages most such accesses miss the TLB, and in
// a virtual machine a page walk costs hundreds of cycles; a fresh buffer faults once per 2 MiB instead of per
// 4 KiB (docs/results.md, issue 32). A hint only: contents are the same, and nothing changes where the kernel
// declines (THP off, no Linux).
#include <cstddef>
#include <vector>

namespace rsmref {

// Asks the kernel to back the whole 2 MiB pages inside [p, p + bytes) with huge pages. Effective for memory not
// yet touched (the first write faults a huge page in); memory already written is left to the kernel's
// khugepaged.
void adviseHugePages(const void* p, size_t bytes);

// v.resize(n) with the new storage advised first (capacity reserved, advised, then value-initialised).
template <class T>
void resizeAdvisingHugePages(std::vector<T>& v, size_t n) {
  if (n > v.capacity()) {
    std::vector<T> fresh;
    fresh.reserve(n);
    adviseHugePages(fresh.data(), n * sizeof(T));
    fresh.assign(v.begin(), v.end());
    v.swap(fresh);
  }
  v.resize(n);
}

// v's elements moved to freshly advised storage (for arrays built by push_back, already touched).
template <class T>
void moveToHugePages(std::vector<T>& v) {
  if (v.size() * sizeof(T) < (size_t(2) << 20)) return;  // below one huge page: nothing to gain
  std::vector<T> fresh;
  fresh.reserve(v.size());
  adviseHugePages(fresh.data(), v.size() * sizeof(T));
  fresh.assign(v.begin(), v.end());
  v.swap(fresh);
}

}  // namespace rsmref
