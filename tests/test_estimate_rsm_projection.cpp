// The RSM projection is written twice on purpose, and this file says how far apart the two are.
//  * Algorithm 4's lookup (common/raster/shadow_density.h, projectForShadow): clipFromLight · (lightFromWorld · x),
//    u = (x_c/w_c · ½ + ½) · W, as the G-buffer pass (and the port's gbuffer.frag) computes it.
//  * The sampling pass (thesis §3, estimator_window.h rsmTexelCoordinates, used by the estimator, the reference
//    gather and the port's sampling.comp): (clipFromLight · lightFromWorld) · x formed once on the host,
//    s = (x_c/w_c + 1) · ½ · W.
// (x/w · ½ + ½) and (x/w + 1) · ½ round the same (the halving is exact), so the difference is the matrices'
// association alone. Merging them would change the golden G-buffers or the golden indirect buffers (issue 33 requires
// the bits of 41756e0), so both stay and the difference is bounded here: the two agree to a few float roundings of the
// texel coordinate, so they name different texels only for points within that distance of a texel edge.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "common/estimate/estimator_window.h"
#include "common/raster/rsm_render.h"
#include "common/raster/shadow_density.h"
#include "tests/raster_test_scenes.h"

using namespace rsmref;

namespace {

Scene roomScene() {
  Scene s = test::emptyScene();
  test::addRoom(s, {-2.0f, 0.0f, -3.0f}, {4.0f, 2.5f, 1.0f}, 2);
  test::finishScene(s);
  return s;
}

std::vector<Light> lightsOffEveryAxis() {
  std::vector<Light> lights;
  Light spot;
  spot.type = LightType::Spot;
  spot.position = {0.7f, 2.3f, -0.4f};
  spot.direction = glm::normalize(glm::vec3(0.35f, -1.0f, -0.25f));
  spot.outerConeAngle = glm::radians(50.0f);
  lights.push_back(spot);
  Light point;
  point.type = LightType::Point;
  point.position = {0.9f, 1.7f, -1.3f};
  lights.push_back(point);
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(-0.3f, -1.0f, 0.45f));
  lights.push_back(sun);
  return lights;
}

struct Difference {
  double maxTexels = 0.0;        // largest |Δu|, |Δv| over points that land in the RSM, in texels
  double maxEdgeDistance = 0.0;  // of the points on different texels: the largest distance to that texel edge
  int projected = 0, disagreeOnTexel = 0, disagreeOnProjecting = 0;
};

Difference measure(const LightView& view, int size, int count, uint32_t seed) {
  Rsm rsm;
  rsm.view = view;
  rsm.width = rsm.height = size;
  const glm::mat4 lightClipFromWorld = view.clipFromLight * view.lightFromWorld;
  test::UnitRandom next{seed};
  Difference d;
  for (int i = 0; i < count; ++i) {
    const glm::vec3 pWorld(-2.0f + 6.0f * next(), 2.5f * next(), -3.0f + 4.0f * next());
    ShadowProjection shadow;
    float s = 0.0f, t = 0.0f;
    const bool a = projectForShadow(rsm, pWorld, shadow);
    const bool b = rsmTexelCoordinates(lightClipFromWorld, size, size, pWorld, s, t);
    if (a != b) {
      ++d.disagreeOnProjecting;
      continue;
    }
    if (!a) continue;
    // Outside the RSM neither lookup reads a texel (Algorithm 4 counts it unlit, the sampling pass skips it).
    const float lo = -1.0f, hi = static_cast<float>(size) + 1.0f;
    if (!(s >= lo && s <= hi && t >= lo && t <= hi)) continue;
    ++d.projected;
    const double du = std::abs(double(shadow.u) - s), dv = std::abs(double(shadow.v) - t);
    d.maxTexels = std::max({d.maxTexels, du, dv});
    if (std::floor(shadow.u) != std::floor(s) || std::floor(shadow.v) != std::floor(t)) {
      ++d.disagreeOnTexel;
      // Different texels only across an edge that lies between the two coordinates.
      const double edgeU = std::floor(std::max(double(shadow.u), double(s)));
      const double edgeV = std::floor(std::max(double(shadow.v), double(t)));
      d.maxEdgeDistance = std::max(d.maxEdgeDistance, std::min(std::abs(s - edgeU), std::abs(t - edgeV)));
    }
  }
  return d;
}

}  // namespace

// Measured 2026-12-24 (points in and around a room, 200k per light view): spot |Δ| ≤ 17 ulps of W (the
// perspective divide near the light amplifies the products' rounding), directional ≤ 3, cube faces 0; at 4096²
// 18 in 85k spot points and 27 in 200k directional points land on the neighbouring texel.
TEST(RsmProjection, TheTwoFormsAgreeToFloatRounding) {
  const Scene scene = roomScene();
  for (const Light& light : lightsOffEveryAxis())
    for (int face = 0; face < (light.type == LightType::Point ? 6 : 1); ++face)
      for (int size : {37, 512, 4096}) {
        const LightView view = makeLightView(scene, light, size, light.type == LightType::Point ? face : -1);
        const Difference d = measure(view, size, 100000, 2024u + size + 7u * face);
        const double ulpOfSize = std::ldexp(double(size), -23);  // the spacing of floats in [W/2, W)·2
        SCOPED_TRACE(std::to_string(int(light.type)) + " face " + std::to_string(face) + " size " +
                     std::to_string(size));
        EXPECT_GT(d.projected, 1000);
        EXPECT_EQ(d.disagreeOnProjecting, 0);
        EXPECT_LE(d.maxTexels, 32.0 * ulpOfSize);
        EXPECT_LE(d.maxEdgeDistance, d.maxTexels);
        EXPECT_LE(d.disagreeOnTexel, d.projected / 1000);
        // A cube face's matrices permute and negate axes: both products are exact and the forms agree bit for bit.
        if (light.type == LightType::Point)
          EXPECT_EQ(d.maxTexels, 0.0);
        else
          EXPECT_GT(d.maxTexels, 0.0) << "the two forms agree now: merge them (issue 33)";
      }
}
