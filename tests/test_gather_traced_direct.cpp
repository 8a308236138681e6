// The exact frame's direct light (traced_direct.h, issue 30): a floor under a spot light with a square occluder
// between them. Where the segment from a floor point to the light crosses the square (computed here in closed
// form), E_dir_traced is 0; elsewhere it is the unshadowed I · f(θ) · cos θ_x / d², exactly; and a soft cone's
// falloff is the one of docs/conventions.md.
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <gtest/gtest.h>

#include "common/raster/light_geometry.h"
#include "reference/gather/traced_direct.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

TEST(GatherTracedDirect, ShadowOfASquareIsExactlyWhereTheSegmentCrossesIt) {
  Scene scene;
  test::addQuad(scene, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4});              // floor, normal +y
  test::addQuad(scene, {-0.3f, 1, 0.3f}, {0.6f, 0, 0}, {0, 0, -0.6f});  // occluder at y = 1, facing up
  const EmbreeScene embree(scene);
  Light light;
  light.type = LightType::Spot;
  light.position = {0.1f, 2.0f, -0.05f};
  light.direction = {0, -1, 0};
  light.intensity = 7.0f;
  light.color = {1.0f, 0.5f, 0.25f};
  light.innerConeAngle = glm::radians(30.0f);
  light.outerConeAngle = glm::radians(55.0f);  // soft: the falloff ramps between 30° and 55°
  const float eps = 1e-4f;
  int lit = 0, shadowed = 0, soft = 0;
  for (int j = 0; j < 60; ++j)
    for (int i = 0; i < 60; ++i) {
      const glm::vec3 x(-1.9f + 3.8f * (i + 0.5f) / 60, 0.0f, -1.9f + 3.8f * (j + 0.5f) / 60), n(0, 1, 0);
      const glm::vec3 e = tracedDirectIrradiance(embree, light, x, n, x + eps * n);
      // Where the segment to the light meets y = 1, and whether that is inside the square (|u| < 0.3).
      const glm::vec3 toLight = light.position - x;
      const glm::vec3 crossing = x + (1.0f / toLight.y) * toLight;
      const float margin = std::max(std::abs(crossing.x), std::abs(crossing.z)) - 0.3f;
      if (std::abs(margin) < 1e-4f) continue;  // on the shadow's edge
      const float d2 = glm::dot(toLight, toLight), cosX = toLight.y / std::sqrt(d2);
      const float f = spotFalloff(light, toLight.y / std::sqrt(d2));  // axis (0, −1, 0) · (x − light) / d
      const glm::vec3 unshadowed = light.intensity * light.color * (f * cosX / d2);
      if (margin < 0.0f) {
        EXPECT_EQ(e, glm::vec3(0.0f)) << "floor point " << i << ", " << j << " is behind the square";
        ++shadowed;
      } else {
        EXPECT_NEAR(e.x, unshadowed.x, 1e-6f * unshadowed.x) << i << ", " << j;
        EXPECT_NEAR(e.z, unshadowed.z, 1e-6f * unshadowed.z) << i << ", " << j;
        lit += e.x > 0.0f;
        soft += f > 0.0f && f < 1.0f;
      }
    }
  EXPECT_GT(shadowed, 100);
  EXPECT_GT(lit, 1000);
  EXPECT_GT(soft, 300);
  // A directional light: the same test with the occluder's shadow straight below it.
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = {0, -1, 0};
  sun.intensity = 3.0f;
  EXPECT_EQ(tracedDirectIrradiance(embree, sun, {0, 0, 0}, {0, 1, 0}, {0, eps, 0}), glm::vec3(0.0f));
  EXPECT_EQ(tracedDirectIrradiance(embree, sun, {0.5f, 0, 0}, {0, 1, 0}, {0.5f, eps, 0}), glm::vec3(3.0f));
}

}  // namespace
}  // namespace rsmref
