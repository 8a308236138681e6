// The shadow-map direct light (Algorithm 4 on the RSM) against Embree-traced shadow rays: equal except near
// shadow edges, where PCF blurs over a few RSM texels. An independent computation: its own small Embree scene
// (not reference/gather's), one rtcOccluded1 ray per G-buffer pixel towards the light.
#include <gtest/gtest.h>

#include <embree3/rtcore.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/raster_test_scenes.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

class OcclusionScene {
 public:
  explicit OcclusionScene(const Scene& s) {
    device_ = rtcNewDevice(nullptr);
    scene_ = rtcNewScene(device_);
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    float* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), s.positions.size()));
    for (size_t i = 0; i < s.positions.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = s.positions[i][k];
    unsigned* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), s.triangleCount()));
    for (size_t i = 0; i < s.indices.size(); ++i) t[i] = s.indices[i];
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene_);
  }
  ~OcclusionScene() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  // 1 when the segment from p to q is free.
  int visible(const glm::vec3& p, const glm::vec3& q) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay ray{};
    ray.org_x = p.x, ray.org_y = p.y, ray.org_z = p.z;
    const glm::vec3 d = q - p;
    ray.dir_x = d.x, ray.dir_y = d.y, ray.dir_z = d.z;
    ray.tnear = 0.0f;
    ray.tfar = 1.0f - 1e-4f;
    ray.mask = 0xffffffffu;
    ray.flags = 0;
    rtcOccluded1(scene_, &ctx, &ray);
    return ray.tfar == -std::numeric_limits<float>::infinity() ? 0 : 1;
  }

 private:
  RTCDevice device_;
  RTCScene scene_;
};

// A constant z-bias (Algorithm 4) cannot follow the depth slope of surfaces the light grazes: they self-shadow
// ("acne") whatever the bias. Such pixels (light more than ~84° from the normal, E_dir < 10% of its
// normal-incidence value) are counted but not compared.
constexpr float kGrazingCosine = 0.1f;

struct Agreement {
  int grazing = 0;
  int compared = 0, equal = 0, nearEdge = 0, farFromEdge = 0;
  double maxFarError = 0.0;
};

// Compares E_dir from the shadow map with I·f·cos/d² · V_Embree on every lit-facing pixel. A pixel counts as
// near a shadow edge when the Embree visibility changes within `edgeRadius` pixels of it.
Agreement compareWithShadowRays(const Scene& scene, const Camera& camera, const Light& light, int edgeRadius,
                                int rsmSize = 512) {
  RsmOptions ro;
  ro.size = rsmSize;
  const Rsm rsm = renderRsm(scene, light, ro);
  const GBuffer g = renderGBuffer(scene, camera, rsm, GBufferOptions{});  // the default bias
  const std::vector<glm::vec3> e = directIrradiance(g, light);
  const OcclusionScene occlusion(scene);
  const float eps = 1e-4f * glm::length(scene.bounds.diagonal());
  std::vector<int> v(g.pixelCount(), -1);
  std::vector<float> unshadowed(g.pixelCount(), 0.0f);
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    if (!g.valid[i]) continue;
    unshadowed[i] = unshadowedDirectIrradiance(light, g.pWorld[i], g.nWorld[i]).y;
    if (unshadowed[i] <= 0.0f) continue;
    if (glm::dot(g.nWorld[i], glm::normalize(light.position - g.pWorld[i])) < kGrazingCosine) {
      v[i] = -2;
      continue;
    }
    v[i] = occlusion.visible(g.pWorld[i] + eps * g.nWorld[i], light.position);
  }
  Agreement a;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.index(x, y);
      if (v[i] == -2) ++a.grazing;
      if (v[i] < 0) continue;
      ++a.compared;
      const float expected = unshadowed[i] * static_cast<float>(v[i]);
      if (std::abs(e[i].y - expected) <= 1e-6f * unshadowed[i]) {
        ++a.equal;
        continue;
      }
      bool edge = false;
      for (int dy = -edgeRadius; dy <= edgeRadius && !edge; ++dy)
        for (int dx = -edgeRadius; dx <= edgeRadius && !edge; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= g.width || yy >= g.height) continue;
          const int w = v[g.index(xx, yy)];
          edge = w >= 0 && w != v[i];
        }
      if (edge) {
        ++a.nearEdge;
      } else {
        ++a.farFromEdge;
        a.maxFarError = std::max(a.maxFarError, double(std::abs(e[i].y - expected) / unshadowed[i]));
      }
    }
  return a;
}

void report(const char* name, const Agreement& a) {
  std::printf(
      "%s: %d lit-facing pixels; equal %.3f%%, differing within the edge radius %.3f%%, elsewhere %.3f%% "
      "(worst relative error there %.3f); %d grazing pixels not compared\n",
      name, a.compared, 100.0 * a.equal / a.compared, 100.0 * a.nearEdge / a.compared,
      100.0 * a.farFromEdge / a.compared, a.maxFarError, a.grazing);
}

}  // namespace

// Our own closed room with a block standing on the floor and one floating (both cast shadows on the floor and
// a wall), lit by a spot on the ceiling; the camera looks at the shadows.
TEST(DirectShadow, ShadowMapMatchesShadowRaysInBuiltRoom) {
  Scene s = test::emptyScene();
  test::addRoom(s, {-1, 0, -1}, {1, 2, 1}, 4);
  test::addBlock(s, {-0.6f, 0.0f, -0.5f}, {-0.1f, 1.0f, 0.0f});
  test::addBlock(s, {0.2f, 0.7f, 0.1f}, {0.5f, 0.9f, 0.4f});
  test::finishScene(s);
  Light light;
  light.type = LightType::Spot;
  light.position = glm::vec3(0.1f, 1.9f, 0.1f);
  light.direction = glm::vec3(0, -1, 0);
  light.intensity = 10.0f;
  light.innerConeAngle = light.outerConeAngle = glm::radians(55.0f);
  Camera cam;
  cam.eye = glm::vec3(0.0f, 1.5f, 0.95f);
  cam.target = glm::vec3(-0.1f, 0.3f, -0.6f);
  cam.yfov = glm::radians(60.0f);
  cam.width = cam.height = 256;
  const Agreement a = compareWithShadowRays(s, cam, light, 3);
  report("built room", a);
  ASSERT_GT(a.compared, 256 * 256 / 4);
  EXPECT_GT(a.equal, 0.95 * a.compared);
  EXPECT_LT(a.farFromEdge, 0.005 * a.compared);
}

TEST(DirectShadow, ShadowMapMatchesShadowRaysInBundledCornellBox) {
  const std::string path = test::dataDir() + "/cornell-box/cornell-box.gltf";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is absent";
  const Scene s = loadGltf(path);
  const ResolvedSetup setup = resolveSetup(s, SetupOverrides{});
  Camera cam = setup.camera;
  cam.width = cam.height = 256;
  const Agreement a = compareWithShadowRays(s, cam, setup.onlyLight(), 3);
  report("data/cornell-box", a);
  ASSERT_GT(a.compared, 256 * 256 / 4);
  EXPECT_GT(a.equal, 0.95 * a.compared);
  EXPECT_LT(a.farFromEdge, 0.005 * a.compared);
}
