#pragma once
// glTF 2.0 (.gltf with external or data: URI buffers, .glb) -> one flat world-space Scene.
//
// What is read: the default scene's node hierarchy (TRS or matrix, composed to world space; normals by the
// inverse transpose, winding flipped where the determinant is negative), TRIANGLES primitives (indexed u8/u16/u32
// or not; other modes are skipped with a warning), POSITION, NORMAL (flat face normals where absent, as the glTF
// spec requires), TEXCOORD_0 (float or normalized u8/u16), materials (baseColorFactor x baseColorTexture decoded
// from sRGB with the exact EOTF, sampler wrap modes, alphaMode/alphaCutoff, doubleSided; metallic/roughness are
// ignored: everything is Lambertian), KHR_lights_punctual spot and directional lights (intensity read
// radiometrically: W/sr for spot, W/m² for directional), perspective cameras.
//
// Bad input is refused with an InputError naming the file and the problem, before anything large is allocated:
// malformed GLB containers, invalid JSON, accessor/buffer-view bounds, index ranges, index counts that are not a
// multiple of 3, non-finite positions, node cycles and shared nodes, unsupported extensionsRequired (Draco,
// meshopt: decompress first), image/buffer URIs that are absolute, remote or escape the scene's folder (checked
// before tinygltf opens anything), and scenes over the triangle or texture budgets of LoadLimits.
#include <cstdint>
#include <string>

#include "common/scene/scene.h"

namespace rsmref {

// The largest |world coordinate| a vertex may have once its node transforms are applied. Embree refuses (with an
// assertion, not an error) rays whose origin or direction components exceed FLT_LARGE = 1.844e18 (RayK::valid),
// and a segment's direction spans the scene; 1e16 leaves a factor of 100 for both. A scene beyond it is in the
// wrong units (or scaled by mistake): the loader refuses it with the coordinate it found.
inline constexpr double kMaxWorldCoordinate = 1e16;

struct LoadLimits {
  // Triangles after instancing (a mesh used by n nodes counts n times). ~110 bytes each once loaded.
  int64_t maxTriangles = 50'000'000;
  // Decoded base-colour texels over all textures (16 bytes each as linear RGBA float, and 4 more as 8-bit code
  // values for 8-bit images): 2^26 = 1.25 GiB.
  int64_t maxTexturePixels = int64_t(1) << 26;
};

// Throws InputError(path, problem) for every kind of bad input; never crashes on a malformed file.
Scene loadGltf(const std::string& path, const LoadLimits& limits = {});

}  // namespace rsmref
