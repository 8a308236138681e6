// The gather against closed forms: a point source over a plane, the on-axis disc, the form factor of two
// coaxial parallel squares, occluders (opaque and alpha-masked), visibility on = off without occluders, and
// the thesis kernel = π × the physical one without the disc term.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/gtc/constants.hpp>

#include "reference/gather/gather.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

using test::addQuad;
using test::makeGBuffer;
using test::makeRsm;

// A 4 × 4 m floor at y = 0 and points on it: a grid of 9 × 9 between −1.6 and 1.6.
struct FloorSetup {
  Scene scene;
  GBuffer gbuffer;
  FloorSetup() {
    addQuad(scene, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4});  // normal +y
    std::vector<glm::vec3> p, n;
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i) {
        p.push_back({-1.6f + 0.4f * i, 0.0f, -1.6f + 0.4f * j});
        n.push_back({0, 1, 0});
      }
    gbuffer = makeGBuffer(9, 9, p, n);
  }
};

TEST(GatherAnalytic, PointSourceOverPlane) {
  FloorSetup f;
  const float h = 1.3f;
  const glm::vec3 flux(1.0f, 2.0f, 3.0f);
  const glm::vec3 pVpl(0.2f, h, -0.1f);
  const Rsm rsm = makeRsm({{pVpl, {0, -1, 0}, flux, 1e-3f}});
  EmbreeScene embree(f.scene);
  GatherOptions options;
  options.kernel.discTerm = false;
  const GatherResult r = gatherReference(embree, rsm, f.gbuffer, options);
  ASSERT_TRUE(r.complete);
  for (size_t i = 0; i < f.gbuffer.pixelCount(); ++i) {
    const glm::vec3 x = f.gbuffer.pWorld[i];
    const double d2 = glm::dot(glm::dvec3(x - pVpl), glm::dvec3(x - pVpl));
    // A Lambertian point emitter: I(θ) = Φ/π cos θ, E = I cos θ_x / d², cos θ = cos θ_x = h/d.
    const double expected = 1.0 / glm::pi<double>() * (h * h / d2) / d2;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(r.eIndNoVis[i][c], flux[c] * expected, 1e-6 * flux[c] * expected) << i;
      EXPECT_EQ(r.eInd[i][c], r.eIndNoVis[i][c]) << "nothing occludes a point over a plane";
    }
  }
  // One ray per pixel, cast or (nothing in between) proven unoccluded without casting (certain_visibility.h).
  EXPECT_EQ(r.counters.raysCast + r.counters.raysCertain, f.gbuffer.pixelCount());
  EXPECT_EQ(r.counters.raysOccluded, 0u);
  EXPECT_EQ(r.counters.culled, 0u);
}

TEST(GatherAnalytic, DiscTermIsOnAxisDiscIrradiance) {
  // On the axis of a Lambertian disc of area A and flux Φ at height h: E = Φ/A · r²/(h² + r²), r² = A/π.
  FloorSetup f;
  const float h = 0.25f, area = 0.5f;
  const Rsm rsm = makeRsm({{{0.0f, h, 0.0f}, {0, -1, 0}, glm::vec3(2.0f), area}});
  EmbreeScene embree(f.scene);
  const GatherResult r = gatherReference(embree, rsm, f.gbuffer, GatherOptions{});
  const size_t centre = f.gbuffer.index(4, 4);
  ASSERT_FLOAT_EQ(f.gbuffer.pWorld[centre].x, 0.0f);
  const double r2 = area / glm::pi<double>();
  EXPECT_NEAR(r.eInd[centre].x, 2.0 / area * r2 / (h * h + r2), 1e-6);
}

TEST(GatherAnalytic, BackFacingPairsAreCulled) {
  FloorSetup f;
  // Facing up, above the floor: no floor point is in front of it. And one below the floor facing down.
  const Rsm rsm = makeRsm({{{0, 1, 0}, {0, 1, 0}, glm::vec3(1), 1e-3f}, {{0, -1, 0}, {0, -1, 0}, glm::vec3(1), 1e-3f}});
  EmbreeScene embree(f.scene);
  const GatherResult r = gatherReference(embree, rsm, f.gbuffer, GatherOptions{});
  EXPECT_EQ(r.counters.pairs, 2 * f.gbuffer.pixelCount());
  EXPECT_EQ(r.counters.culled, r.counters.pairs);
  EXPECT_EQ(r.counters.raysCast, 0u);
  for (const auto& e : r.eIndNoVis) EXPECT_EQ(e, glm::vec3(0.0f));
}

// Closed-form form factor between two coaxial parallel rectangles a × b at distance c (Siegel & Howell).
double parallelRectanglesFormFactor(double a, double b, double c) {
  const double X = a / c, Y = b / c;
  const double s = std::log(std::sqrt((1 + X * X) * (1 + Y * Y) / (1 + X * X + Y * Y))) +
                   X * std::sqrt(1 + Y * Y) * std::atan(X / std::sqrt(1 + Y * Y)) +
                   Y * std::sqrt(1 + X * X) * std::atan(Y / std::sqrt(1 + X * X)) - X * std::atan(X) - Y * std::atan(Y);
  return 2.0 / (glm::pi<double>() * X * Y) * s;
}

// Square emitter of side a at height c facing down onto a square receiver at y = 0; both in the Embree scene.
struct TwoSquares {
  Scene scene;
  Rsm rsm;
  GBuffer gbuffer;
  float side, height;
  TwoSquares(float a, float c, int emitterTexels, int receiverPixels) : side(a), height(c) {
    addQuad(scene, {0, 0, a}, {a, 0, 0}, {0, 0, -a});  // receiver, normal +y
    addQuad(scene, {0, c, 0}, {a, 0, 0}, {0, 0, a});   // emitter, normal −y
    rsm = makeRsm(test::squareEmitter({0, c, 0}, {1, 0, 0}, {0, 0, 1}, a, emitterTexels, {0, -1, 0}, glm::vec3(1.0f)));
    gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, a, receiverPixels, {0, 1, 0});
  }
  // Flux received / flux emitted = Σ E ΔA / Φ.
  double formFactor(const std::vector<glm::vec3>& e) const {
    double sum = 0.0;
    for (const auto& v : e) sum += v.x;
    return sum * (double(side) * side / e.size()) / 1.0;
  }
};

TEST(GatherAnalytic, ParallelSquaresFormFactor) {
  for (float c : {1.0f, 0.5f}) {
    const double exact = parallelRectanglesFormFactor(1.0, 1.0, c);
    double previousError = 1e9;
    for (int n : {16, 64}) {
      TwoSquares s(1.0f, c, n, 32);
      EmbreeScene embree(s.scene);
      const GatherResult r = gatherReference(embree, s.rsm, s.gbuffer, GatherOptions{});
      const double f = s.formFactor(r.eInd);
      const double error = std::abs(f / exact - 1.0);
      std::printf("c = %.2f, %d² texels: F = %.6f, exact %.6f, relative error %.2e\n", c, n, f, exact, error);
      EXPECT_LT(error, c >= 1.0f ? 2e-3 : 5e-3);
      EXPECT_LE(error, previousError * 1.01);
      previousError = error;
      // Nothing stands between two facing squares: visibility changes nothing, to the bit.
      EXPECT_EQ(r.counters.raysOccluded, 0u);
      for (size_t i = 0; i < r.eInd.size(); ++i) ASSERT_EQ(r.eInd[i], r.eIndNoVis[i]);
    }
  }
  EXPECT_NEAR(parallelRectanglesFormFactor(1.0, 1.0, 1.0), 0.19982, 1e-5);  // the tabulated value
}

TEST(GatherAnalytic, VisibilityOffCastsNoRays) {
  TwoSquares s(1.0f, 1.0f, 8, 8);
  EmbreeScene embree(s.scene);
  GatherOptions off;
  off.visibility = false;
  const GatherResult a = gatherReference(embree, s.rsm, s.gbuffer, off);
  const GatherResult b = gatherReference(embree, s.rsm, s.gbuffer, GatherOptions{});
  EXPECT_EQ(a.counters.raysCast + a.counters.raysCertain, 0u);
  EXPECT_GT(b.counters.raysCast + b.counters.raysCertain, 0u);  // cast or proven unoccluded
  for (size_t i = 0; i < a.eIndNoVis.size(); ++i) {
    ASSERT_EQ(a.eIndNoVis[i], b.eIndNoVis[i]);
    ASSERT_EQ(a.eInd[i], a.eIndNoVis[i]) << "with visibility off V = 1";
  }
}

TEST(GatherAnalytic, ThesisKernelIsPiTimesPhysicalWithoutDiscTerm) {
  TwoSquares s(1.0f, 0.7f, 12, 10);
  EmbreeScene embree(s.scene);
  GatherOptions physical, thesis;
  physical.kernel.discTerm = false;
  thesis.kernel.kind = KernelKind::Thesis;
  const GatherResult p = gatherReference(embree, s.rsm, s.gbuffer, physical);
  const GatherResult t = gatherReference(embree, s.rsm, s.gbuffer, thesis);
  for (size_t i = 0; i < p.eInd.size(); ++i) {
    ASSERT_GT(p.eInd[i].x, 0.0f);
    EXPECT_NEAR(t.eInd[i].x / p.eInd[i].x, glm::pi<double>(), 2e-5 * glm::pi<double>()) << i;
  }
  // With the disc term on, the physical kernel is strictly smaller.
  const GatherResult pd = gatherReference(embree, s.rsm, s.gbuffer, GatherOptions{});
  for (size_t i = 0; i < p.eInd.size(); ++i) EXPECT_LT(pd.eInd[i].x, p.eInd[i].x);
}

// An occluder square 0.6 × 0.6 centred over the floor at half the light's height: a floor point is dark
// exactly when its segment to the light crosses the square (computed here directly).
struct OccluderSetup : FloorSetup {
  glm::vec3 light{0.0f, 2.0f, 0.0f};
  float half = 0.3f, yOcc = 1.0f, shift = 0.05f;  // shifted so no crossing lands on the alpha edge u = 0.5
  explicit OccluderSetup(bool alphaMasked) {
    uint32_t material = 0;
    if (alphaMasked) {
      // A 2 × 1 texture: left half (u < 0.5) transparent, right half opaque; nearest-like via clamp.
      Texture tex;
      tex.width = 2;
      tex.height = 1;
      tex.texels = {glm::vec4(1, 1, 1, 0), glm::vec4(1, 1, 1, 1)};
      tex.wrapS = tex.wrapT = WrapMode::ClampToEdge;
      scene.textures.push_back(tex);
      Material m;
      m.alphaMode = AlphaMode::Mask;
      m.alphaCutoff = 0.5f;
      m.baseColorTexture = 0;
      scene.materials.push_back(m);
      material = 1;
    }
    addQuad(scene, {shift - half, yOcc, -half}, {2 * half, 0, 0}, {0, 0, 2 * half}, material);  // u along +x
  }
  // Where the segment from x to the light crosses y = yOcc, as (x, z).
  glm::vec2 crossing(glm::vec3 x) const {
    const float t = (yOcc - x.y) / (light.y - x.y);
    const glm::vec3 q = x + t * (light - x);
    return {q.x, q.z};
  }
};

TEST(GatherAnalytic, OpaqueOccluderShadowsExactlyTheCrossingSegments) {
  OccluderSetup f(false);
  const Rsm rsm = makeRsm({{f.light, {0, -1, 0}, glm::vec3(1.0f), 1e-4f}});
  EmbreeScene embree(f.scene);
  const GatherResult r = gatherReference(embree, rsm, f.gbuffer, GatherOptions{});
  int dark = 0;
  for (size_t i = 0; i < f.gbuffer.pixelCount(); ++i) {
    const glm::vec2 q = f.crossing(f.gbuffer.pWorld[i]);
    const bool blocked = std::abs(q.x - f.shift) < f.half && std::abs(q.y) < f.half;
    ASSERT_GT(r.eIndNoVis[i].x, 0.0f);
    if (blocked) {
      EXPECT_EQ(r.eInd[i].x, 0.0f) << i;
      ++dark;
    } else {
      EXPECT_EQ(r.eInd[i].x, r.eIndNoVis[i].x) << i;
    }
  }
  EXPECT_EQ(dark, 9);  // crossings at x/2 on the 0.4 grid: |x| < 0.6 → 3 × 3 points
  EXPECT_EQ(r.counters.raysOccluded, 9u);
}

TEST(GatherAnalytic, AlphaMaskedOccluderLetsLightThroughTransparentTexels) {
  OccluderSetup f(true);
  const Rsm rsm = makeRsm({{f.light, {0, -1, 0}, glm::vec3(1.0f), 1e-4f}});
  EmbreeScene embree(f.scene);
  ASSERT_TRUE(embree.hasAlphaMask());
  const GatherResult r = gatherReference(embree, rsm, f.gbuffer, GatherOptions{});
  int dark = 0;
  for (size_t i = 0; i < f.gbuffer.pixelCount(); ++i) {
    const glm::vec2 q = f.crossing(f.gbuffer.pWorld[i]);
    const float u = (q.x - f.shift + f.half) / (2 * f.half);
    // Bilinear alpha between the texel centres u = 0.25 (α 0) and 0.75 (α 1), clamped at the edges.
    const float alpha = std::clamp((u - 0.25f) / 0.5f, 0.0f, 1.0f);
    const bool blocked = std::abs(q.x - f.shift) < f.half && std::abs(q.y) < f.half && alpha >= 0.5f;
    if (blocked) {
      EXPECT_EQ(r.eInd[i].x, 0.0f) << i;
      ++dark;
    } else {
      EXPECT_EQ(r.eInd[i].x, r.eIndNoVis[i].x) << i;
    }
  }
  EXPECT_EQ(dark, 3);  // of the 3 × 3 crossings under the square, only the column at x = 0.2 (u = 0.75) is opaque
}

}  // namespace
}  // namespace rsmref
