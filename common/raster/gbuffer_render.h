#pragma once
// G-buffer generation (thesis 4.3, Fig. 4.3; the second render pass): the scene rasterized from the camera,
// per pixel world position, linear depth, albedo, world normal (facing the camera) and the shadow density of
// Algorithm 4 (shadow_density.h) looked up in the RSM.
#include <glm/vec2.hpp>

#include "common/raster/gbuffer.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm.h"
#include "common/scene/scene.h"

namespace rsmref {

struct GBufferOptions {
  int shadowKernel = 4;      // Algorithm 4 kernelSize
  float shadowBias = -1.0f;  // Algorithm 4 zBias in scene units; < 0: kDefaultShadowBiasFraction × scene diagonal
  bool fp16 = false;         // quantize every stored channel to IEEE half
  bool cullBackFaces = true;
  // Where in its pixel each pixel is sampled, in pixels from the centre (x right, y down; within ±0.5): the
  // reference's stratified sub-pixel samples (--pixel-samples). 0: the centre, as every port samples.
  glm::vec2 pixelOffset{0.0f};
};

// The z-bias the options resolve to for this scene.
float resolveShadowBias(const Scene& scene, const GBufferOptions& options);

// The camera's view and projection (OpenGL); znear/zfar from the camera or, where 0, from the scene bounds.
struct CameraView {
  glm::mat4 cameraFromWorld{1.0f}, clipFromCamera{1.0f};
  float znear = 0.0f, zfar = 0.0f;
};
CameraView makeCameraView(const Scene& scene, const Camera& camera);

GBuffer renderGBuffer(const Scene& scene, const Camera& camera, const Rsm& rsm, const GBufferOptions& options);
// The same with the first light's RSMs: a point light's cube is looked up face by face (light_rsms.h).
GBuffer renderGBuffer(const Scene& scene, const Camera& camera, const LightRsms& firstLight,
                      const GBufferOptions& options);
// The same into existing storage (reused as is when the size matches); every field of out is overwritten.
void renderGBuffer(const Scene& scene, const Camera& camera, const Rsm& rsm, const GBufferOptions& options,
                   GBuffer& out);

}  // namespace rsmref
