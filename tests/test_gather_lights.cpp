// Several lights and point lights in the ground truth (issue 20): the reference of a light set is the sum of its
// lights' references; a point light's cube RSM conserves flux over the whole sphere (a closed room) and, over an
// open plane, carries exactly ρ·I times the plane's solid angle, with no seam in Algorithm 4; the one-bounce
// integral above a point-lit plane (numerical quadrature, independent of the RSM) is met as the RSM grows.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/gtc/constants.hpp>

#include "common/raster/cube_faces.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_geometry.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather_set.h"
#include "tests/support.h"

namespace rsmref {
namespace {

Scene loadBundled(const std::string& name) { return loadGltf(resolveScenePath(test::dataDir() + "/" + name)); }

std::vector<Light> lightsOf(const Scene& scene, const std::vector<std::string>& select) {
  SetupOverrides o;
  o.select = select;
  return resolveSetup(scene, o).lights;
}

struct Frame {
  std::vector<LightRsms> lights;
  GBuffer gbuffer;
};

Frame renderFrame(const Scene& scene, const std::vector<Light>& lights, int rsmSize, int cameraSize) {
  Frame f;
  RsmOptions ro;
  ro.size = rsmSize;
  f.lights = renderLightRsms(scene, lights, ro);
  Camera camera = resolveSetup(scene, {}).camera;
  camera.width = camera.height = cameraSize;
  f.gbuffer = renderGBuffer(scene, camera, f.lights[0], GBufferOptions{});
  return f;
}

TEST(GatherLights, TwoSpotReferenceIsTheSumOfTheSingleLightReferences) {
  const Scene scene = loadBundled("several-lights");
  const EmbreeScene embree(scene);
  const Frame both = renderFrame(scene, lightsOf(scene, {"key", "fill"}), 64, 40);
  ASSERT_EQ(both.lights.size(), 2u);
  const GatherResult sum = gatherReference(GatherSet(embree, both.lights, both.gbuffer, GatherOptions{}));
  double total = 0.0;
  for (size_t l = 0; l < 2; ++l) {
    const Frame one = renderFrame(scene, {both.lights[l].light}, 64, 40);
    const GatherResult single = gatherReference(embree, one.lights[0].rsms[0], one.gbuffer, GatherOptions{});
    ASSERT_EQ(sum.lightInd.size(), 2u);
    for (size_t i = 0; i < single.eInd.size(); ++i) {
      ASSERT_EQ(sum.lightInd[l][i], single.eInd[i]) << "light " << l << " pixel " << i;  // the same bits
      ASSERT_EQ(sum.lightIndNoVis[l][i], single.eIndNoVis[i]) << "light " << l << " pixel " << i;
      total += single.eInd[i].x;
    }
  }
  double worst = 0.0, sumX = 0.0;
  for (size_t i = 0; i < sum.eInd.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      // The light set's value is the float sum of its lights' (gather_set.h): within float rounding of that one
      // addition of the exact sum, and bit for bit the float addition.
      const float a = sum.lightInd[0][i][c], b = sum.lightInd[1][i][c];
      const double expected = double(a) + double(b);
      ASSERT_EQ(sum.eInd[i][c], a + b) << i;
      ASSERT_NEAR(sum.eInd[i][c], expected, 0x1p-24 * std::abs(expected)) << i;
      worst = std::max(worst, std::abs(sum.eInd[i][c] - expected) / std::max(1e-30, std::abs(expected)));
    }
    sumX += sum.eInd[i].x;
  }
  EXPECT_GT(total, 0.0);
  EXPECT_NEAR(sumX, total, 1e-5 * total);
  std::printf("two spots: reference = key + fill, worst relative difference %.2e\n", worst);
}

TEST(GatherLights, PointLightInAClosedWhiteRoomConservesFlux) {
  const Scene scene = loadBundled("white-room");
  const std::vector<Light> lights = lightsOf(scene, {});
  ASSERT_EQ(lights.size(), 1u);
  const Light& bulb = lights[0];
  ASSERT_EQ(bulb.type, LightType::Point);
  for (int size : {64, 255, 256}) {  // an odd size too: no texel centre on a face edge either way
    RsmOptions ro;
    ro.size = size;
    const std::vector<Rsm> faces = renderLightRsms(scene, bulb, ro);
    ASSERT_EQ(faces.size(), 6u);
    glm::dvec3 flux(0.0);
    double solidAngle = 0.0;
    size_t valid = 0, texels = 0;
    for (int f = 0; f < kCubeFaceCount; ++f) {
      const Rsm& rsm = faces[f];
      EXPECT_EQ(rsm.view.cubeFace, f);
      EXPECT_EQ(rsm.view.tanHalfFov, 1.0f);
      double faceOmega = 0.0;
      for (size_t i = 0; i < rsm.texelCount(); ++i) {
        valid += rsm.valid[i];
        faceOmega += rsm.solidAngle[i];
        flux += glm::dvec3(rsm.flux[i]);
        // Φ_p = ρ · I · Δω_p (f = 1 for a point light).
        ASSERT_NEAR(rsm.flux[i].x, 0.5f * bulb.intensity * rsm.solidAngle[i], 1e-6f * rsm.flux[i].x + 1e-12f);
      }
      EXPECT_NEAR(faceOmega, 2.0 * glm::pi<double>() / 3.0, 1e-5) << "face " << cubeFaceName(f) << ": 4·F(1, 1) = 2π/3";
      solidAngle += faceOmega;
      texels += rsm.texelCount();
    }
    EXPECT_EQ(valid, texels) << "a closed room fills every texel of every face";
    EXPECT_NEAR(solidAngle, 4.0 * glm::pi<double>(), 4e-5);
    const double expected = 0.5 * 4.0 * glm::pi<double>() * bulb.intensity;  // Σ Φ = ρ · 4π · I
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(flux[c], expected, 1e-5 * expected) << "size " << size;
    std::printf("white room, point light, 6 x %d²: sum of flux %.7f W, rho 4 pi I = %.7f W\n", size, flux.x, expected);
  }
}

// open-plane with its spot replaced by a point light at (0, h, 0). At h = 1 the plane's edges lie exactly on the
// cube's seams (the −y face sees |x|, |z| ≤ h); at h = 0.5 the plane reaches 63° out and five faces share it.
struct PointOverPlane {
  Scene scene;
  Light light;
  explicit PointOverPlane(float h) : scene(loadBundled("open-plane")) {
    SetupOverrides o;
    o.light.type = LightType::Point;
    o.light.position = glm::vec3(0.0f, h, 0.0f);
    light = resolveSetup(scene, o).onlyLight();
  }
};

TEST(GatherLights, PointLightOverAPlaneCarriesRhoITimesItsSolidAngle) {
  for (auto [height, sharing] : {std::pair{1.0f, 1}, std::pair{0.5f, 5}}) {
    PointOverPlane s(height);
    ASSERT_EQ(s.light.type, LightType::Point);
    const double h = s.light.position.y, a = 1.0;  // the lit plane is [−1, 1]² at y = 0 (data/README.md)
    // The square seen from above its centre: 4·asin(a² / (a² + h²)) (light_geometry.h, squareFrustumSolidAngle).
    const double omega = squareFrustumSolidAngle(a / h);
    RsmOptions ro;
    ro.size = 256;
    const std::vector<Rsm> faces = renderLightRsms(s.scene, s.light, ro);
    double flux = 0.0;
    int facesSeeingThePlane = 0;
    for (const Rsm& rsm : faces) {
      bool sees = false;
      for (size_t i = 0; i < rsm.texelCount(); ++i)
        if (rsm.valid[i] && std::abs(rsm.pWorld[i].y) < 1e-4f) {
          flux += rsm.flux[i].x;
          sees = true;
        }
      facesSeeingThePlane += sees;
    }
    EXPECT_EQ(facesSeeingThePlane, sharing) << "height " << height;
    const double expected = 0.5 * s.light.intensity * omega;
    // Texels straddling the plane's edge count whole or not at all (measured: 1e-8 relative; a texel row along the
    // four edges would be 4e-3).
    EXPECT_NEAR(flux, expected, 1e-4 * expected);
    std::printf("point at height %.1f over the plane (%d faces): flux on it %.7f W, rho I Omega = %.7f W\n", height,
                sharing, flux, expected);

    // Direct light from the cube: Algorithm 4 finds nothing in shadow on the plane, seams included.
    Camera camera = resolveSetup(s.scene, {}).camera;
    camera.eye = glm::vec3(0.0f, 2.0f, 0.0f);  // straight down: most of the plane, every face's part of it
    camera.target = glm::vec3(0.0f);
    camera.up = glm::vec3(0.0f, 0.0f, -1.0f);
    camera.yfov = 1.2f;
    camera.width = camera.height = 96;
    LightRsms cube{s.light, faces};
    const GBuffer g = renderGBuffer(s.scene, camera, cube, GBufferOptions{});
    const std::vector<glm::vec3> eDir = directIrradiance(g, s.light);
    int onPlane = 0;
    for (size_t i = 0; i < g.pixelCount(); ++i) {
      if (!g.valid[i] || std::abs(g.pWorld[i].y) > 1e-4f) continue;
      ++onPlane;
      ASSERT_EQ(g.shadowDensity[i], 0.0f)
          << "pixel " << i << " at face " << cubeFaceName(cubeFaceOf(g.pWorld[i] - s.light.position));
      const glm::dvec3 d = glm::dvec3(s.light.position) - glm::dvec3(g.pWorld[i]);
      const double r2 = glm::dot(d, d);
      ASSERT_NEAR(eDir[i].x, s.light.intensity * d.y / (r2 * std::sqrt(r2)), 1e-5 * eDir[i].x);  // I cos θ / d²
    }
    EXPECT_GT(onPlane, 3000);
  }
}

// E_ind at x (normal (−1, 0, 0), on the receiver x = 1) from the point-lit square [−1, 1]² at y = 0:
// ∫ ρ/π · I h / (h² + r²)^{3/2} · cos θ_p cos θ_x / d² dA, midpoint rule on n × n cells.
double pointOverSquareQuadrature(glm::dvec3 x, double I, double h, double rho, int n) {
  double sum = 0.0;
  const double cell = 2.0 / n;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const glm::dvec3 p(-1.0 + (i + 0.5) * cell, 0.0, -1.0 + (j + 0.5) * cell);
      const double r2 = p.x * p.x + p.z * p.z;
      const double eDir = I * h / std::pow(h * h + r2, 1.5);
      const glm::dvec3 v = x - p;
      const double d2 = glm::dot(v, v), d = std::sqrt(d2);
      const double cosP = v.y / d, cosX = v.x / d;
      if (cosP > 0 && cosX > 0) sum += rho / glm::pi<double>() * eDir * cosP * cosX / d2 * cell * cell;
    }
  return sum;
}

TEST(GatherLights, PointLightOverAPlaneConvergesToTheOneBounceIntegral) {
  PointOverPlane s(0.5f);
  const double I = s.light.intensity, h = s.light.position.y;
  const std::vector<glm::vec3> points = {{1, 0.5f, 0}, {1, 0.3f, 0.5f}, {1, 0.8f, -0.6f}};
  const std::vector<glm::vec3> normals(points.size(), glm::vec3(-1, 0, 0));
  std::vector<double> exact;
  for (const auto& p : points) exact.push_back(pointOverSquareQuadrature(glm::dvec3(p), I, h, 0.5, 1000));
  const EmbreeScene embree(s.scene);
  const GBuffer none = pointsOnlyGBuffer();
  double previous = 1e9;
  for (int size : {64, 128, 256}) {
    RsmOptions ro;
    ro.size = size;
    const std::vector<LightRsms> lights = renderLightRsms(s.scene, std::vector<Light>{s.light}, ro);
    const GatherSet gather(embree, lights, none, GatherOptions{});
    std::vector<glm::dvec3> e, eNoVis;
    GatherCounters counters;
    gather.gatherPoints(points, normals, e, eNoVis, counters);
    double worst = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      worst = std::max(worst, std::abs(e[i].x / exact[i] - 1.0));
      EXPECT_EQ(e[i], eNoVis[i]) << "nothing occludes in open-plane";
    }
    std::printf("point over plane, cube 6 x %d²: worst relative error %.3e (E %.6f, quadrature %.6f)\n", size, worst,
                e[0].x, exact[0]);
    EXPECT_LT(worst, previous);
    previous = worst;
    if (size == 256) {
      EXPECT_LT(worst, 0.01);
    }
  }
}

TEST(GatherLights, OneLightGatherSetIsThePlainGather) {
  const Scene scene = loadBundled("cornell-box");
  const EmbreeScene embree(scene);
  const Frame f = renderFrame(scene, lightsOf(scene, {}), 48, 32);
  const GatherResult plain = gatherReference(embree, f.lights[0].rsms[0], f.gbuffer, GatherOptions{});
  const GatherResult set = gatherReference(GatherSet(embree, f.lights, f.gbuffer, GatherOptions{}));
  ASSERT_EQ(plain.eInd.size(), set.eInd.size());
  EXPECT_TRUE(set.lightInd.empty()) << "one light: no per-light copies";
  for (size_t i = 0; i < plain.eInd.size(); ++i) {
    ASSERT_EQ(plain.eInd[i], set.eInd[i]) << i;
    ASSERT_EQ(plain.eIndNoVis[i], set.eIndNoVis[i]) << i;
  }
  EXPECT_EQ(plain.counters.raysCast, set.counters.raysCast);
}

}  // namespace
}  // namespace rsmref
