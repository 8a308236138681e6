#pragma once
// The G-buffer (thesis 4.3, Fig. 4.3), seen from the camera. Same pixel conventions as the RSM.
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace rsmref {

struct GBuffer {
  int width = 0, height = 0;
  glm::mat4 cameraFromWorld{1.0f};  // view matrix
  glm::mat4 clipFromCamera{1.0f};   // projection (OpenGL)
  float znear = 0.0f, zfar = 0.0f;
  // Per pixel, row-major, index y * width + x.
  std::vector<glm::vec3> pWorld;     // world-space position x
  std::vector<float> depth;          // linear depth: −z of x in camera eye space
  std::vector<glm::vec3> albedo;     // ρ(x), linear RGB
  std::vector<glm::vec3> nWorld;     // world-space unit shading normal n (facing the camera)
  std::vector<float> shadowDensity;  // Algorithm 4 as a density: 0 fully lit, 1 fully shadowed
  std::vector<uint8_t> valid;        // 1 where a surface was rasterized

  size_t index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  size_t pixelCount() const { return static_cast<size_t>(width) * height; }
  // Sets the size and sizes every per-pixel array to it; pixels it adds are zero (no surface), as Rsm::resize.
  // (renderGBuffer sizes its arrays itself, in parallel, and overwrites every pixel.)
  void resize(int w, int h) {
    width = w;
    height = h;
    const size_t n = pixelCount();
    pWorld.resize(n);
    depth.resize(n);
    albedo.resize(n);
    nWorld.resize(n);
    shadowDensity.resize(n);
    valid.resize(n);
  }
};

}  // namespace rsmref
