// The gather on the bundled scenes, end to end through the rasterizer: open-plane against numerical quadrature
// of the one-bounce integral (the error shrinks as the RSM grows), visibility on = off where nothing can
// occlude, and leak-wall: no light reaches the second room with visibility, clearly some without.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/gtc/constants.hpp>

#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "tests/support.h"

namespace rsmref {
namespace {

struct Loaded {
  Scene scene;
  ResolvedSetup setup;
  explicit Loaded(const std::string& name) {
    scene = loadGltf(resolveScenePath(test::dataDir() + "/" + name));
    setup = resolveSetup(scene, SetupOverrides{});
  }
};

// open-plane (data/README.md): E_ind at a receiver point x = (1, y, z), n = (−1, 0, 0), from the lit disc
// r ≤ R = h tan 30° of the plane y = 0: ∫_D ρ/π E_dir(x_p) cos θ_p cos θ_x / d² dA_p with
// E_dir(r) = I h / (h² + r²)^{3/2}; midpoint rule in polar coordinates (independent of the gather).
double openPlaneQuadrature(glm::dvec3 x, double I, double h, double R, double rho, int n) {
  double sum = 0.0;
  const double dr = R / n, dphi = 2.0 * glm::pi<double>() / (4 * n);
  for (int i = 0; i < n; ++i) {
    const double r = (i + 0.5) * dr;
    const double eDir = I * h / std::pow(h * h + r * r, 1.5);
    for (int j = 0; j < 4 * n; ++j) {
      const double phi = (j + 0.5) * dphi;
      const glm::dvec3 p(r * std::cos(phi), 0.0, r * std::sin(phi));
      const glm::dvec3 v = x - p;
      const double d2 = glm::dot(v, v);
      const double cosP = v.y / std::sqrt(d2), cosX = v.x / std::sqrt(d2);
      if (cosP <= 0 || cosX <= 0) continue;
      sum += rho / glm::pi<double>() * eDir * cosP * cosX / d2 * r * dr * dphi;
    }
  }
  return sum;
}

TEST(GatherScenes, OpenPlaneConvergesToTheOneBounceIntegral) {
  Loaded s("open-plane");
  ASSERT_EQ(s.setup.onlyLight().type, LightType::Spot);
  const double I = s.setup.onlyLight().intensity, h = s.setup.onlyLight().position.y;
  const double R = h * std::tan(double(s.setup.onlyLight().outerConeAngle));
  EXPECT_NEAR(I, 10.0, 1e-6);
  const std::vector<glm::vec3> points = {{1, 0.5f, 0}, {1, 0.2f, 0.4f}, {1, 0.8f, -0.6f}, {1, 0.05f, 0}};
  const std::vector<glm::vec3> normals(points.size(), glm::vec3(-1, 0, 0));
  std::vector<double> exact;
  for (const auto& p : points) exact.push_back(openPlaneQuadrature(glm::dvec3(p), I, h, R, 0.5, 400));
  EXPECT_NEAR(openPlaneQuadrature({1, 0.5, 0}, I, h, R, 0.5, 400), 0.461694, 2e-6);  // data/README.md's figure
  EmbreeScene embree(s.scene);
  double previous = 1e9;
  for (int size : {64, 128, 256}) {
    RsmOptions ro;
    ro.size = size;
    const Rsm rsm = renderRsm(s.scene, s.setup.onlyLight(), ro);
    const GBuffer none = pointsOnlyGBuffer();
    Gather gather(embree, rsm, none, GatherOptions{});
    std::vector<glm::dvec3> e, eNoVis;
    GatherCounters counters;
    gather.gatherPoints(points, normals, e, eNoVis, counters);
    double worst = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      const double err = std::abs(e[i].x / exact[i] - 1.0);
      worst = std::max(worst, err);
      EXPECT_EQ(e[i], eNoVis[i]) << "nothing occludes in open-plane";
      EXPECT_EQ(e[i].x, e[i].y);  // grey
    }
    std::printf("open-plane, RSM %d²: worst relative error %.3e (E at the centre %.6f, quadrature %.6f)\n", size, worst,
                e[0].x, exact[0]);
    EXPECT_LT(worst, previous);
    previous = worst;
    if (size == 256) {
      EXPECT_LT(worst, 0.01);
    }
    EXPECT_EQ(counters.raysOccluded, 0u);
  }
}

TEST(GatherScenes, OpenPlaneVisibilityOnEqualsOff) {
  Loaded s("open-plane");
  RsmOptions ro;
  ro.size = 48;
  const Rsm rsm = renderRsm(s.scene, s.setup.onlyLight(), ro);
  Camera cam = s.setup.camera;
  cam.width = cam.height = 48;
  const GBuffer gbuffer = renderGBuffer(s.scene, cam, rsm, GBufferOptions{});
  EmbreeScene embree(s.scene);
  const GatherResult r = gatherReference(embree, rsm, gbuffer, GatherOptions{});
  ASSERT_GT(r.counters.raysCast + r.counters.raysCertain, 1000u);  // cast or proven unoccluded
  EXPECT_EQ(r.counters.raysOccluded, 0u);
  double sum = 0.0;
  for (size_t i = 0; i < r.eInd.size(); ++i) {
    ASSERT_EQ(r.eInd[i], r.eIndNoVis[i]) << i;
    sum += r.eInd[i].x;
  }
  EXPECT_GT(sum, 0.0);
}

TEST(GatherScenes, LeakWallSecondRoomGetsNothingWithVisibility) {
  Loaded s("leak-wall");
  RsmOptions ro;
  ro.size = 64;
  const Rsm rsm = renderRsm(s.scene, s.setup.onlyLight(), ro);
  Camera cam = s.setup.camera;  // camera_room2: room 2 seen from its far wall
  cam.width = cam.height = 48;
  const GBuffer gbuffer = renderGBuffer(s.scene, cam, rsm, GBufferOptions{});
  EmbreeScene embree(s.scene);
  const GatherResult r = gatherReference(embree, rsm, gbuffer, GatherOptions{});
  double withVis = 0.0, withoutVis = 0.0, maxWithout = 0.0;
  int room2 = 0, leaking = 0;
  for (size_t i = 0; i < gbuffer.pixelCount(); ++i) {
    if (!gbuffer.valid[i] || gbuffer.pWorld[i].x < 0.0f) continue;
    ++room2;
    withVis += r.eInd[i].x;
    withoutVis += r.eIndNoVis[i].x;
    maxWithout = std::max<double>(maxWithout, r.eIndNoVis[i].x);
    leaking += r.eIndNoVis[i].x > 0.0f;
    EXPECT_EQ(r.eInd[i], glm::vec3(0.0f)) << "pixel " << i << " at x = " << gbuffer.pWorld[i].x;
  }
  std::printf(
      "leak-wall room 2 (%d pixels): mean E_ind.R %.3e with visibility, %.3e without (max %.3e, %d pixels lit)\n",
      room2, withVis / room2, withoutVis / room2, maxWithout, leaking);
  EXPECT_GT(room2, int(gbuffer.pixelCount() / 2));
  EXPECT_EQ(withVis, 0.0);
  EXPECT_GT(leaking, room2 / 4);
  EXPECT_GT(withoutVis / room2, 1e-3);  // W/m²: clearly more than nothing
}

}  // namespace
}  // namespace rsmref
