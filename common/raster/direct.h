#pragma once
// Direct light from the G-buffer (thesis 4.5, "direct illumination is reconstructed from G-buffer"):
//   spot, point: E_dir = I · color · f(θ) · cos θ_x / d² · (1 − shadowDensity)   (f = 1 for a point light)
//   directional: E_dir = E · color · cos θ_x · (1 − shadowDensity)
// with f the cone falloff of light_geometry.h, θ the angle from the spot axis, cos θ_x = max(0, n·ω_light);
// and L_dir = ρ/π · E_dir (Lambertian). Zero where the G-buffer has no surface.
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/gbuffer.h"
#include "common/scene/scene.h"

namespace rsmref {

// Direct irradiance at a point with unit normal n, before shadowing (W/m²).
glm::vec3 unshadowedDirectIrradiance(const Light& light, const glm::vec3& pWorld, const glm::vec3& nWorld);

// E_dir per pixel, W/m², with the G-buffer's shadow density.
std::vector<glm::vec3> directIrradiance(const GBuffer& gbuffer, const Light& light);
// The same with another light's Algorithm 4 density per pixel (light_rsms.h).
std::vector<glm::vec3> directIrradiance(const GBuffer& gbuffer, const Light& light,
                                        const std::vector<float>& shadowDensity);
// L_dir = ρ/π · E_dir per pixel, W/(m²·sr).
std::vector<glm::vec3> directRadiance(const GBuffer& gbuffer, const std::vector<glm::vec3>& irradiance);

}  // namespace rsmref
