#pragma once
// Hand-built scenes, RSMs and G-buffers for the gather tests: analytic configurations whose answers are known
// in closed form, independent of the rasterizer.
#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"
#include "common/scene/scene.h"

namespace rsmref::test {

// Adds the quad corner + s·edgeU + t·edgeV (s, t ∈ [0, 1]) as two triangles with uv = (s, t).
inline void addQuad(Scene& scene, glm::vec3 corner, glm::vec3 edgeU, glm::vec3 edgeV, uint32_t material = 0) {
  const uint32_t base = static_cast<uint32_t>(scene.positions.size());
  const glm::vec3 n = glm::normalize(glm::cross(edgeU, edgeV));
  const glm::vec3 p[4] = {corner, corner + edgeU, corner + edgeU + edgeV, corner + edgeV};
  const glm::vec2 uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int i = 0; i < 4; ++i) {
    scene.positions.push_back(p[i]);
    scene.normals.push_back(n);
    scene.texcoords.push_back(uv[i]);
    scene.bounds.extend(p[i]);
  }
  for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) scene.indices.push_back(base + i);
  scene.triangleMaterial.push_back(material);
  scene.triangleMaterial.push_back(material);
  if (scene.materials.empty()) scene.materials.push_back(Material{});
}

// An RSM holding the given pixel lights as a 1-row map.
struct Vpl {
  glm::vec3 p, n, flux;
  float area;
};
inline Rsm makeRsm(const std::vector<Vpl>& vpls) {
  Rsm rsm;
  rsm.width = static_cast<int>(vpls.size());
  rsm.height = 1;
  rsm.view.width = rsm.width;
  rsm.view.height = 1;
  for (const Vpl& v : vpls) {
    rsm.pWorld.push_back(v.p);
    rsm.nWorld.push_back(v.n);
    rsm.flux.push_back(v.flux);
    rsm.area.push_back(v.area);
    rsm.depth.push_back(1.0f);
    rsm.albedo.push_back(glm::vec3(1.0f));
    rsm.solidAngle.push_back(0.0f);
    rsm.valid.push_back(1);
  }
  return rsm;
}

// n × n pixel lights at the cell centres of the square corner + [0, side]·u + [0, side]·v (u, v orthonormal)
// with normal nrm, sharing total flux equally.
inline std::vector<Vpl> squareEmitter(glm::vec3 corner, glm::vec3 u, glm::vec3 v, float side, int n, glm::vec3 nrm,
                                      glm::vec3 totalFlux) {
  std::vector<Vpl> vpls;
  const float cell = side / n;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      vpls.push_back(
          {corner + (i + 0.5f) * cell * u + (j + 0.5f) * cell * v, nrm, totalFlux / float(n * n), cell * cell});
  return vpls;
}

// A w × h G-buffer of the given points and normals (row-major); the rest of its fields are placeholders.
inline GBuffer makeGBuffer(int w, int h, const std::vector<glm::vec3>& p, const std::vector<glm::vec3>& n) {
  GBuffer g;
  g.width = w;
  g.height = h;
  g.pWorld = p;
  g.nWorld = n;
  g.depth.assign(p.size(), 1.0f);
  g.albedo.assign(p.size(), glm::vec3(0.5f));
  g.shadowDensity.assign(p.size(), 0.0f);
  g.valid.assign(p.size(), 1);
  return g;
}

// The cell centres of an n × n grid over a square, as a G-buffer facing nrm.
inline GBuffer squareReceiver(glm::vec3 corner, glm::vec3 u, glm::vec3 v, float side, int n, glm::vec3 nrm) {
  std::vector<glm::vec3> p, nn;
  const float cell = side / n;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      p.push_back(corner + (i + 0.5f) * cell * u + (j + 0.5f) * cell * v);
      nn.push_back(nrm);
    }
  return makeGBuffer(n, n, p, nn);
}

}  // namespace rsmref::test
