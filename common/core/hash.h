#pragma once
// 64-bit FNV-1a (Fowler, Noll, Vo): the one hash of the project's checksums, checkpoint records, input hashes
// and scene identity. Not cryptographic: it catches accidents (a wrong file, a torn write), not forgery.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace rsmref {

inline constexpr uint64_t kFnv1a64Offset = 0xcbf29ce484222325ull;

inline uint64_t fnv1a64Update(uint64_t h, const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

// 16 lower-case hex digits.
inline std::string hex64(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// FNV-1a 64, incrementally; vectors and strings are prefixed with their length so that concatenations differ.
class Hasher {
 public:
  Hasher& bytes(const void* data, size_t size) {
    h_ = fnv1a64Update(h_, data, size);
    return *this;
  }
  template <class T>
  Hasher& vector(const std::vector<T>& v) {
    const uint64_t n = v.size();
    bytes(&n, sizeof(n));
    return bytes(v.data(), v.size() * sizeof(T));
  }
  Hasher& string(const std::string& s) {
    const uint64_t n = s.size();
    bytes(&n, sizeof(n));
    return bytes(s.data(), s.size());
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = kFnv1a64Offset;
};

}  // namespace rsmref
