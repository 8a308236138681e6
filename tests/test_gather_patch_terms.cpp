// The near field's polygon term eight points at a time (reference/gather/patch_terms.h) against the scalar
// texelPatchGeometryTermOf<float>, bit for bit: convex patches of 3 to 8 corners and shading points in front of,
// behind, across and on the horizon of them (the clipped cases, corners exactly on x's horizon, normals parallel to
// the patch's), at any order and count of points.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/core/cpu.h"
#include "common/core/vpl_kernel.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "reference/gather/patch_terms.h"
#include "tests/support.h"

namespace rsmref {
namespace {

struct Random {
  uint32_t seed;
  float uniform() {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24);
  }
  glm::vec3 direction() {
    return glm::normalize(glm::vec3(uniform() - 0.5f, uniform() - 0.5f, uniform() - 0.5f) + glm::vec3(1e-6f));
  }
};

uint32_t bitsOf(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// A convex polygon of `count` corners about centre on the plane with normal n (an axis for some, so that corners
// and shading points share exact coordinates).
std::vector<glm::vec3> convexPatch(Random& r, const glm::vec3& centre, const glm::vec3& n, float size, int count) {
  const glm::vec3 u = glm::normalize(glm::cross(n, std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0)));
  const glm::vec3 v = glm::cross(n, u);
  std::vector<glm::vec3> corners;
  for (int k = 0; k < count; ++k) {
    const float a = 2.0f * glm::pi<float>() * (float(k) + 0.8f * r.uniform()) / float(count);
    corners.push_back(centre + size * (std::cos(a) * u + std::sin(a) * v));
  }
  return corners;
}

TEST(PatchTerms, EightAtATimeIsTheScalarTermBitForBit) {
  if (!cpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: patchTermsFloat runs the scalar term only";
  Random r{11};
  size_t compared = 0, nonzero = 0, clippedNonzero = 0, mismatches = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const int count = 3 + trial % 6;
    const bool axisAligned = trial % 4 == 0;
    const glm::vec3 nLight = axisAligned ? glm::vec3(0, 0, 1) : r.direction();
    const float size = std::pow(10.0f, -3.0f + 2.0f * r.uniform());
    const glm::vec3 centre(3.0f * r.uniform(), 3.0f * r.uniform(), 3.0f * r.uniform());
    const std::vector<glm::vec3> corners = convexPatch(r, centre, nLight, size, count);
    const float area = size * size * 2.0f;  // any positive area: the term divides by it
    // Points about the patch: in front, behind, near its plane; normals facing it, grazing, parallel, any.
    const int points = 1 + static_cast<int>(r.uniform() * 40.0f);
    std::vector<glm::vec3> p(points), n(points);
    for (int i = 0; i < points; ++i) {
      const int kind = static_cast<int>(r.uniform() * 5.0f);
      p[i] = centre + size * 6.0f * r.uniform() * r.direction();
      n[i] = r.direction();
      if (kind == 0) n[i] = glm::normalize(n[i] + 4.0f * nLight);  // nearly the patch's own normal
      if (kind == 1) n[i] = nLight;                                // parallel: 0 by the scalar's guard
      if (kind == 2 && axisAligned) {
        // A corner exactly on x's horizon (h = 0 exactly): x above the patch at corner 0's x, a normal along ±x.
        p[i] = glm::vec3(corners[0].x, centre.y + size * 2.0f * (r.uniform() - 0.5f), centre.z + size * r.uniform());
        n[i] = glm::vec3(r.uniform() < 0.5f ? 1.0f : -1.0f, 0.0f, 0.0f);
      }
      if (kind == 3) p[i] += (0.02f * size) * nLight;  // just above the plane: the horizon cuts the patch
      if (glm::dot(n[i], centre - p[i]) < 0.0f && kind != 1 && kind != 2) n[i] = -n[i];
    }
    // Every point, in a shuffled order, some twice.
    std::vector<uint32_t> index;
    for (int i = 0; i < points; ++i) index.push_back(static_cast<uint32_t>((i * 7 + trial) % points));
    if (points > 2) index.push_back(index[1]);
    NearPoints near;
    near.assign(p.data(), n.data(), index.data(), index.size());
    const PatchLight light{corners.data(), count, nLight, area};
    std::vector<float> wide(index.size(), -1.0f), scalar(index.size(), -1.0f);
    patchTermsFloat(near, light, wide.data(), true);
    patchTermsFloat(near, light, scalar.data(), false);
    for (size_t k = 0; k < index.size(); ++k) {
      const uint32_t i = index[k];
      const float direct = texelPatchGeometryTermOf<float>(p[i], n[i], nLight, corners.data(), count, area);
      ASSERT_EQ(bitsOf(scalar[k]), bitsOf(direct));
      ++compared;
      if (bitsOf(wide[k]) != bitsOf(direct)) {
        if (++mismatches < 10)
          std::printf("trial %d point %u: %.9g (eight at a time) vs %.9g\n", trial, i, double(wide[k]), double(direct));
      }
      if (direct > 0.0f) {
        ++nonzero;
        bool clipped = false;
        for (const glm::vec3& c : corners) clipped |= glm::dot(n[i], c - p[i]) < 0.0f;
        clippedNonzero += clipped;
      }
    }
  }
  std::printf("%zu terms compared, %zu nonzero, %zu of them clipped by x's horizon\n", compared, nonzero,
              clippedNonzero);
  EXPECT_EQ(mismatches, 0u);
  // The cases that matter were met: many terms, and many where the horizon cuts the patch.
  EXPECT_GT(nonzero, 10000u);
  EXPECT_GT(clippedNonzero, 2000u);
}

// Degenerate lights take the scalar path (and give its zeros): no area, too few or too many corners.
TEST(PatchTerms, DegenerateLightsAreTheScalarTerm) {
  const glm::vec3 corners[9] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 0},
                                {0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  const glm::vec3 p(0.5f, 0.5f, 0.5f), n(0.3f, 0.0f, -0.95393920f);
  const uint32_t index = 0;
  NearPoints near;
  near.assign(&p, &n, &index, 1);
  for (const PatchLight light : {PatchLight{corners, 4, {0, 0, 1}, 0.0f}, PatchLight{corners, 2, {0, 0, 1}, 1.0f},
                                 PatchLight{corners, 9, {0, 0, 1}, 1.0f}}) {
    float out = -1.0f;
    patchTermsFloat(near, light, &out);
    EXPECT_EQ(out, 0.0f);
  }
  // And a proper one is positive (the sanity of the fixture).
  float out = 0.0f;
  patchTermsFloat(near, PatchLight{corners, 4, {0, 0, 1}, 1.0f}, &out);
  EXPECT_GT(out, 0.0f);
}

// Whole images: the bundled Cornell box's gather (its near field: crease texels split into sub-texel lights, and
// every texel a patch within four texel sizes) with the term in float against double, per pixel and channel, with
// and without visibility. A term's float error reaches 3.6e-4 only where it is a grazing sliver (tiny against the
// pixel's other terms), and the far terms are the same point form: measured 1.7e-7 of the pixel (a float output's
// last bits), asserted < 1e-5, against the near field's own effect (patch against point) of tens of per cent.
TEST(PatchTerms, FloatGatherIsDoublesToATenThousandthOfAPerCent) {
  const Scene scene = loadGltf(resolveScenePath(test::dataDir() + "/cornell-box"));
  ResolvedSetup setup = resolveSetup(scene, SetupOverrides{});
  RsmOptions ro;
  ro.size = 32;
  const Rsm rsm = renderRsm(scene, setup.onlyLight(), ro);
  setup.camera.width = setup.camera.height = 48;
  const GBuffer gbuffer = renderGBuffer(scene, setup.camera, rsm, GBufferOptions{});
  const EmbreeScene embree(scene);
  GatherOptions inDouble, inFloat, pointsOnly;
  inFloat.nearFieldFloat = true;
  pointsOnly.nearFieldTexels = 0.0f;
  const GatherResult d = gatherReference(embree, rsm, gbuffer, inDouble);
  const GatherResult f = gatherReference(embree, rsm, gbuffer, inFloat);
  const GatherResult p = gatherReference(embree, rsm, gbuffer, pointsOnly);
  EXPECT_EQ(f.counters.raysCast, d.counters.raysCast);
  double worstFloat = 0.0, worstPoints = 0.0;
  size_t lit = 0;
  for (size_t i = 0; i < d.eInd.size(); ++i)
    for (int c = 0; c < 3; ++c)
      for (const auto* images : {&d.eInd, &d.eIndNoVis}) {
        const bool vis = images == &d.eInd;
        const double ref = (*images)[i][c];
        if (!(ref > 0.0)) continue;
        ++lit;
        worstFloat = std::max(worstFloat, std::abs((vis ? f.eInd : f.eIndNoVis)[i][c] - ref) / ref);
        worstPoints = std::max(worstPoints, std::abs((vis ? p.eInd : p.eIndNoVis)[i][c] - ref) / ref);
      }
  std::printf(
      "float against double over %zu pixel channels: largest relative difference %.3g (the near field's own "
      "effect, points against patches: %.3g)\n",
      lit, worstFloat, worstPoints);
  EXPECT_GT(lit, 1000u);
  EXPECT_LT(worstFloat, 1e-5);
  EXPECT_GT(worstPoints, 0.1);
}

}  // namespace
}  // namespace rsmref
