#include "common/scene/mesh_weld.h"

#include <cstring>
#include <vector>

namespace rsmref {

void weldVertices(Scene& scene, uint32_t base, size_t firstIndex) {
  const size_t n = scene.positions.size() - base;
  if (n < 2) return;
  struct Key {
    glm::vec3 p, nrm;
    glm::vec2 uv;
  };
  auto keyOf = [&](size_t v) { return Key{scene.positions[v], scene.normals[v], scene.texcoords[v]}; };
  auto hashOf = [](const Key& k) {
    uint32_t w[8];
    std::memcpy(w, &k, sizeof w);
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (uint32_t x : w) h = (h ^ x) * 0xff51afd7ed558ccdull;
    return h ^ (h >> 29);
  };
  static_assert(sizeof(Key) == 32, "Key is compared as bytes");
  size_t capacity = 16;
  while (capacity < 2 * n) capacity *= 2;
  std::vector<uint32_t> table(capacity, UINT32_MAX);  // new vertex numbers (relative to base)
  std::vector<uint32_t> remap(n);
  uint32_t kept = 0;
  for (size_t v = 0; v < n; ++v) {
    const Key k = keyOf(base + v);
    size_t slot = hashOf(k) & (capacity - 1);
    while (true) {
      const uint32_t e = table[slot];
      if (e == UINT32_MAX) {
        // A new vertex: moved down to its new number (never above v, so nothing unread is overwritten).
        table[slot] = kept;
        scene.positions[base + kept] = k.p;
        scene.normals[base + kept] = k.nrm;
        scene.texcoords[base + kept] = k.uv;
        remap[v] = kept++;
        break;
      }
      const Key other = keyOf(base + e);
      if (std::memcmp(&other, &k, sizeof k) == 0) {
        remap[v] = e;
        break;
      }
      slot = (slot + 1) & (capacity - 1);
    }
  }
  scene.positions.resize(base + kept);
  scene.normals.resize(base + kept);
  scene.texcoords.resize(base + kept);
  for (size_t i = firstIndex; i < scene.indices.size(); ++i) scene.indices[i] = base + remap[scene.indices[i] - base];
}

}  // namespace rsmref
