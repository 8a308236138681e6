#include "common/scene/gltf_meshes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "common/scene/gltf_checks.h"
#include "common/scene/mesh_weld.h"

namespace rsmref::gltf {

void checkTriangleBudget(const Loader& L, const std::vector<Instance>& instances, const LoadLimits& limits) {
  const tinygltf::Model& model = L.model;
  uint64_t triangles = 0, vertexTotal = 0;
  for (const Instance& inst : instances) {
    const int m = model.nodes[inst.node].mesh;
    if (m < 0) continue;
    if (static_cast<size_t>(m) >= model.meshes.size())
      L.fail("node " + std::to_string(inst.node) + " refers to mesh " + std::to_string(m) + ", but the file has " +
             countOf(model.meshes.size(), "meshes"));
    for (const auto& prim : model.meshes[m].primitives) {
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
      uint64_t n = 0;
      if (prim.indices >= 0)
        n = L.accessor(prim.indices, "mesh " + std::to_string(m) + " indices").count;
      else if (auto it = prim.attributes.find("POSITION"); it != prim.attributes.end())
        n = L.accessor(it->second, "mesh " + std::to_string(m) + " POSITION").count;
      triangles += n / 3;
      // Every attribute is read whole, so its declared count is budgeted too (an accessor without a bufferView
      // is all zeros and costs nothing in the file).
      uint64_t vertices = 0;
      for (const auto& [name, acc] : prim.attributes)
        if (name == "POSITION" || name == "NORMAL" || name == "TEXCOORD_0")
          vertices = std::max<uint64_t>(vertices, L.accessor(acc, "mesh " + std::to_string(m) + " " + name).count);
      vertexTotal += vertices;
    }
  }
  if (triangles > static_cast<uint64_t>(limits.maxTriangles))
    L.fail("the scene has " + std::to_string(triangles) + " triangles, more than the triangle budget of " +
           std::to_string(limits.maxTriangles) + " (raise it with --max-triangles)");
  if (vertexTotal > 3 * static_cast<uint64_t>(limits.maxTriangles))
    L.fail("the scene's accessors declare " + std::to_string(vertexTotal) + " vertices, more than the budget of 3 x " +
           std::to_string(limits.maxTriangles) + " (raise it with --max-triangles)");
}

// One TRIANGLES primitive as read from the file, in its node's space.
struct MeshReader::Primitive {
  std::string what;
  std::vector<float> pos, nrm, uv;
  std::vector<uint32_t> idx;
  size_t vertexCount = 0;
  uint32_t material = 0;
};

// An instance's transform to world space, for positions and normals.
struct MeshReader::Placement {
  glm::dmat4 worldFromNode;
  glm::dmat3 normalFromLocal;
  bool flip;  // a mirroring transform reverses the winding; flip it back
};

void MeshReader::appendMesh(const Instance& inst) {
  const tinygltf::Node& node = L_.model.nodes[inst.node];
  if (node.mesh < 0) return;
  const glm::dmat3 M3(inst.worldFromNode);
  const double det = glm::determinant(M3);
  const Placement at{inst.worldFromNode, std::abs(det) > 0 ? glm::transpose(glm::inverse(M3)) : glm::dmat3(1.0),
                     det < 0};
  if (node.skin >= 0 && !warnedSkin_) {
    L_.warnings.push_back(nodeName(L_, inst.node) + ": skinning is ignored (the bind pose is drawn)");
    warnedSkin_ = true;
  }
  if (std::abs(det) == 0.0)
    L_.warnings.push_back(nodeName(L_, inst.node) + ": its transform is singular (the mesh collapses)");
  const tinygltf::Mesh& mesh = L_.model.meshes[node.mesh];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) appendPrimitive(mesh.primitives[pi], node.mesh, pi, at);
}

void MeshReader::finish() {
  if (degenerate_ > 0) L_.warnings.push_back(std::to_string(degenerate_) + " degenerate (zero-area) triangles");
}

// False (with a warning) for a primitive that is skipped: not TRIANGLES, or without POSITION.
bool MeshReader::usable(const tinygltf::Primitive& prim, int mesh, const std::string& what) {
  const int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES) {
    if (warnedModes_.insert({mesh, mode}).second) {
      static const char* names[] = {"POINTS",    "LINES",          "LINE_LOOP",   "LINE_STRIP",
                                    "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
      L_.warnings.push_back(what + ": mode " + (mode >= 0 && mode <= 6 ? names[mode] : std::to_string(mode)) +
                            " is not supported (only TRIANGLES): skipped");
    }
    return false;
  }
  if (!prim.targets.empty() && !warnedMorph_) {
    L_.warnings.push_back(what + ": morph targets are ignored (the base shape is drawn)");
    warnedMorph_ = true;
  }
  if (prim.attributes.find("POSITION") == prim.attributes.end()) {
    L_.warnings.push_back(what + " has no POSITION: skipped");
    return false;
  }
  return true;
}

// POSITION, NORMAL and TEXCOORD_0, with their counts and finiteness checked.
void MeshReader::readAttributes(const tinygltf::Primitive& prim, const std::string& what, Primitive& p) const {
  const int position = prim.attributes.at("POSITION");
  const size_t declared = L_.accessor(position, what + " POSITION").count;
  for (const char* name : {"NORMAL", "TEXCOORD_0"})
    if (auto it = prim.attributes.find(name);
        it != prim.attributes.end() && L_.accessor(it->second, what + " " + name).count != declared)
      L_.fail(what + ": " + name + " has " + std::to_string(L_.accessor(it->second, what).count) +
              " elements but POSITION has " + std::to_string(declared));
  p.pos = L_.readFloats(position, 3, false, what + " POSITION");
  p.vertexCount = p.pos.size() / 3;
  for (float v : p.pos)
    if (!std::isfinite(v)) L_.fail(what + " POSITION holds a non-finite value (NaN or Inf)");
  if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) {
    p.nrm = L_.readFloats(it->second, 3, false, what + " NORMAL");
    if (p.nrm.size() / 3 != p.vertexCount) L_.fail(what + ": NORMAL count differs from POSITION count");
  }
  if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
    p.uv = L_.readFloats(it->second, 2, true, what + " TEXCOORD_0");
    if (p.uv.size() / 2 != p.vertexCount) L_.fail(what + ": TEXCOORD_0 count differs from POSITION count");
    for (float v : p.uv)
      if (!std::isfinite(v)) L_.fail(what + " TEXCOORD_0 holds a non-finite value");
  }
}

// The indices (0, 1, 2, ... for a non-indexed primitive), a whole number of triangles, each in range.
void MeshReader::readTriangleIndices(const tinygltf::Primitive& prim, const std::string& what, Primitive& p) const {
  if (prim.indices < 0) {
    if (p.vertexCount % 3 != 0)
      L_.fail(what + ": " + std::to_string(p.vertexCount) +
              " vertices (non-indexed) is not a multiple of 3 (TRIANGLES)");
    p.idx.resize(p.vertexCount);
    for (size_t k = 0; k < p.vertexCount; ++k) p.idx[k] = static_cast<uint32_t>(k);
    return;
  }
  p.idx = L_.readIndices(prim.indices, what + " indices");
  if (p.idx.size() % 3 != 0)
    L_.fail(what + ": " + std::to_string(p.idx.size()) + " indices is not a multiple of 3 (TRIANGLES)");
  for (size_t k = 0; k < p.idx.size(); ++k)
    if (p.idx[k] >= p.vertexCount)
      L_.fail(what + ": index " + std::to_string(p.idx[k]) + " at position " + std::to_string(k) +
              " is out of range (" + std::to_string(p.vertexCount) + " vertices)");
}

uint32_t MeshReader::materialIndex(int gltfMaterial, const std::string& what) {
  if (gltfMaterial >= 0) {
    if (static_cast<size_t>(gltfMaterial) >= L_.model.materials.size())
      L_.fail(what + " refers to material " + std::to_string(gltfMaterial) + ", but the file has " +
              countOf(L_.model.materials.size(), "materials"));
    return static_cast<uint32_t>(gltfMaterial);
  }
  if (defaultMaterial_ < 0) {
    Material m;
    m.name = "default";  // glTF's default material: white, opaque, single-sided
    scene_.materials.push_back(m);
    defaultMaterial_ = static_cast<int>(scene_.materials.size() - 1);
  }
  return static_cast<uint32_t>(defaultMaterial_);
}

void MeshReader::appendPrimitive(const tinygltf::Primitive& prim, int mesh, size_t index, const Placement& at) {
  Primitive p;
  p.what = "mesh " + std::to_string(mesh) + " primitive " + std::to_string(index);
  if (!usable(prim, mesh, p.what)) return;
  readAttributes(prim, p.what, p);
  readTriangleIndices(prim, p.what, p);
  p.material = materialIndex(prim.material, p.what);
  if (scene_.positions.size() + (p.nrm.empty() ? p.idx.size() : p.vertexCount) > UINT32_MAX)
    L_.fail("the scene has more than 2^32 vertices");
  if (!p.nrm.empty())
    appendSmooth(p, at);
  else
    appendFlat(p, at);
}

glm::vec3 MeshReader::worldPosition(const Primitive& p, const Placement& at, uint32_t v) const {
  const glm::dvec4 pw = at.worldFromNode * glm::dvec4(p.pos[3 * v], p.pos[3 * v + 1], p.pos[3 * v + 2], 1.0);
  for (int c = 0; c < 3; ++c)
    if (!(std::fabs(pw[c]) <= kMaxWorldCoordinate)) {
      char where[96];
      std::snprintf(where, sizeof where, "(%g, %g, %g)", pw.x, pw.y, pw.z);
      L_.fail(p.what + ": a vertex lies at " + where +
              " after its node transforms, beyond the +-1e16 rsmref "
              "can trace (the scene's units or a node's scale are wrong)");
    }
  return glm::vec3(pw);
}

namespace {

glm::vec2 uvOf(const std::vector<float>& uv, uint32_t v) {
  return uv.empty() ? glm::vec2(0.0f) : glm::vec2(uv[2 * v], uv[2 * v + 1]);
}

}  // namespace

// With NORMAL: the vertices as the file shares them (normals to world space, a zero or non-finite one replaced by
// the face normal of a triangle using it), then welded.
void MeshReader::appendSmooth(const Primitive& p, const Placement& at) {
  Scene& scene = scene_;
  const uint32_t base = static_cast<uint32_t>(scene.positions.size());
  const size_t firstIndex = scene.indices.size();
  for (uint32_t v = 0; v < p.vertexCount; ++v) {
    const glm::vec3 pw = worldPosition(p, at, v);
    glm::dvec3 n = at.normalFromLocal * glm::dvec3(p.nrm[3 * v], p.nrm[3 * v + 1], p.nrm[3 * v + 2]);
    const double len = glm::length(n);
    scene.positions.push_back(pw);
    scene.normals.push_back(std::isfinite(len) && len > 0 ? glm::vec3(n / len) : glm::vec3(0.0f));
    scene.texcoords.push_back(uvOf(p.uv, v));
  }
  for (size_t t = 0; t < p.idx.size() / 3; ++t) {
    uint32_t a = base + p.idx[3 * t], b = base + p.idx[3 * t + 1], c = base + p.idx[3 * t + 2];
    if (at.flip) std::swap(b, c);
    scene.indices.insert(scene.indices.end(), {a, b, c});
    scene.triangleMaterial.push_back(p.material);
    // A zero or non-finite normal in the file: fall back to the face normal.
    const glm::vec3 face = glm::cross(scene.positions[b] - scene.positions[a], scene.positions[c] - scene.positions[a]);
    const float fl = glm::length(face);
    for (uint32_t v : {a, b, c})
      if (scene.normals[v] == glm::vec3(0.0f)) scene.normals[v] = fl > 0 ? face / fl : glm::vec3(0, 0, 1);
  }
  weldVertices(scene, base, firstIndex);
}

// No NORMAL: the glTF spec asks for flat normals, so every triangle gets its own three vertices.
void MeshReader::appendFlat(const Primitive& p, const Placement& at) {
  Scene& scene = scene_;
  for (size_t t = 0; t < p.idx.size() / 3; ++t) {
    uint32_t ia = p.idx[3 * t], ib = p.idx[3 * t + 1], ic = p.idx[3 * t + 2];
    if (at.flip) std::swap(ib, ic);
    const glm::vec3 pa = worldPosition(p, at, ia), pb = worldPosition(p, at, ib), pc = worldPosition(p, at, ic);
    const glm::vec3 face = glm::cross(pb - pa, pc - pa);
    const float fl = glm::length(face);
    if (!(fl > 0)) ++degenerate_;
    const glm::vec3 n = fl > 0 ? face / fl : glm::vec3(0, 0, 1);
    const uint32_t base = static_cast<uint32_t>(scene.positions.size());
    for (uint32_t v : {ia, ib, ic}) {
      scene.positions.push_back(v == ia ? pa : v == ib ? pb : pc);
      scene.normals.push_back(n);
      scene.texcoords.push_back(uvOf(p.uv, v));
    }
    scene.indices.insert(scene.indices.end(), {base, base + 1, base + 2});
    scene.triangleMaterial.push_back(p.material);
  }
}

}  // namespace rsmref::gltf
