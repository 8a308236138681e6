// RSM generation: exact texel solid angles, flux conservation (spot and directional), texel areas, linear
// depth, fp16 quantization, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <glm/gtc/constants.hpp>

#include "common/core/image.h"
#include "common/core/parallel.h"
#include "common/raster/light_geometry.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "tests/raster_test_scenes.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

Light hardSpot(glm::vec3 position, glm::vec3 direction, float outerDegrees, float intensity = 10.0f) {
  Light l;
  l.type = LightType::Spot;
  l.position = position;
  l.direction = glm::normalize(direction);
  l.intensity = intensity;
  l.innerConeAngle = l.outerConeAngle = glm::radians(outerDegrees);
  return l;
}

// Σ_p Φ_p / ρ_p per channel, in double, over valid texels.
glm::dvec3 fluxOverAlbedo(const Rsm& rsm) {
  glm::dvec3 sum(0.0);
  for (size_t i = 0; i < rsm.texelCount(); ++i)
    if (rsm.valid[i])
      for (int k = 0; k < 3; ++k) sum[k] += double(rsm.flux[i][k]) / double(rsm.albedo[i][k]);
  return sum;
}

Scene closedRoom() {
  Scene s = test::emptyScene();
  test::addRoom(s, {-1, 0, -1}, {1, 2, 1}, 4);
  test::addBlock(s, {-0.5f, 0.0f, -0.4f}, {0.1f, 0.8f, 0.3f});
  test::finishScene(s);
  return s;
}

}  // namespace

TEST(RsmSolidAngle, RectangleFormulaMatchesNumericalIntegration) {
  // dΩ = dx dy / (1 + x² + y²)^{3/2} on the plane z = 1; an off-centre rectangle straddling an axis.
  const double x0 = -0.3, x1 = 0.9, y0 = 0.2, y1 = 1.7;
  const int n = 2000;
  double integral = 0.0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = x0 + (i + 0.5) * (x1 - x0) / n, y = y0 + (j + 0.5) * (y1 - y0) / n;
      integral += 1.0 / std::pow(1.0 + x * x + y * y, 1.5);
    }
  integral *= (x1 - x0) * (y1 - y0) / (double(n) * n);
  const double closed = rectangleSolidAngleCorner(x1, y1) - rectangleSolidAngleCorner(x0, y1) -
                        rectangleSolidAngleCorner(x1, y0) + rectangleSolidAngleCorner(x0, y0);
  EXPECT_NEAR(closed, integral, 1e-7 * integral);
  // The square pyramid: 4·F(t, t) = 4·asin(t²/(1 + t²)); the half-space limit is 2π.
  for (double t : {0.1, 0.7, 1.0, 1.7320508})
    EXPECT_NEAR(4.0 * rectangleSolidAngleCorner(t, t), squareFrustumSolidAngle(t), 1e-14);
  EXPECT_NEAR(squareFrustumSolidAngle(1e6), 2.0 * glm::pi<double>(), 1e-5);  // 2π − Ω ≈ 4·sqrt(2)/t
  EXPECT_NEAR(squareFrustumSolidAngle(1.0), 4.0 * std::asin(0.5), 1e-15);    // the 90° frustum: 2π/3
  EXPECT_NEAR(squareFrustumSolidAngle(1.0), 2.0 * glm::pi<double>() / 3.0, 1e-14);
}

TEST(RsmSolidAngle, TexelsSumToTheFrustumSolidAngle) {
  const Scene s = closedRoom();
  for (float outer : {30.0f, 60.0f}) {
    RsmOptions o;
    o.size = 256;
    const Rsm rsm = renderRsm(s, hardSpot({0.1f, 1.8f, 0.0f}, {0, -1, 0}, outer), o);
    double sum = 0.0;
    for (float w : rsm.solidAngle) sum += w;
    const double expected = squareFrustumSolidAngle(std::tan(glm::radians(outer)));
    EXPECT_NEAR(sum, expected, 1e-6 * expected) << "outer " << outer;
    for (int y : {0, 17, 128, 255})
      for (int x : {0, 3, 200})
        EXPECT_EQ(rsm.solidAngle[rsm.index(x, y)],
                  static_cast<float>(texelSolidAngle(x, y, rsm.width, rsm.height, rsm.view.tanHalfFov)));
    // Mirror symmetry of the texel grid.
    EXPECT_NEAR(rsm.solidAngle[rsm.index(10, 20)], rsm.solidAngle[rsm.index(245, 235)], 1e-12);
  }
}

// The resolve takes Δω_p from its row's shared corners and the falloff's axis cosine two texels per SSE2 step:
// every texel's the plain definitions' bits (texelSolidAngle; Φ_p = ρ · I·color · (f(texelCentreCosAxis) · Δω_p)),
// for odd and even sizes (odd tile rows leave the pairs' scalar tail) and a soft cone (f between 0 and 1).
TEST(RsmSolidAngle, EveryTexelTakesThePlainDefinitionsBits) {
  const Scene s = closedRoom();
  for (int size : {255, 256}) {
    Light light = hardSpot({0.1f, 1.8f, 0.0f}, {0.05f, -1, 0.1f}, 50.0f);
    light.innerConeAngle = glm::radians(20.0f);
    light.color = glm::vec3(0.9f, 0.7f, 0.4f);
    RsmOptions o;
    o.size = size;
    const Rsm rsm = renderRsm(s, light, o);
    const glm::vec3 radiant = light.intensity * light.color;
    int checked = 0, ramp = 0;
    for (int y = 0; y < rsm.height; ++y)
      for (int x = 0; x < rsm.width; ++x) {
        const size_t i = rsm.index(x, y);
        const double dOmega = texelSolidAngle(x, y, rsm.width, rsm.height, rsm.view.tanHalfFov);
        ASSERT_EQ(rsm.solidAngle[i], static_cast<float>(dOmega)) << "size " << size << " texel " << x << ", " << y;
        ASSERT_TRUE(rsm.valid[i]) << "a closed box fills every texel";
        const float f = spotFalloff(light, texelCentreCosAxis(x, y, rsm.width, rsm.height, rsm.view.tanHalfFov));
        const glm::vec3 flux = rsm.albedo[i] * radiant * (f * static_cast<float>(dOmega));
        ASSERT_EQ(std::memcmp(&rsm.flux[i], &flux, sizeof flux), 0) << "size " << size << " texel " << x << ", " << y;
        ramp += f > 0.0f && f < 1.0f;
        ++checked;
      }
    EXPECT_EQ(checked, size * size);
    EXPECT_GT(ramp, size * size / 20) << "the soft cone's ramp is exercised";
  }
}

TEST(RsmFlux, ClosedBoxHardSpotConservesPower) {
  const Scene s = closedRoom();
  for (float outer : {35.0f, 60.0f}) {
    const Light light = hardSpot({0.2f, 1.7f, -0.1f}, {0.1f, -1.0f, 0.05f}, outer);
    RsmOptions o;
    o.size = 512;
    const Rsm rsm = renderRsm(s, light, o);
    size_t valid = 0;
    for (uint8_t v : rsm.valid) valid += v;
    EXPECT_EQ(valid, rsm.texelCount()) << "a closed box fills every texel";
    const double power = light.intensity * 2.0 * glm::pi<double>() * (1.0 - std::cos(light.outerConeAngle));
    const glm::dvec3 sum = fluxOverAlbedo(rsm);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(sum[k], power, 0.005 * power) << "outer " << outer << " channel " << k;
    // Each texel: Φ_p = ρ · I · f · Δω_p.
    const size_t centre = rsm.index(256, 256), corner = rsm.index(0, 0);
    EXPECT_NEAR(rsm.flux[centre].y, rsm.albedo[centre].y * light.intensity * rsm.solidAngle[centre],
                1e-6 * rsm.flux[centre].y);
    EXPECT_EQ(rsm.flux[corner].y, 0.0f) << "outside the cone";
  }
}

TEST(RsmFlux, BundledCornellBoxConservesPower) {
  const std::string path = test::dataDir() + "/cornell-box/cornell-box.gltf";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is absent";
  const Scene s = loadGltf(path);
  ASSERT_FALSE(s.lights.empty());
  const Light& light = s.lights[0];
  ASSERT_EQ(light.innerConeAngle, light.outerConeAngle) << "the bundled box has a hard cone";
  RsmOptions o;
  const Rsm rsm = renderRsm(s, light, o);
  const double power = light.intensity * 2.0 * glm::pi<double>() * (1.0 - std::cos(light.outerConeAngle));
  const glm::dvec3 sum = fluxOverAlbedo(rsm);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sum[k], power, 0.005 * power) << "channel " << k;
  std::printf("cornell-box: sum(flux/albedo) = %.5f %.5f %.5f W, I*2pi(1-cos) = %.5f W\n", sum.x, sum.y, sum.z, power);
}

TEST(RsmFlux, DirectionalLightCarriesIrradianceTimesCrossSection) {
  Scene s = test::emptyScene();
  test::addQuadGrid(s, {-1, 0, -1}, {-1, 0, 1}, {1, 0, -1}, 3);  // floor, normal +y, area 4
  test::finishScene(s);
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  sun.intensity = 3.0f;
  RsmOptions o;
  o.size = 512;
  const Rsm rsm = renderRsm(s, sun, o);
  const double expected = 3.0 * 4.0 * std::abs(sun.direction.y);  // E × the floor's cross-section
  const glm::dvec3 sum = fluxOverAlbedo(rsm);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sum[k], expected, 0.005 * expected);
  // Area: A_p = A_texel / cos θ_p sums to the floor's area.
  double area = 0.0;
  for (size_t i = 0; i < rsm.texelCount(); ++i) area += rsm.valid[i] ? rsm.area[i] : 0.0f;
  EXPECT_NEAR(area, 4.0, 0.005 * 4.0);
  EXPECT_EQ(rsm.view.type, LightType::Directional);
  EXPECT_EQ(rsm.solidAngle[rsm.index(100, 100)], 0.0f);
}

TEST(RsmGeometry, SpotAreaDepthAndNormals) {
  // A floor far wider than the frustum, 1.5 below a spot pointing down: the texels cover the square
  // footprint (2·h·tan θ)², depth = h, normals +y.
  Scene s = test::emptyScene();
  test::addQuadGrid(s, {-10, 0, -10}, {-10, 0, 10}, {10, 0, -10}, 2);
  test::finishScene(s);
  const float h = 1.5f;
  const Light light = hardSpot({0.0f, h, 0.0f}, {0, -1, 0}, 40.0f);
  RsmOptions o;
  o.size = 256;
  const Rsm rsm = renderRsm(s, light, o);
  double area = 0.0, worstDepth = 0.0;
  for (size_t i = 0; i < rsm.texelCount(); ++i) {
    ASSERT_TRUE(rsm.valid[i]);
    area += rsm.area[i];
    worstDepth = std::max(worstDepth, std::abs(double(rsm.depth[i]) - h));
    ASSERT_NEAR(rsm.nWorld[i].y, 1.0f, 1e-6f);
  }
  const double side = 2.0 * h * std::tan(light.outerConeAngle);
  EXPECT_NEAR(area, side * side, 1e-3 * side * side);
  EXPECT_LT(worstDepth, 2e-6);
}

TEST(RsmPrecision, Fp16ChannelsAreQuantizedFp32) {
  const Scene s = closedRoom();
  const Light light = hardSpot({0.2f, 1.7f, -0.1f}, {0.1f, -1.0f, 0.05f}, 50.0f);
  RsmOptions o;
  o.size = 128;
  const Rsm full = renderRsm(s, light, o);
  o.fp16 = true;
  const Rsm half = renderRsm(s, light, o);
  ASSERT_EQ(full.valid, half.valid);
  int differentFromFull = 0;
  for (size_t i = 0; i < full.texelCount(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(half.pWorld[i][k], quantizeHalf(full.pWorld[i][k]));
      ASSERT_EQ(half.nWorld[i][k], quantizeHalf(full.nWorld[i][k]));
      ASSERT_EQ(half.flux[i][k], quantizeHalf(full.flux[i][k]));
      ASSERT_EQ(half.albedo[i][k], quantizeHalf(full.albedo[i][k]));
    }
    ASSERT_EQ(half.depth[i], quantizeHalf(full.depth[i]));
    ASSERT_EQ(half.area[i], quantizeHalf(full.area[i]));
    ASSERT_EQ(half.solidAngle[i], quantizeHalf(full.solidAngle[i]));
    differentFromFull += half.depth[i] != full.depth[i];
  }
  EXPECT_GT(differentFromFull, 0) << "fp16 must actually quantize";
}

TEST(RsmDeterminism, OneAndTwoThreadsBitIdentical) {
  const Scene s = closedRoom();
  const Light light = hardSpot({0.2f, 1.7f, -0.1f}, {0.1f, -1.0f, 0.05f}, 50.0f);
  RsmOptions o;
  o.size = 256;
  Rsm a, b;
  {
    ThreadLimit limit(1);
    a = renderRsm(s, light, o);
  }
  {
    ThreadLimit limit(2);
    b = renderRsm(s, light, o);
  }
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0;
  };
  EXPECT_TRUE(same(a.pWorld, b.pWorld));
  EXPECT_TRUE(same(a.depth, b.depth));
  EXPECT_TRUE(same(a.nWorld, b.nWorld));
  EXPECT_TRUE(same(a.flux, b.flux));
  EXPECT_TRUE(same(a.area, b.area));
  EXPECT_TRUE(same(a.solidAngle, b.solidAngle));
  EXPECT_TRUE(same(a.valid, b.valid));
  // Rendering into storage that holds another light's RSM overwrites every texel.
  Rsm c = renderRsm(s, hardSpot({-0.5f, 1.0f, 0.3f}, {1.0f, -0.2f, 0.0f}, 30.0f), o);
  renderRsm(s, light, o, c);
  EXPECT_TRUE(same(a.pWorld, c.pWorld));
  EXPECT_TRUE(same(a.flux, c.flux));
  EXPECT_TRUE(same(a.area, c.area));
  EXPECT_TRUE(same(a.solidAngle, c.solidAngle));
  EXPECT_TRUE(same(a.valid, c.valid));
}

TEST(SpotFalloff, GltfSmoothRampAndHardCone) {
  Light l;
  l.innerConeAngle = glm::radians(20.0f);
  l.outerConeAngle = glm::radians(40.0f);
  const float c20 = std::cos(glm::radians(20.0f)), c40 = std::cos(glm::radians(40.0f)),
              c30 = std::cos(glm::radians(30.0f));
  EXPECT_EQ(spotFalloff(l, 1.0f), 1.0f);
  EXPECT_EQ(spotFalloff(l, c20 + 1e-6f), 1.0f);
  EXPECT_EQ(spotFalloff(l, std::cos(glm::radians(41.0f))), 0.0f);
  const float t = (c30 - c40) / (c20 - c40);
  EXPECT_NEAR(spotFalloff(l, c30), t * t, 1e-6f);
  l.innerConeAngle = l.outerConeAngle;
  EXPECT_EQ(spotFalloff(l, std::cos(glm::radians(39.9f))), 1.0f);
  EXPECT_EQ(spotFalloff(l, std::cos(glm::radians(40.1f))), 0.0f);
}
