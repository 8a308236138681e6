#pragma once
// A point light's RSM is a cube map: six perspective faces of 90° (tan(half fov) = 1 exactly) sharing the light's
// position, one per signed world axis, in OpenGL's cube-map order (+x, −x, +y, −y, +z, −z) with its up vectors
// (OpenGL 4.6, Table 8.19). The six frusta tile the sphere: every direction off a face boundary lies in exactly one,
// and the texel centres ((2i + 1)/n − 1 in NDC) lie strictly inside their face, so no pixel light is counted twice
// and none is missing; Σ Δω over the six faces is 6 · 4·F(1, 1) = 4π (light_geometry.h). docs/port-contract.md
// states the same rule for ports.
#include <cmath>

#include <glm/vec3.hpp>

namespace rsmref {

inline constexpr int kCubeFaceCount = 6;

struct CubeFaceAxes {
  glm::vec3 forward, up;  // world: the face's view direction and its image's up
};

inline CubeFaceAxes cubeFaceAxes(int face) {
  switch (face) {
    case 0:
      return {{1, 0, 0}, {0, -1, 0}};
    case 1:
      return {{-1, 0, 0}, {0, -1, 0}};
    case 2:
      return {{0, 1, 0}, {0, 0, 1}};
    case 3:
      return {{0, -1, 0}, {0, 0, -1}};
    case 4:
      return {{0, 0, 1}, {0, -1, 0}};
    default:
      return {{0, 0, -1}, {0, -1, 0}};
  }
}

inline const char* cubeFaceName(int face) {
  static const char* const kNames[kCubeFaceCount] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  return face >= 0 && face < kCubeFaceCount ? kNames[face] : "?";
}

// The face a direction from the light falls in: its major axis, ties to the earlier axis (x, then y, then z), the
// sign ≥ 0 to the positive face. Algorithm 4 and direct light look a point up in this face.
inline int cubeFaceOf(const glm::vec3& dirWorld) {
  const float ax = std::abs(dirWorld.x), ay = std::abs(dirWorld.y), az = std::abs(dirWorld.z);
  if (ax >= ay && ax >= az) return dirWorld.x >= 0.0f ? 0 : 1;
  if (ay >= az) return dirWorld.y >= 0.0f ? 2 : 3;
  return dirWorld.z >= 0.0f ? 4 : 5;
}

}  // namespace rsmref
