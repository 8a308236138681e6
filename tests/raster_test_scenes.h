#pragma once
// Small scenes the raster tests build in code (no loader involved), so that each test knows its exact answer.
#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "common/scene/scene.h"

namespace rsmref::test {

// xorshift32, in [0, 1): the raster tests' reproducible points.
struct UnitRandom {
  uint32_t state;
  float operator()() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return static_cast<float>(state >> 8) / 16777216.0f;
  }
};

inline Scene emptyScene() {
  Scene s;
  Material m;
  m.name = "white";
  m.baseColorFactor = glm::vec4(0.5f, 0.7f, 0.9f, 1.0f);
  s.materials.push_back(m);
  return s;
}

inline void finishScene(Scene& s) {
  s.bounds = Bounds3{};
  for (const auto& p : s.positions) s.bounds.extend(p);
  s.texcoords.resize(s.positions.size(), glm::vec2(0.0f));
}

// Appends a triangle (CCW seen from where its normal points); flat normals; material m.
inline void addTriangle(Scene& s, glm::vec3 a, glm::vec3 b, glm::vec3 c, uint32_t material = 0) {
  const glm::vec3 n = glm::normalize(glm::cross(b - a, c - a));
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (const glm::vec3& p : {a, b, c}) {
    s.positions.push_back(p);
    s.normals.push_back(n);
  }
  s.indices.insert(s.indices.end(), {base, base + 1, base + 2});
  s.triangleMaterial.push_back(material);
}

// A quad p0, p1, p2, p3 (CCW seen from its front), subdivided into n × n quads sharing vertices.
inline void addQuadGrid(Scene& s, glm::vec3 p0, glm::vec3 p1, glm::vec3 p3, int n, uint32_t material = 0) {
  const glm::vec3 u = p1 - p0, v = p3 - p0;
  const glm::vec3 normal = glm::normalize(glm::cross(u, v));
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      s.positions.push_back(p0 + u * (float(i) / n) + v * (float(j) / n));
      s.normals.push_back(normal);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = base + j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      s.indices.insert(s.indices.end(), {a, b, c, a, c, d});
      s.triangleMaterial.push_back(material);
      s.triangleMaterial.push_back(material);
    }
}

// A closed axis-aligned box [lo, hi] with faces pointing inward (a room), n × n quads per face.
inline void addRoom(Scene& s, glm::vec3 lo, glm::vec3 hi, int n, uint32_t material = 0) {
  const glm::vec3 L = lo, H = hi;
  // Each face: p0, p0 + u, p0 + v with u × v the inward normal.
  addQuadGrid(s, {L.x, L.y, L.z}, {L.x, L.y, H.z}, {H.x, L.y, L.z}, n, material);  // floor, +y
  addQuadGrid(s, {L.x, H.y, L.z}, {H.x, H.y, L.z}, {L.x, H.y, H.z}, n, material);  // ceiling, −y
  addQuadGrid(s, {L.x, L.y, L.z}, {L.x, H.y, L.z}, {L.x, L.y, H.z}, n, material);  // x = lo, +x
  addQuadGrid(s, {H.x, L.y, L.z}, {H.x, L.y, H.z}, {H.x, H.y, L.z}, n, material);  // x = hi, −x
  addQuadGrid(s, {L.x, L.y, L.z}, {H.x, L.y, L.z}, {L.x, H.y, L.z}, n, material);  // z = lo, +z
  addQuadGrid(s, {L.x, L.y, H.z}, {L.x, H.y, H.z}, {H.x, L.y, H.z}, n, material);  // z = hi, −z
}

// A closed box [lo, hi] with faces pointing outward (an occluder).
inline void addBlock(Scene& s, glm::vec3 lo, glm::vec3 hi, uint32_t material = 0) {
  const glm::vec3 L = lo, H = hi;
  addQuadGrid(s, {L.x, L.y, L.z}, {H.x, L.y, L.z}, {L.x, L.y, H.z}, 1, material);  // bottom, −y
  addQuadGrid(s, {L.x, H.y, L.z}, {L.x, H.y, H.z}, {H.x, H.y, L.z}, 1, material);  // top, +y
  addQuadGrid(s, {L.x, L.y, L.z}, {L.x, L.y, H.z}, {L.x, H.y, L.z}, 1, material);  // −x
  addQuadGrid(s, {H.x, L.y, L.z}, {H.x, H.y, L.z}, {H.x, L.y, H.z}, 1, material);  // +x
  addQuadGrid(s, {L.x, L.y, L.z}, {L.x, H.y, L.z}, {H.x, L.y, L.z}, 1, material);  // −z
  addQuadGrid(s, {L.x, L.y, H.z}, {H.x, L.y, H.z}, {L.x, H.y, H.z}, 1, material);  // +z
}

}  // namespace rsmref::test
