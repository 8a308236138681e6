// The near field's polygon term (common/core/vpl_kernel.h, texelPatchGeometryTermOf) in float with the polynomial
// contourAngle against the double term, over patches of every size, distance and tilt a gather meets: the largest
// absolute and relative errors are printed and asserted; and contourAngle against std::atan2.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/core/vpl_kernel.h"

namespace rsmref {
namespace {

TEST(PatchTerm, ContourAngleIsAtan2ToFloatPrecision) {
  double worst = 0.0;
  for (int i = 0; i <= 20000; ++i) {
    const double phi = glm::pi<double>() * i / 20000.0;  // every angle of [0, π]
    for (const double r : {1e-3, 1.0, 1e3}) {
      const float y = static_cast<float>(r * std::sin(phi)), x = static_cast<float>(r * std::cos(phi));
      if (!(y > 0.0f)) continue;
      worst = std::max(worst, std::abs(double(contourAngle(y, x)) - std::atan2(double(y), double(x))));
    }
  }
  std::printf("contourAngle(float) - atan2: largest error %.3g rad\n", worst);
  EXPECT_LT(worst, 1e-6);
}

// Worst where the edges' terms cancel (x grazing the patch's plane at several texel sizes, or its normal nearly the
// patch's): 3.6e-4 of the term there (3.52e-4 measured) over these 200k pairs; everywhere else float's few ulps.
TEST(PatchTerm, FloatIsWithinFiveTenThousandthsOfDouble) {
  uint32_t seed = 7;
  auto uniform = [&]() {
    seed = seed * 1664525u + 1013904223u;
    return double(seed >> 8) / double(1 << 24);
  };
  double worstRel = 0.0, worstAbs = 0.0, largest = 0.0;
  int compared = 0;
  for (int k = 0; k < 200000; ++k) {
    // A square texel patch of side s on a tilted plane about a point of a scene a few metres wide, and a shading
    // point within the near field (up to 8 texel sizes) in front of it, with any normal facing the patch.
    const double s = std::pow(10.0, -3.0 + 2.0 * uniform());  // 1 mm .. 10 cm
    const glm::dvec3 centre(3.0 * uniform(), 3.0 * uniform(), 3.0 * uniform());
    const glm::dvec3 n = glm::normalize(glm::dvec3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5));
    const glm::dvec3 u = glm::normalize(glm::cross(n, glm::dvec3(0.3, 0.5, 0.8))), v = glm::cross(n, u);
    const glm::vec3 corners[4] = {glm::vec3(centre + 0.5 * s * (-u - v)), glm::vec3(centre + 0.5 * s * (u - v)),
                                  glm::vec3(centre + 0.5 * s * (u + v)), glm::vec3(centre + 0.5 * s * (-u + v))};
    const double reach = s * 8.0 * uniform();
    const glm::dvec3 dir = glm::normalize(glm::dvec3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5));
    glm::dvec3 x = centre + reach * dir;
    const double h = glm::dot(x - centre, n);
    if (h < 0.02 * s) x += (0.02 * s - h) * n;  // in front of the patch, at least 1/50 of its size
    glm::dvec3 nx = glm::normalize(glm::dvec3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5));
    if (glm::dot(nx, centre - x) < 0.0) nx = -nx;
    const glm::vec3 xf(x), nxf(nx), nf(n);
    const float area = static_cast<float>(s * s);
    glm::dvec3 cd[4];
    for (int c = 0; c < 4; ++c) cd[c] = glm::dvec3(corners[c]);
    const double gd = texelPatchGeometryTerm(glm::dvec3(xf), glm::dvec3(nxf), glm::dvec3(nf), cd, 4, double(area));
    const double gf = texelPatchGeometryTermOf<float>(xf, nxf, nf, corners, 4, area);
    if (!(gd > 0.0)) {
      EXPECT_LE(gf, 1e-6 * largest) << k;
      continue;
    }
    largest = std::max(largest, gd);
    ++compared;
    const double err = std::abs(gf - gd);
    worstAbs = std::max(worstAbs, err * area);  // in the units of the term times the patch's area (Ω⊥/π)
    // Relative to the term, or to the term of a patch seen face on at x's distance where it is a grazing sliver.
    const double scale = std::max(gd, 0.01 / (glm::pi<double>() * glm::dot(x - centre, x - centre) + double(area)));
    if (err / scale > worstRel && std::getenv("PATCH_DEBUG"))
      std::printf("k %d: rel %.3g, h/s %.3g, |x - c|/s %.3g, n.nx %.3f, gd %.4g\n", k, err / scale,
                  glm::dot(x - centre, n) / s, glm::length(x - centre) / s, glm::dot(n, nx), gd);
    worstRel = std::max(worstRel, err / scale);
  }
  std::printf("patch term float vs double over %d pairs: largest relative error %.3g, largest error in Ω⊥/π %.3g\n",
              compared, worstRel, worstAbs);
  EXPECT_GT(compared, 100000);
  EXPECT_LT(worstRel, 5e-4);
  EXPECT_LT(worstAbs, 1e-6);
}

}  // namespace
}  // namespace rsmref
