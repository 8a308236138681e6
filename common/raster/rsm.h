#pragma once
// The reflective shadow map (thesis 3.1, Fig. 4.2): per texel a pixel light (VPL).
//
// Conventions (docs/conventions.md): light eye space is right-handed and looks down −z (OpenGL); texel (x, y)
// has its centre at NDC ((2x + 1)/W − 1, 1 − (2y + 1)/H), so row 0 is the top row, as in the EXR files.
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/scene/scene.h"

namespace rsmref {

// The light's camera: a perspective frustum for a spot light or one face of a point light's cube
// (cube_faces.h), an orthographic box for a directional one.
struct LightView {
  LightType type = LightType::Spot;
  int cubeFace = -1;               // point light: the face 0..5 (cubeFaceAxes); -1 otherwise
  glm::mat4 lightFromWorld{1.0f};  // view matrix: world → light eye space
  glm::mat4 clipFromLight{1.0f};   // projection: light eye space → clip (OpenGL, z_ndc in [−1, 1])
  int width = 0, height = 0;
  float znear = 0.0f, zfar = 0.0f;
  float tanHalfFov = 0.0f;       // spot and cube face (exactly 1): tan of half the (square) field of view
  float orthoHalfExtent = 0.0f;  // directional: half-width of the square box
  bool perspective() const { return type != LightType::Directional; }
};

struct Rsm {
  LightView view;
  int width = 0, height = 0;
  // Per texel, row-major, index y * width + x.
  std::vector<glm::vec3> pWorld;  // world-space position x_p
  std::vector<float> depth;       // linear depth: −z of x_p in light eye space (thesis 4.2), > 0 in front
  std::vector<glm::vec3> nWorld;  // world-space unit normal n_p, facing the light
  std::vector<glm::vec3> flux;    // reflected flux Φ_p per RGB channel, W
  std::vector<glm::vec3> albedo;  // ρ(x_p), linear RGB
  std::vector<float> area;        // A_p: world-space area the texel covers on the surface, m²
  std::vector<float> solidAngle;  // Δω_p: the texel's exact solid angle seen from the light, sr (0 for directional)
  std::vector<uint8_t> valid;     // 1 where a surface was rasterized

  size_t index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  size_t texelCount() const { return static_cast<size_t>(width) * height; }
  // Sets the size and sizes every per-texel array to it; texels it adds are zero (no surface). (renderRsm sizes
  // its arrays itself, in parallel, and overwrites every texel.)
  void resize(int w, int h) {
    width = w;
    height = h;
    const size_t n = texelCount();
    pWorld.resize(n);
    depth.resize(n);
    nWorld.resize(n);
    flux.resize(n);
    albedo.resize(n);
    area.resize(n);
    solidAngle.resize(n);
    valid.resize(n);
  }
};

}  // namespace rsmref
