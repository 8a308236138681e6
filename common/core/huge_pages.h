#pragma once
// Transparent huge pages for large arrays read at random or written once per frame: the prepared RSM's records
// (16 MB at 512², twice what the second-level TLB covers in 4 KiB pages), textures without mipmaps, the scene's
// vertices read through the triangles' indices, the transformed vertices, the RSM and G-buffer channels. With
// 4 KiB pages most such accesses miss the TLB, and in a virtual machine a page walk costs hundreds of cycles; a
// fresh buffer faults once per 2 MiB instead of per 4 KiB (docs/results.md, issue 32). A hint only (Linux
// madvise, honoured where THP is "madvise" or "always"): the contents are the same, and nothing changes where the
// kernel declines (THP off, no Linux).
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

namespace rsmref {

inline constexpr size_t kHugePageBytes = size_t{2} << 20;

// Asks the kernel to back the whole 2 MiB pages inside [p, p + bytes) with huge pages. Effective for memory not
// yet touched (the first write faults a huge page in); memory already written is left to the kernel's
// khugepaged.
void adviseHugePages(const void* p, size_t bytes);

// An allocator whose buffers of at least one huge page are aligned to 2 MiB, rounded up to whole huge pages and
// advised (a container whose whole storage should be huge pages, e.g. the prepared RSM's records).
template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(size_t n) {
    if (n > static_cast<size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugePageBytes) return static_cast<T*>(::operator new(bytes, std::align_val_t(alignof(T))));
    const size_t rounded = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
    void* p = std::aligned_alloc(kHugePageBytes, rounded);
    if (!p) throw std::bad_alloc();
    adviseHugePages(p, rounded);
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t n) {
    if (n * sizeof(T) < kHugePageBytes)
      ::operator delete(p, std::align_val_t(alignof(T)));
    else
      std::free(p);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const {
    return false;
  }
};

// v.resize(n) with the new storage advised first (capacity reserved, advised, then value-initialised): for a
// plain std::vector whose type is part of an interface.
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
  if (v.size() * sizeof(T) < kHugePageBytes) return;  // below one huge page: nothing to gain
  std::vector<T> fresh;
  fresh.reserve(v.size());
  adviseHugePages(fresh.data(), v.size() * sizeof(T));
  fresh.assign(v.begin(), v.end());
  v.swap(fresh);
}

}  // namespace rsmref
