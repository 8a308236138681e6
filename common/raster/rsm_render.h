#pragma once
// RSM generation (thesis 4.2, Fig. 4.2; the first render pass): the scene rasterized from the light, every
// texel a pixel light with position, linear depth, normal, reflected flux, albedo, area and solid angle.
//
// Spot light: a perspective square frustum with tanHalfFov = tan(θ_outer), so the cone is its inscribed
// circle; Φ_p = ρ(x_p) · I · color · f(θ_p) · Δω_p with Δω_p the texel's exact solid angle and f the cone
// falloff at the texel centre (light_geometry.h); A_p = Δω_p · d² / max(cos θ_p, kMinTexelCosine).
// Point light: six such frusta of 90° (cube_faces.h), one RSM per face, f = 1.
// Directional light: an orthographic square box around the scene along the light direction;
// Φ_p = ρ · E · color · A_texel with A_texel the texel's cross-section; A_p = A_texel / max(cos θ_p, kMinTexelCosine).
#include <vector>

#include "common/raster/rsm.h"
#include "common/scene/scene.h"

namespace rsmref {

struct RsmOptions {
  int size = 512;     // width = height
  bool fp16 = false;  // quantize every stored channel to IEEE half (the thesis's RGBA16F targets)
  bool cullBackFaces = true;
};

// How many RSMs a light has: 6 for a point light (its cube's faces), else 1.
inline int rsmCountOf(const Light& light) { return light.type == LightType::Point ? 6 : 1; }

// The light's view for an RSM of size × size over the scene: for a point light that of cube face
// cubeFace (0..5), which must then be given (throws Error on a degenerate light or a missing face).
LightView makeLightView(const Scene& scene, const Light& light, int size, int cubeFace = -1);

Rsm renderRsm(const Scene& scene, const Light& light, const RsmOptions& options, int cubeFace = -1);
// The same into existing storage: a caller that renders every frame reuses its buffers (as a GPU reuses its
// render targets) instead of faulting in fresh pages. Every field of out is overwritten.
void renderRsm(const Scene& scene, const Light& light, const RsmOptions& options, Rsm& out, int cubeFace = -1);

// Every RSM of a light: rsmCountOf(light) of them, a point light's in face order.
std::vector<Rsm> renderLightRsms(const Scene& scene, const Light& light, const RsmOptions& options);

}  // namespace rsmref
