#pragma once
// One flat, world-space triangle scene shared by the rasterizer and Embree. Loaders (glTF) and generators
// produce it; nothing downstream sees glTF.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace rsmref {

enum class WrapMode { Repeat, ClampToEdge, MirroredRepeat };
// The glTF sampler's magnification filter (NEAREST 9728, LINEAR 9729; LINEAR when the sampler gives none). There
// are no mipmaps, so it is the filter of every lookup (docs/conventions.md §3).
enum class TextureFilter { Linear, Nearest };

// A texture decoded to linear RGBA float (sRGB base colour textures are decoded on load).
struct Texture {
  int width = 0, height = 0;
  std::vector<glm::vec4> texels;  // row 0 = top row of the image (glTF UV (0,0) is the top-left corner)
  // The same texels as 8-bit code values (R, G, B, A in bytes 0..3), with each channel's float for every code
  // (fromCode[channel][code]): texels[i][c] == fromCode[c][code c of codes[i]] exactly. sampleBilinear reads these
  // where present, a quarter of the bytes (texture reads miss the cache: there are no mipmaps) for the same
  // floats. The loader fills them for 8-bit images; empty otherwise.
  std::vector<uint32_t> codes;
  std::array<std::array<float, 256>, 4> fromCode{};
  WrapMode wrapS = WrapMode::Repeat, wrapT = WrapMode::Repeat;
  TextureFilter filter = TextureFilter::Linear;
  std::string name;
};

// Bilinear lookup with the texture's wrap modes; uv in glTF convention.
glm::vec4 sampleBilinear(const Texture& texture, glm::vec2 uv);
// The texel uv falls in (texel i covers [i, i + 1) / size, OpenGL's GL_NEAREST), with the wrap modes.
glm::vec4 sampleNearest(const Texture& texture, glm::vec2 uv);
// The lookup every renderer of rsmref makes (rasterizer, Embree's alpha test, the reference): the texture's own
// filter.
glm::vec4 sampleTexture(const Texture& texture, glm::vec2 uv);

enum class AlphaMode { Opaque, Mask, Blend };

// Everything is Lambertian: albedo = baseColorFactor × baseColorTexture (metallic/roughness are ignored).
struct Material {
  std::string name;
  glm::vec4 baseColorFactor{1.0f};
  int baseColorTexture = -1;  // index into Scene::textures, -1 = none
  AlphaMode alphaMode = AlphaMode::Opaque;
  float alphaCutoff = 0.5f;
  bool doubleSided = false;
};

// KHR_lights_punctual's three types. A point light's RSM is a cube of six 90° faces (common/raster/cube_faces.h).
enum class LightType { Spot, Directional, Point };

struct Light {
  std::string name;
  LightType type = LightType::Spot;
  glm::vec3 position{0.0f};                // world, spot and point
  glm::vec3 direction{0.0f, -1.0f, 0.0f};  // world, unit: the direction the light travels (not for point)
  glm::vec3 color{1.0f};
  // Spot: radiant intensity on the axis, W/sr. Point: radiant intensity in every direction, W/sr. Directional:
  // irradiance on a surface facing the light, W/m².
  float intensity = 1.0f;
  float innerConeAngle = 0.0f;            // radians, spot only (glTF default 0)
  float outerConeAngle = 0.78539816339f;  // radians, spot only (glTF default π/4)
  // Directional only: half-extent of the orthographic RSM frustum in world units (0 = fit the scene bounds).
  float orthoHalfExtent = 0.0f;
};

// The widest vertical field of view the rasterizer takes (tan(yfov/2) stays below about 630), in degrees as the
// setup file and --yfov give it.
inline constexpr double kMaxCameraYfovDegrees = 179.0;

struct Camera {
  std::string name;
  glm::vec3 eye{0.0f, 0.0f, 1.0f};
  glm::vec3 target{0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float yfov = 0.8f;  // vertical field of view, radians, in (0, kMaxCameraYfovDegrees]
  int width = 512, height = 512;
  float znear = 0.0f, zfar = 0.0f;  // 0 = derived from the scene bounds
};

struct Bounds3 {
  glm::vec3 lower{1e30f}, upper{-1e30f};
  void extend(const glm::vec3& p);
  bool empty() const { return lower.x > upper.x; }
  glm::vec3 diagonal() const { return empty() ? glm::vec3(0.0f) : upper - lower; }
  glm::vec3 center() const { return 0.5f * (lower + upper); }
};

struct Scene {
  std::string sourcePath;
  // Every file the scene was read from: the glTF and its external buffers and images (outputs must not be these).
  std::vector<std::string> inputFiles;
  // The scene's identity: sceneContentHash(inputFiles) (common/scene/scene_hash.h), not the path's spelling.
  std::string contentHash;
  // Vertices, world space. normals are unit length; texcoords are (0,0) where the mesh had none.
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
  std::vector<glm::vec2> texcoords;
  std::vector<uint32_t> indices;           // 3 per triangle, into the vertex arrays
  std::vector<uint32_t> triangleMaterial;  // one per triangle, into materials
  std::vector<Material> materials;         // never empty once loaded (a default white material is added)
  std::vector<Texture> textures;
  std::vector<Light> lights;
  std::vector<Camera> cameras;
  Bounds3 bounds;
  std::vector<std::string> warnings;

  size_t triangleCount() const { return indices.size() / 3; }
  // Albedo (linear RGB) and alpha at a point of a triangle given its interpolated uv.
  glm::vec4 baseColor(uint32_t triangle, glm::vec2 uv) const;
};

}  // namespace rsmref
