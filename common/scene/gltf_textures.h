#pragma once
// The glTF loader's materials (gltf_loader.h): base-colour factor, alpha mode and cutoff, double-sidedness, and
// the base-colour texture with its sampler's wrap modes, decoded from sRGB with the exact EOTF within the
// texture budget. Internal to common/scene.
#include <cstdint>
#include <map>
#include <vector>

#include "common/scene/gltf_accessors.h"
#include "common/scene/scene.h"

namespace rsmref::gltf {

// The images tinygltf left encoded (its image loader only keeps the bytes), by image index.
using EncodedImages = std::map<int, std::vector<unsigned char>>;

// Appends every material of the model to scene.materials (in the file's order, so glTF material i is scene
// material i) and the textures they use to scene.textures. maxTexturePixels: LoadLimits::maxTexturePixels.
void readMaterials(const Loader& L, const EncodedImages& images, int64_t maxTexturePixels, Scene& scene);

}  // namespace rsmref::gltf
