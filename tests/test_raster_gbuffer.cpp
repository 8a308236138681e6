// G-buffer, Algorithm 4 shadow density, direct light, and the buffer EXR layouts.
#include <limits>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/trigonometric.hpp>

#include "common/contract/buffers_io.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/parallel.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/raster/shadow_density_fast.h"
#include "tests/raster_test_scenes.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

Light downSpot(float height, float outerDegrees, float intensity) {
  Light l;
  l.type = LightType::Spot;
  l.position = glm::vec3(0.0f, height, 0.0f);
  l.direction = glm::vec3(0.0f, -1.0f, 0.0f);
  l.intensity = intensity;
  l.innerConeAngle = l.outerConeAngle = glm::radians(outerDegrees);
  return l;
}

Camera topCamera(int size, float height) {
  Camera c;
  c.eye = glm::vec3(0.0f, height, 0.0f);
  c.target = glm::vec3(0.0f);
  c.up = glm::vec3(0.0f, 0.0f, -1.0f);
  c.yfov = glm::radians(70.0f);
  c.width = c.height = size;
  return c;
}

Scene bigFloor() {
  Scene s = test::emptyScene();
  test::addQuadGrid(s, {-5, 0, -5}, {-5, 0, 5}, {5, 0, -5}, 4);
  test::finishScene(s);
  return s;
}

// An 8 × 8 orthographic RSM looking down −z from the origin, depth 2 everywhere.
Rsm syntheticRsm() {
  Rsm rsm;
  rsm.width = rsm.height = 8;
  rsm.view.type = LightType::Directional;
  rsm.view.width = rsm.view.height = 8;
  rsm.view.lightFromWorld = glm::mat4(1.0f);
  rsm.view.clipFromLight = glm::ortho(-1.0f, 1.0f, -1.0f, 1.0f, 0.1f, 10.0f);
  rsm.depth.assign(64, 2.0f);
  rsm.valid.assign(64, 1);
  return rsm;
}
// World point whose projection is the continuous texel position (u, v) at light depth d.
glm::vec3 atTexel(float u, float v, float d) { return glm::vec3(u / 4.0f - 1.0f, 1.0f - v / 4.0f, -d); }

}  // namespace

TEST(ShadowDensity, Algorithm4BiasDirectionKernelAndBorders) {
  Rsm rsm = syntheticRsm();
  // The bias moves RSM depths farther: lit when depth_RSM + bias ≥ d_x.
  EXPECT_EQ(shadowDensity(rsm, atTexel(3.5f, 3.5f, 2.05f), 4, 0.1f), 0.0f);
  EXPECT_EQ(shadowDensity(rsm, atTexel(3.5f, 3.5f, 2.15f), 4, 0.1f), 1.0f);
  // Offsets −2 … 1 around u = 3.5: columns 1..4. An occluder in column 1 shadows 4 of 16 samples; column 5 none.
  for (int y = 0; y < 8; ++y) rsm.depth[rsm.index(1, y)] = 0.5f;
  EXPECT_EQ(shadowDensity(rsm, atTexel(3.5f, 3.5f, 2.0f), 4, 0.01f), 0.25f);
  for (int y = 0; y < 8; ++y) rsm.depth[rsm.index(1, y)] = 2.0f;
  for (int y = 0; y < 8; ++y) rsm.depth[rsm.index(5, y)] = 0.5f;
  EXPECT_EQ(shadowDensity(rsm, atTexel(3.5f, 3.5f, 2.0f), 4, 0.01f), 0.0f);
  // Texels where nothing was rasterized are lit.
  for (int y = 0; y < 8; ++y) rsm.valid[rsm.index(2, y)] = 0, rsm.depth[rsm.index(2, y)] = 0.0f;
  EXPECT_EQ(shadowDensity(rsm, atTexel(3.5f, 3.5f, 2.0f), 4, 0.01f), 0.0f);
  // At the corner texel (0, 0): columns and rows −2..1, 2 × 2 inside; the 12 outside count as shadowed (k²
  // denominator).
  rsm = syntheticRsm();
  EXPECT_EQ(shadowDensity(rsm, atTexel(0.5f, 0.5f, 2.0f), 4, 0.01f), 0.75f);
  // k = 1: a plain shadow-map lookup.
  rsm.depth[rsm.index(6, 2)] = 1.0f;
  EXPECT_EQ(shadowDensity(rsm, atTexel(6.5f, 2.5f, 2.0f), 1, 0.01f), 1.0f);
  EXPECT_EQ(shadowDensity(rsm, atTexel(5.5f, 2.5f, 2.0f), 1, 0.01f), 0.0f);
  EXPECT_THROW(shadowDensity(rsm, atTexel(5.5f, 2.5f, 2.0f), 0, 0.01f), Error);
}

// E_dir straight below a spot light at height h is I/h²; elsewhere on the open floor I·cos³θ/h² inside the cone
// and 0 outside; an open floor casts no shadow on itself.
TEST(DirectLight, BelowSpotIsIntensityOverHeightSquared) {
  const Scene s = bigFloor();
  const float h = 1.3f, intensity = 7.0f;
  const Light light = downSpot(h, 50.0f, intensity);
  RsmOptions ro;
  ro.size = 256;
  const Rsm rsm = renderRsm(s, light, ro);
  const int size = 65;  // odd: the centre pixel's ray is the axis
  const GBuffer g = renderGBuffer(s, topCamera(size, 3.0f), rsm, GBufferOptions{});
  const std::vector<glm::vec3> e = directIrradiance(g, light);
  const size_t c = g.index(size / 2, size / 2);
  ASSERT_TRUE(g.valid[c]);
  EXPECT_LT(glm::length(g.pWorld[c]), 1e-5f);
  EXPECT_NEAR(g.depth[c], 3.0f, 1e-5f);
  EXPECT_EQ(g.shadowDensity[c], 0.0f);
  EXPECT_NEAR(e[c].x, intensity / (h * h), 1e-5f * intensity / (h * h));
  const float cosOuter = std::cos(light.outerConeAngle);
  int inside = 0, outside = 0;
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    ASSERT_TRUE(g.valid[i]);
    const glm::vec3 toP = g.pWorld[i] - light.position;
    const float cosTheta = -toP.y / glm::length(toP);
    if (cosTheta > std::cos(light.outerConeAngle - glm::radians(3.0f))) {
      const float expected = intensity * cosTheta * cosTheta * cosTheta / (h * h);
      EXPECT_NEAR(e[i].y, expected, 1e-5f * expected);
      EXPECT_EQ(g.shadowDensity[i], 0.0f);
      ++inside;
    } else if (cosTheta < cosOuter) {
      EXPECT_EQ(e[i].y, 0.0f);
      ++outside;
    }
  }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(outside, 100);
  const std::vector<glm::vec3> l = directRadiance(g, e);
  EXPECT_NEAR(l[c].z, 0.9f / 3.14159265f * e[c].z, 1e-6f);
}

TEST(DirectLight, DirectionalIsIrradianceTimesCosine) {
  const Scene s = bigFloor();
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.5f, -1.0f, 0.0f));
  sun.intensity = 2.0f;
  const Rsm rsm = renderRsm(s, sun, RsmOptions{});
  const GBuffer g = renderGBuffer(s, topCamera(33, 3.0f), rsm, GBufferOptions{});
  const std::vector<glm::vec3> e = directIrradiance(g, sun);
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    ASSERT_TRUE(g.valid[i]);
    EXPECT_EQ(g.shadowDensity[i], 0.0f);
    EXPECT_NEAR(e[i].x, 2.0f * -sun.direction.y, 1e-6f);
  }
}

// A floating square occluder above the floor: its shadow is the square scaled by h/(h − h_occ) from the
// light's foot; density 1 well inside, 0 well outside (a few RSM texels of margin for the kernel).
TEST(ShadowDensity, OccluderCastsTheProjectedSquare) {
  Scene s = bigFloor();
  test::addBlock(s, {-0.3f, 0.8f, -0.3f}, {0.3f, 1.0f, 0.3f});
  test::finishScene(s);
  const float h = 2.0f;
  const Light light = downSpot(h, 45.0f, 5.0f);
  RsmOptions ro;
  ro.size = 256;
  const Rsm rsm = renderRsm(s, light, ro);
  const GBuffer g = renderGBuffer(s, topCamera(129, 3.0f), rsm, GBufferOptions{});
  const float shadowHalf = 0.3f * h / (h - 1.0f);  // the top face is the silhouette seen from the light
  const float texel = 2.0f * h * 1.0f / ro.size;   // RSM texel footprint on the floor (tan 45° = 1)
  int umbra = 0, lit = 0;
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    if (!g.valid[i] || std::abs(g.pWorld[i].y) > 1e-4f) continue;  // floor only
    const float r = std::max(std::abs(g.pWorld[i].x), std::abs(g.pWorld[i].z));
    if (r < shadowHalf - 4 * texel) {
      EXPECT_EQ(g.shadowDensity[i], 1.0f);
      ++umbra;
    } else if (r > shadowHalf + 4 * texel && r < 0.9f * h) {
      EXPECT_EQ(g.shadowDensity[i], 0.0f);
      ++lit;
    }
  }
  EXPECT_GT(umbra, 200);  // the block itself hides the inner part from the camera
  EXPECT_GT(lit, 500);
}

// ShadowMapLookup (SSE2 lanes for k = 4, the plain loop over its depth array otherwise) returns the same bits as
// the plain shadowDensity for every kernel size, on points around a shadow edge and outside the RSM.
TEST(ShadowDensity, LookupEqualsAlgorithm4ForEveryKernel) {
  Scene s = bigFloor();
  test::addBlock(s, {-0.3f, 0.8f, -0.3f}, {0.3f, 1.0f, 0.3f});
  test::finishScene(s);
  RsmOptions ro;
  ro.size = 64;
  const Rsm rsm = renderRsm(s, downSpot(2.0f, 45.0f, 5.0f), ro);
  const float bias = 0.01f;
  for (int k = 1; k <= 10; ++k) {
    const ShadowMapLookup lookup(rsm, k, bias);
    int partial = 0;
    for (int i = 0; i <= 200; ++i) {
      // A line across the shadow edge on the floor, beyond the RSM's edge at both ends.
      const glm::vec3 p(-2.5f + 0.025f * static_cast<float>(i), 0.0f, 0.37f);
      const float expected = shadowDensity(rsm, p, k, bias);
      EXPECT_EQ(lookup.density(p), expected) << "k = " << k << ", point " << i;
      partial += expected > 0.0f && expected < 1.0f;
    }
    if (k > 1) {
      EXPECT_GT(partial, 0) << "k = " << k << ": no point on the penumbra";
    }
  }
}

// The k = 4 lookup computes its floors and bounds in SSE2 lanes: the same bits as the reference on scattered
// points of a directional RSM (texel-boundary fractions, both sides of every RSM edge) and far outside it (the
// scalar fallback beyond 2^22 texels).
// The shadow-lookup tests' scene: a block floating over a big floor, and a 37² RSM of it.
Scene blockOverFloor() {
  Scene s = bigFloor();
  test::addBlock(s, {-0.3f, 0.8f, -0.3f}, {0.3f, 1.0f, 0.3f});
  test::finishScene(s);
  return s;
}
Rsm rsmOf(const Scene& s, const Light& light) {
  RsmOptions ro;
  ro.size = 37;
  return renderRsm(s, light, ro);
}
Light obliqueSun() {
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  return sun;
}
using test::UnitRandom;

TEST(ShadowDensity, Kernel4LanesEqualAlgorithm4) {
  const Scene s = blockOverFloor();
  const Rsm rsm = rsmOf(s, obliqueSun());
  const ShadowMapLookup lookup(rsm, 4, 0.01f);
  UnitRandom next{12345u};
  int partial = 0;
  for (int i = 0; i < 20000; ++i) {
    const float scale = i % 100 == 0 ? 1e7f : 3.0f;
    const glm::vec3 p(scale * (2.0f * next() - 1.0f), 1.2f * next(), scale * (2.0f * next() - 1.0f));
    const float expected = shadowDensity(rsm, p, 4, 0.01f);
    ASSERT_EQ(lookup.density(p), expected) << "point " << i;
    partial += expected > 0.0f && expected < 1.0f;
  }
  EXPECT_GT(partial, 100);
}

// The batched form the G-buffer pass uses (projections four at a time) against Algorithm 4 point by point: a
// directional and a spot RSM, points inside, outside and behind the light, far away and not finite, counts that
// are not multiples of four, and kernels 4 (the lanes) and 3 (point by point).
TEST(ShadowDensity, BatchedDensitiesEqualAlgorithm4) {
  const Scene s = blockOverFloor();
  const Rsm rsms[2] = {rsmOf(s, obliqueSun()), rsmOf(s, downSpot(1.9f, 60.0f, 10.0f))};
  UnitRandom next{987u};
  std::vector<glm::vec3> points;
  for (int i = 0; i < 4003; ++i) {
    const float scale = i % 100 == 0 ? 1e7f : 3.0f;
    points.emplace_back(scale * (2.0f * next() - 1.0f), 2.5f * next(), scale * (2.0f * next() - 1.0f));
  }
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  points[5] = glm::vec3(nan, 0.0f, 0.0f);
  points[6] = glm::vec3(0.0f, inf, 0.0f);
  points[7] = glm::vec3(0.1f, 1.9f, 0.1f);  // at the spot light
  // The four-lane projection bit for bit: densities are insensitive to an ulp, the projection is not.
  for (const Rsm& rsm : rsms) {
    int projected = 0;
    for (size_t i = 0; i + 4 <= points.size(); i += 4) {
      ShadowProjection lanes[4];
      const int ok = projectForShadow4(rsm, &points[i], lanes);
      for (int k = 0; k < 4; ++k) {
        ShadowProjection one;
        const bool expected = projectForShadow(rsm, points[i + k], one);
        ASSERT_EQ((ok >> k) & 1, expected ? 1 : 0) << "point " << i + k;
        if (!expected) continue;
        ++projected;
        ASSERT_EQ(std::memcmp(&lanes[k], &one, sizeof one), 0)
            << "point " << i + k << ": " << lanes[k].u << " " << lanes[k].v << " " << lanes[k].pointDepth << " vs "
            << one.u << " " << one.v << " " << one.pointDepth;
      }
    }
    EXPECT_GT(projected, 2000);
  }
  for (const Rsm& rsm : rsms)
    for (int kernel : {4, 3}) {
      const ShadowMapLookup lookup(rsm, kernel, 0.01f);
      for (int count : {4003, 4000, 3, 0}) {
        std::vector<float> batched(static_cast<size_t>(count) + 1, -7.0f);
        lookup.densities(points.data(), count, batched.data());
        int partial = 0, behind = 0;
        for (int i = 0; i < count; ++i) {
          const float expected = shadowDensity(rsm, points[i], kernel, 0.01f);
          ASSERT_EQ(std::memcmp(&batched[i], &expected, sizeof expected), 0)
              << "kernel " << kernel << " point " << i << ": " << batched[i] << " vs " << expected;
          partial += expected > 0.0f && expected < 1.0f;
          behind += points[i].y > 1.9f;
        }
        EXPECT_EQ(batched[count], -7.0f) << "wrote past the end";
        if (count > 1000) {
          EXPECT_GT(partial, 100);
          EXPECT_GT(behind, 100);  // above the spot light: behind it
        }
      }
    }
}

TEST(GBuffer, Fp16IsQuantizedFp32AndThreadsAgree) {
  Scene s = test::emptyScene();
  test::addRoom(s, {-1, 0, -1}, {1, 2, 1}, 4);
  test::addBlock(s, {-0.4f, 0.0f, -0.3f}, {0.2f, 0.9f, 0.3f});
  test::finishScene(s);
  Light light = downSpot(1.9f, 60.0f, 10.0f);
  const Rsm rsm = renderRsm(s, light, RsmOptions{});
  Camera cam;
  cam.eye = glm::vec3(0.1f, 1.2f, 0.9f);
  cam.target = glm::vec3(0.0f, 0.6f, -1.0f);
  cam.width = 160;
  cam.height = 120;
  GBufferOptions o;
  GBuffer one, two;
  {
    ThreadLimit limit(1);
    one = renderGBuffer(s, cam, rsm, o);
  }
  {
    ThreadLimit limit(2);
    two = renderGBuffer(s, cam, rsm, o);
  }
  EXPECT_EQ(0, std::memcmp(one.pWorld.data(), two.pWorld.data(), one.pWorld.size() * sizeof(glm::vec3)));
  EXPECT_EQ(one.shadowDensity, two.shadowDensity);
  EXPECT_EQ(one.valid, two.valid);
  o.fp16 = true;
  const GBuffer half = renderGBuffer(s, cam, rsm, o);
  int shadowed = 0;
  for (size_t i = 0; i < one.pixelCount(); ++i) {
    ASSERT_TRUE(one.valid[i]);  // inside a closed room every pixel shows a surface
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(half.pWorld[i][k], quantizeHalf(one.pWorld[i][k]));
      ASSERT_EQ(half.nWorld[i][k], quantizeHalf(one.nWorld[i][k]));
      ASSERT_EQ(half.albedo[i][k], quantizeHalf(one.albedo[i][k]));
    }
    ASSERT_EQ(half.depth[i], quantizeHalf(one.depth[i]));
    ASSERT_EQ(half.shadowDensity[i], quantizeHalf(one.shadowDensity[i]));
    // linear depth is −z in camera space
    const float z = (one.cameraFromWorld * glm::vec4(one.pWorld[i], 1.0f)).z;
    ASSERT_NEAR(one.depth[i], -z, 1e-5f * std::abs(z));
    shadowed += one.shadowDensity[i] > 0.5f;
  }
  EXPECT_GT(shadowed, 100) << "the block shadows part of the view";
}

TEST(BuffersIo, RsmAndGBufferRoundTripThroughExr) {
  Scene s = test::emptyScene();
  test::addRoom(s, {-1, 0, -1}, {1, 2, 1}, 2);
  test::finishScene(s);
  const std::string dir = test::makeTempDir("buffers");
  for (LightType type : {LightType::Spot, LightType::Directional}) {
    Light light = downSpot(1.9f, 50.0f, 10.0f);
    light.type = type;
    if (type == LightType::Directional) light.direction = glm::normalize(glm::vec3(0.2f, -1.0f, 0.1f));
    RsmOptions ro;
    ro.size = 64;
    const Rsm rsm = renderRsm(s, light, ro);
    writeExr(dir + "/rsm.exr", rsmToImage(rsm));
    const Rsm back = imageToRsm(readImage(dir + "/rsm.exr"), "rsm.exr");
    ASSERT_EQ(back.width, 64);
    EXPECT_EQ(back.view.type, type);
    EXPECT_EQ(back.depth, rsm.depth);
    EXPECT_EQ(back.area, rsm.area);
    EXPECT_EQ(back.solidAngle, rsm.solidAngle);
    EXPECT_EQ(back.valid, rsm.valid);
    EXPECT_EQ(0, std::memcmp(back.flux.data(), rsm.flux.data(), rsm.flux.size() * sizeof(glm::vec3)));
    EXPECT_EQ(back.view.lightFromWorld, rsm.view.lightFromWorld);
    EXPECT_NEAR(back.view.znear, rsm.view.znear, 1e-3f * rsm.view.znear);
    EXPECT_NEAR(back.view.zfar, rsm.view.zfar, 1e-4f * rsm.view.zfar);
    if (type == LightType::Spot)
      EXPECT_NEAR(back.view.tanHalfFov, rsm.view.tanHalfFov, 1e-6f);
    else
      EXPECT_NEAR(back.view.orthoHalfExtent, rsm.view.orthoHalfExtent, 1e-5f);
  }
  const Light light = downSpot(1.9f, 50.0f, 10.0f);
  const Rsm rsm = renderRsm(s, light, RsmOptions{});
  Camera cam;
  cam.eye = glm::vec3(0.0f, 1.0f, 0.9f);
  cam.target = glm::vec3(0.0f, 0.8f, -1.0f);
  cam.width = cam.height = 48;
  GBufferOptions go;
  go.fp16 = true;
  const GBuffer g = renderGBuffer(s, cam, rsm, go);
  writeExr(dir + "/gbuffer.exr", gbufferToImage(g), PixelType::Half);  // fp16 values survive a half file exactly
  const GBuffer gb = imageToGBuffer(readImage(dir + "/gbuffer.exr"), "gbuffer.exr");
  EXPECT_EQ(gb.depth, g.depth);
  EXPECT_EQ(gb.shadowDensity, g.shadowDensity);
  EXPECT_EQ(0, std::memcmp(gb.nWorld.data(), g.nWorld.data(), g.nWorld.size() * sizeof(glm::vec3)));
  EXPECT_EQ(gb.cameraFromWorld, g.cameraFromWorld);
  EXPECT_NEAR(gb.znear, g.znear, 1e-3f * g.znear);

  // A missing channel is an InputError naming the file and the channel.
  Image img = rsmToImage(rsm);
  Image without(img.width, img.height, {});
  for (const std::string& c : img.channels)
    if (c != "flux.G") without.setPlane(c, img.plane(c));
  without.matrices = img.matrices;
  try {
    imageToRsm(without, "dump/rsm.exr");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "dump/rsm.exr: has no channel 'flux.G'");
  }
  // Direct light image layout.
  const std::vector<glm::vec3> e = directIrradiance(g, light);
  const Image d = directToImage(g, e, directRadiance(g, e));
  for (const char* c : {"E_dir.R", "E_dir.G", "E_dir.B", "L_dir.R", "L_dir.G", "L_dir.B", "mask"})
    EXPECT_TRUE(d.hasChannel(c)) << c;
}
