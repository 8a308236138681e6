#include "common/scene/scene_hash.h"

#include <fstream>

#include "common/core/error.h"
#include "common/core/hash.h"
#include "common/scene/gltf_loader.h"

namespace rsmref {

std::string sceneContentHash(const std::vector<std::string>& files) {
  uint64_t h = kFnv1a64Offset;
  std::vector<char> buffer(1 << 20);
  for (const std::string& file : files) {
    std::ifstream f(file, std::ios::binary);
    if (!f) throw InputError(file, "cannot open to hash the scene");
    while (f.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) || f.gcount() > 0)
      h = fnv1a64Update(h, buffer.data(), static_cast<size_t>(f.gcount()));
    if (f.bad()) throw InputError(file, "cannot read to hash the scene");
  }
  return "fnv1a64:" + hex64(h);
}

std::string sceneHash(const std::string& gltfPath) { return loadGltf(gltfPath).contentHash; }

}  // namespace rsmref
