#pragma once
// The scene as an Embree 3 BVH for visibility rays V(x, x_p) of the reference gather (thesis 5.2: "gathering
// all pixel lights on RSM with visibility determination using ray casting").
//
// One triangle geometry (one vertex buffer shared by all triangles, in Embree-owned padded buffers). Alpha-masked
// materials (glTF alphaMode MASK) are honoured by an occlusion filter that samples Scene::baseColor at the
// hit's interpolated uv and ignores the hit when alpha < alphaCutoff: the same test, the same texture lookup
// and the same cutoff as the rasterizer's alpha test, so a texel the RSM sees through is one a ray passes.
// BLEND materials are opaque here (as in the rasterizer: there is no order-independent transparency).
#include <cstdint>
#include <memory>
#include <mutex>

#include <embree3/rtcore.h>
#include <glm/vec3.hpp>

#include "common/scene/scene.h"
#include "reference/gather/certain_visibility.h"

namespace rsmref {

class EmbreeScene {
 public:
  // Keeps a reference to scene: it must outlive this object. HIGH build quality: the build is a few hundred
  // ms even for large scenes, negligible next to the rays (../shared/NOTES.md: MEDIUM traces within ±5 %).
  explicit EmbreeScene(const Scene& scene, RTCBuildQuality quality = RTC_BUILD_QUALITY_HIGH);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  RTCScene handle() const { return rtcScene_; }
  const Scene& scene() const { return scene_; }
  bool hasAlphaMask() const { return hasAlphaMask_; }
  // Whether Embree reports every crossing of a triangle (no back-face culling): what a proof of occlusion
  // (certain_visibility.h) takes for granted.
  bool hitsBackFaces() const { return hitsBackFaces_; }
  // Length of the scene bounds' diagonal (world units): the scale for the ray offset epsilon.
  float sceneScale() const { return sceneScale_; }

  // One occlusion test of the segment from origin to origin + direction·tfar (tnear = 0). For tests and
  // single queries; the gather casts packets.
  bool occluded(const glm::vec3& origin, const glm::vec3& direction, float tfar) const;

  // The same triangles in a tree for proofs of certain visibility (certain_visibility.h); built on first use.
  const TriangleTree& triangleTree() const;

 private:
  const Scene& scene_;
  RTCDevice device_ = nullptr;
  RTCScene rtcScene_ = nullptr;
  bool hasAlphaMask_ = false;
  bool hitsBackFaces_ = false;
  float sceneScale_ = 1.0f;
  mutable std::once_flag treeOnce_;
  mutable std::unique_ptr<TriangleTree> tree_;
};

}  // namespace rsmref
