#pragma once
// The glTF loader's geometry (gltf_loader.h): the triangle budget from the declared counts, and each instance's
// TRIANGLES primitives read, checked and transformed to world space (normals by the inverse transpose, winding
// flipped under a mirroring transform, flat normals where the file has none), then welded. Internal to
// common/scene.
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "common/scene/gltf_accessors.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/gltf_nodes.h"
#include "common/scene/scene.h"

namespace rsmref::gltf {

// Refuses a scene whose instances declare more triangles (or vertices) than the budget, before any vertex is read.
void checkTriangleBudget(const Loader& L, const std::vector<Instance>& instances, const LoadLimits& limits);

// Appends the meshes of instances to a scene whose materials are read (glTF material i = scene material i).
class MeshReader {
 public:
  MeshReader(const Loader& L, Scene& scene) : L_(L), scene_(scene) {}
  void appendMesh(const Instance& inst);
  // The warnings that sum up every mesh read (degenerate triangles).
  void finish();

 private:
  struct Primitive;
  struct Placement;
  void appendPrimitive(const tinygltf::Primitive& prim, int mesh, size_t index, const Placement& at);
  bool usable(const tinygltf::Primitive& prim, int mesh, const std::string& what);
  void readAttributes(const tinygltf::Primitive& prim, const std::string& what, Primitive& p) const;
  void readTriangleIndices(const tinygltf::Primitive& prim, const std::string& what, Primitive& p) const;
  uint32_t materialIndex(int gltfMaterial, const std::string& what);
  glm::vec3 worldPosition(const Primitive& p, const Placement& at, uint32_t v) const;
  void appendSmooth(const Primitive& p, const Placement& at);
  void appendFlat(const Primitive& p, const Placement& at);

  const Loader& L_;
  Scene& scene_;
  std::set<std::pair<int, int>> warnedModes_;
  size_t degenerate_ = 0;
  bool warnedSkin_ = false, warnedMorph_ = false;
  int defaultMaterial_ = -1;
};

}  // namespace rsmref::gltf
