#pragma once
// Scene identity by content: the bytes of the glTF file and of every external buffer and image it references,
// so a scene named by a relative path, an absolute path, a symbolic link or a copy on another machine is the
// same scene, and an edited buffer is not (docs/reference.md, "Slices and checkpoints").
#include <string>
#include <vector>

namespace rsmref {

// FNV-1a 64 over the bytes of each file in turn, "fnv1a64:<16 hex digits>". The loader passes the glTF (or GLB)
// first, then the external buffers, then the external images, in the order the JSON lists them
// (Scene::inputFiles). Throws InputError naming a file that cannot be read.
std::string sceneContentHash(const std::vector<std::string>& files);

// The content hash of the scene at gltfPath: loadGltf(gltfPath).contentHash (golden manifests).
std::string sceneHash(const std::string& gltfPath);

}  // namespace rsmref
