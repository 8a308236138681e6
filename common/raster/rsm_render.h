#pragma once
// RSM generation (thesis 4.2, Fig. 4.2; the first render pass): the scene rasterized from the light, every
// texel a pixel light with position, linear depth, normal, reflected flux, albedo, area and solid angle.
//
// Spot light: a perspective square frustum with tanHalfFov = tan(θ_outer), so the cone is its inscribed
// circle; Φ_p = ρ(x_p) · I · color · f(θ_p) · Δω_p with Δω_p the texel's exact solid angle and f the cone
// falloff at the texel centre (light_geometry.h); A_p = Δω_p · d² / max(cos θ_p, kMinTexelCosine).
// Directional light: an orthographic square box around the scene along the light direction;
// Φ_p = ρ · E · color · A_texel with A_texel the texel's cross-section; A_p = A_texel / max(cos θ_p, kMinTexelCosine).
#include "common/raster/rsm.h"
#include "common/scene/scene.h"

namespace rsmref {

struct RsmOptions {
  int size = 512;     // width = height
  bool fp16 = false;  // quantize every stored channel to IEEE half (the thesis's RGBA16F targets)
  bool cullBackFaces = true;
};

// The light's view for an RSM of size × size over the scene (throws Error on a degenerate light).
LightView makeLightView(const Scene& scene, const Light& light, int size);

Rsm renderRsm(const Scene& scene, const Light& light, const RsmOptions& options);
// The same into existing storage: a caller that renders every frame reuses its buffers (as a GPU reuses its
// render targets) instead of faulting in fresh pages. Every field of out is overwritten.
void renderRsm(const Scene& scene, const Light& light, const RsmOptions& options, Rsm& out);

}  // namespace rsmref
