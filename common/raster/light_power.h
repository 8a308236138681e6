#pragma once
// An upper bound on the radiant power a light emits, per colour channel, and the check that a light set's stays
// within a float's range (issue 30): the reference and every RSM flux, direct light and sum are floats, so a
// light whose intensity × colour is finite as a float but whose power is not (3e38 W/sr, or 1e38 × 1e38) would
// fill the outputs with inf. Bounds (docs/conventions.md): a spot light emits at most I·2π(1 − cos θ_outer) (the
// hard cone's exact power; a soft cone's falloff f ≤ 1 emits less), a point light 4πI, a directional light E times
// the largest cross-section of the scene's bounds (its diagonal squared).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <glm/gtc/constants.hpp>

#include "common/scene/scene.h"

namespace rsmref {

inline glm::dvec3 lightPowerBound(const Light& light, const Bounds3& sceneBounds) {
  const glm::dvec3 radiometric = double(light.intensity) * glm::dvec3(light.color);
  switch (light.type) {
    case LightType::Spot:
      return radiometric * (2.0 * glm::pi<double>() * (1.0 - std::cos(double(light.outerConeAngle))));
    case LightType::Point:
      return radiometric * (4.0 * glm::pi<double>());
    case LightType::Directional:
    default: {
      const glm::dvec3 d(sceneBounds.diagonal());
      return radiometric * std::max(1.0, d.x * d.x + d.y * d.y + d.z * d.z);
    }
  }
}

// "" when every light's power bound and their sum are finite floats in every channel; otherwise which light
// (names[i], e.g. "light 0 ('Spot')") overflows and by how much.
inline std::string lightPowerOverflow(const std::vector<Light>& lights, const std::vector<std::string>& names,
                                      const Bounds3& sceneBounds) {
  glm::dvec3 total(0.0);
  for (size_t i = 0; i < lights.size(); ++i) {
    const glm::dvec3 power = lightPowerBound(lights[i], sceneBounds);
    const double largest = std::max({power.x, power.y, power.z});
    const std::string name = i < names.size() ? names[i] : "light " + std::to_string(i);
    if (!(largest <= double(FLT_MAX))) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%.3g W (intensity %.3g x colour up to %.3g)", largest,
                    double(lights[i].intensity),
                    double(std::max({lights[i].color.x, lights[i].color.y, lights[i].color.z})));
      return name + " emits up to " + buf + ", beyond a float's range (3.4e38): lower its intensity or colour";
    }
    total += power;
    if (!(std::max({total.x, total.y, total.z}) <= double(FLT_MAX)))
      return "the lights up to " + name +
             " emit more than a float's range (3.4e38 W) together: lower their intensities";
  }
  return "";
}

}  // namespace rsmref
