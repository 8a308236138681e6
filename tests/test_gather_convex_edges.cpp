// The reference at convex edges (issue 30): a shading point just below a box's top edge must not be carried
// across the edge by its ray end's move (ray_ends.h), where the other face's near-field patches, whose footprints
// overhang the edge, then lit it with half a patch's radiosity. Checked against an independent quadrature of
// the one-bounce integral at the two pixels that spiked (Cornell box, 128², RSM 64/96/128), and by the absence
// of isolated peaks along the convex edges of the bundled boxes and of boxes at several orientations over a
// subset of RSM sizes (scripts/spike-sweep runs every size from 48 to 256).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rasterizer.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"
#include "reference/gather/traced_direct.h"
#include "tests/support.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

// The one-bounce irradiance at x (unit normal n) without any RSM: E_ind = ∫ L_1(y(ω)) cos θ dω over x's
// hemisphere, L_1(y) = ρ(y)/π · Σ_lights E_dir_traced(y) at the first hit y, by stratified cosine-weighted
// sampling (strata² jittered strata, fixed seed): E_ind = π · mean L_1.
double oneBounceQuadrature(const EmbreeScene& embree, const std::vector<Light>& lights, const glm::vec3& x,
                           const glm::vec3& n, int strata, float rayEpsilon) {
  const Scene& scene = embree.scene();
  const glm::vec3 t =
      glm::normalize(std::abs(n.x) < 0.9f ? glm::cross(n, glm::vec3(1, 0, 0)) : glm::cross(n, glm::vec3(0, 1, 0)));
  const glm::vec3 b = glm::cross(n, t);
  const glm::vec3 origin = x + rayEpsilon * n;
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  double sum = 0.0;
  for (int i = 0; i < strata; ++i)
    for (int j = 0; j < strata; ++j) {
      const double u = (i + jitter(rng)) / strata, v = (j + jitter(rng)) / strata;
      const double r = std::sqrt(u), phi = 2.0 * glm::pi<double>() * v;
      const glm::vec3 dir = glm::normalize(float(r * std::cos(phi)) * t + float(r * std::sin(phi)) * b +
                                           float(std::sqrt(std::max(0.0, 1.0 - u))) * n);
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRayHit rh{};
      rh.ray.org_x = origin.x;
      rh.ray.org_y = origin.y;
      rh.ray.org_z = origin.z;
      rh.ray.dir_x = dir.x;
      rh.ray.dir_y = dir.y;
      rh.ray.dir_z = dir.z;
      rh.ray.tfar = 1e30f;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(embree.handle(), &context, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      const uint32_t tri = rh.hit.primID;
      const SurfacePoint y = interpolateSurface(scene, tri, glm::vec3(1.0f - rh.hit.u - rh.hit.v, rh.hit.u, rh.hit.v));
      const glm::vec3 ny = glm::dot(y.nWorld, dir) > 0.0f ? -y.nWorld : y.nWorld;
      const glm::vec3 rho = glm::vec3(scene.baseColor(tri, y.uv));
      const glm::vec3 end = liftedRayEnd(embree, y.pWorld, ny, rayEpsilon, ViewerSide::atPoint(x));
      for (const Light& light : lights)
        sum += double(rho.x) / glm::pi<double>() * tracedDirectIrradiance(embree, light, y.pWorld, ny, end).x;
    }
  return glm::pi<double>() * sum / (double(strata) * strata);
}

struct Bundled {
  Scene scene;
  ResolvedSetup setup;
  explicit Bundled(const std::string& name, int resolution) {
    scene = loadGltf(resolveScenePath(test::dataDir() + "/" + name));
    SetupOverrides o;
    setup = resolveSetup(scene, o);
    setup.camera.width = setup.camera.height = resolution;
  }
};

TEST(GatherConvexEdges, CornellTallBoxTopEdgePixelsMatchAQuadrature) {
  // The pixels of `rsmref reference data/cornell-box --resolution 128x128 --rsm-size 96` that read 6.61 and
  // 5.90 W/m² (every neighbour 0.03–1.05), 0.17 and 0.34 mm below the tall box's convex top edge.
  const Bundled c("cornell-box", 128);
  const EmbreeScene embree(c.scene);
  const float eps = kAutoRayEpsilonScale * embree.sceneScale();
  const std::vector<LightRsms> first = renderLightRsms(c.scene, c.setup.lights, RsmOptions{});
  const GBuffer g = renderGBuffer(c.scene, c.setup.camera, first[0], GBufferOptions{});
  std::vector<glm::vec3> p, n;
  for (auto [x, y] : {std::pair{32, 51}, std::pair{19, 52}}) {
    ASSERT_TRUE(g.valid[g.index(x, y)]);
    p.push_back(g.pWorld[g.index(x, y)]);
    n.push_back(g.nWorld[g.index(x, y)]);
  }
  std::vector<double> truth;
  for (size_t i = 0; i < p.size(); ++i)
    truth.push_back(oneBounceQuadrature(embree, c.setup.lights, p[i], n[i], 96, eps));
  for (int size : {64, 96, 128}) {
    RsmOptions ro;
    ro.size = size;
    const std::vector<LightRsms> lights = renderLightRsms(c.scene, c.setup.lights, ro);
    const GBuffer none = pointsOnlyGBuffer();
    const GatherSet gather(embree, lights, none, GatherOptions{});
    std::vector<glm::dvec3> e, eNoVis;
    GatherCounters counters;
    gather.gatherPoints(p, n, e, eNoVis, counters);
    for (size_t i = 0; i < p.size(); ++i) {
      std::printf("RSM %d, point %zu (%.5f, %.6f, %.5f): E_ind %.4f, E_ind_novis %.4f, quadrature %.4f W/m²\n", size, i,
                  p[i].x, p[i].y, p[i].z, e[i].x, eNoVis[i].x, truth[i]);
      EXPECT_NEAR(e[i].x / truth[i], 1.0, 0.08) << "RSM " << size << ", point " << i;
    }
  }
}

// The convex edges of a scene's meshes: pairs of triangles sharing an edge (the same corner positions) with
// the second's far corner behind the first's plane.
struct Segment {
  glm::vec3 a, b;
};
std::vector<Segment> convexEdges(const Scene& scene) {
  std::vector<Segment> edges;
  const size_t n = scene.triangleCount();
  auto corner = [&](size_t t, int k) { return scene.positions[scene.indices[3 * t + k]]; };
  for (size_t t = 0; t < n; ++t) {
    const glm::vec3 nt = glm::normalize(glm::cross(corner(t, 1) - corner(t, 0), corner(t, 2) - corner(t, 0)));
    for (size_t u = t + 1; u < n; ++u)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const glm::vec3 a = corner(t, i), b = corner(t, (i + 1) % 3);
          if (!(corner(u, j) == b && corner(u, (j + 1) % 3) == a)) continue;
          const glm::vec3 far = corner(u, (j + 2) % 3);
          if (glm::dot(nt, far - a) < -1e-4f * glm::length(far - a)) edges.push_back({a, b});
        }
  }
  return edges;
}

float distanceToSegment(const glm::vec3& p, const Segment& s) {
  const glm::vec3 d = s.b - s.a;
  const float t = std::clamp(glm::dot(p - s.a, d) / glm::dot(d, d), 0.0f, 1.0f);
  return glm::length(p - (s.a + t * d));
}

// RSM sizes for the peak test: RSMREF_SPIKE_SIZES="48:256:8" (first:last:step; scripts/spike-sweep), else a
// subset with the sizes that spiked before the fix.
std::vector<int> sweepSizes(std::vector<int> subset) {
  const char* env = std::getenv("RSMREF_SPIKE_SIZES");
  int first = 0, last = 0, step = 0;
  if (!env || std::sscanf(env, "%d:%d:%d", &first, &last, &step) != 3 || step < 1) return subset;
  std::vector<int> sizes;
  for (int s = first; s <= last; s += step) sizes.push_back(s);
  return sizes;
}

// E_ind at the pixels within bandWidth of a convex edge and their neighbours (the others are left out of the
// gather: a pixel's value does not depend on which others are gathered), and every band pixel above 1.5 × the
// largest of its eight neighbours by more than floor W/m² (an isolated peak; a real edge has a side, not a point).
struct PeakReport {
  int checked = 0, peaks = 0;
  std::string worst;
  double worstRatio = 0.0;
};
PeakReport isolatedPeaks(const Scene& scene, const std::vector<Light>& lightList, const Camera& camera, int rsmSize,
                         float bandWidth, float floor) {
  RsmOptions ro;
  ro.size = rsmSize;
  const std::vector<LightRsms> lights = renderLightRsms(scene, lightList, ro);
  GBuffer g = renderGBuffer(scene, camera, lights[0], GBufferOptions{});
  const std::vector<Segment> edges = convexEdges(scene);
  std::vector<uint8_t> band(g.pixelCount(), 0), wanted(g.pixelCount(), 0);
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    if (!g.valid[i]) continue;
    for (const Segment& e : edges)
      if (distanceToSegment(g.pWorld[i], e) < bandWidth) {
        band[i] = 1;
        break;
      }
  }
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (band[g.index(x, y)])
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (x + dx >= 0 && y + dy >= 0 && x + dx < g.width && y + dy < g.height)
              wanted[g.index(x + dx, y + dy)] = 1;
  for (size_t i = 0; i < g.pixelCount(); ++i) g.valid[i] = g.valid[i] && wanted[i];
  const EmbreeScene embree(scene);
  const GatherResult r = gatherReference(GatherSet(embree, lights, g, GatherOptions{}));
  PeakReport report;
  for (int y = 1; y + 1 < g.height; ++y)
    for (int x = 1; x + 1 < g.width; ++x) {
      const size_t i = g.index(x, y);
      if (!band[i]) continue;
      bool full = true;
      glm::vec3 largest(0.0f);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const size_t j = g.index(x + dx, y + dy);
          full = full && g.valid[j];
          largest = glm::max(largest, r.eInd[j]);
        }
      if (!full) continue;
      ++report.checked;
      for (int c = 0; c < 3; ++c) {
        const float v = r.eInd[i][c];
        if (!(v > 1.5f * largest[c] && v - largest[c] > floor)) continue;
        ++report.peaks;
        const double ratio = v / std::max(largest[c], 1e-30f);
        if (ratio > report.worstRatio) {
          report.worstRatio = ratio;
          char buf[160];
          std::snprintf(buf, sizeof buf,
                        "pixel (%d, %d) at (%.5f, %.5f, %.5f) normal (%.3f, %.3f, %.3f), channel %d: %.4g W/m2, "
                        "neighbours at most %.4g",
                        x, y, g.pWorld[i].x, g.pWorld[i].y, g.pWorld[i].z, g.nWorld[i].x, g.nWorld[i].y, g.nWorld[i].z,
                        c, double(v), double(largest[c]));
          report.worst = buf;
        }
      }
    }
  return report;
}

TEST(GatherConvexEdges, NoIsolatedPeaksAlongTheBundledBoxesEdges) {
  // The sizes that spiked before the fix (several-lights, with its point light's six faces, costs 3 × more).
  for (const char* name : {"cornell-box", "several-lights"}) {
    const Bundled c(name, 128);
    for (int size :
         sweepSizes(std::string(name) == "cornell-box" ? std::vector<int>{64, 96, 128} : std::vector<int>{96})) {
      const PeakReport r = isolatedPeaks(c.scene, c.setup.lights, c.setup.camera, size, 0.02f, 0.02f);
      std::printf("%s, RSM %d: %d band pixels, %d isolated peaks%s%s\n", name, size, r.checked, r.peaks,
                  r.peaks ? "; worst " : "", r.worst.c_str());
      EXPECT_GT(r.checked, 300) << name;
      EXPECT_EQ(r.peaks, 0) << name << ", RSM " << size << ": " << r.worst;
    }
  }
}

// Boxes turned about y by 0°, 30° and 55° and one tilted about x and z, under a spot light in a room: convex edges
// at many orientations to the RSM's texel grid.
Scene convexBoxesScene() {
  Scene scene;
  Material white;
  white.baseColorFactor = glm::vec4(0.7f, 0.7f, 0.7f, 1.0f);
  scene.materials.push_back(white);
  const glm::vec3 lo(-2, 0, -2), hi(2, 2.5f, 2), d = hi - lo;  // the room, inward
  test::addQuad(scene, {lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z});
  test::addQuad(scene, {lo.x, hi.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z});
  test::addQuad(scene, lo, {0, d.y, 0}, {0, 0, d.z});
  test::addQuad(scene, {hi.x, lo.y, lo.z}, {0, 0, d.z}, {0, d.y, 0});
  test::addQuad(scene, lo, {d.x, 0, 0}, {0, d.y, 0});
  test::addQuad(scene, {lo.x, lo.y, hi.z}, {0, d.y, 0}, {d.x, 0, 0});
  auto box = [&](glm::vec3 centre, glm::vec3 half, glm::mat3 rotation) {
    // The unit cube's outward faces (corner, edge u, edge v with u × v outward), turned and placed.
    const glm::vec3 faces[6][3] = {{{-1, -1, 1}, {2, 0, 0}, {0, 2, 0}}, {{1, -1, -1}, {-2, 0, 0}, {0, 2, 0}},
                                   {{1, -1, 1}, {0, 0, -2}, {0, 2, 0}}, {{-1, -1, -1}, {0, 0, 2}, {0, 2, 0}},
                                   {{-1, 1, 1}, {2, 0, 0}, {0, 0, -2}}, {{-1, -1, -1}, {2, 0, 0}, {0, 0, 2}}};
    for (const auto& f : faces)
      test::addQuad(scene, centre + rotation * (half * f[0]), rotation * (half * f[1]), rotation * (half * f[2]));
  };
  auto aboutY = [](float deg) {
    return glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(deg), glm::vec3(0, 1, 0)));
  };
  box({-1.0f, 0.4f, -0.6f}, {0.35f, 0.4f, 0.35f}, aboutY(0));
  box({0.1f, 0.6f, -0.9f}, {0.3f, 0.6f, 0.3f}, aboutY(30));
  box({1.1f, 0.3f, -0.2f}, {0.4f, 0.3f, 0.3f}, aboutY(55));
  box({0.0f, 1.0f, 0.3f}, {0.25f, 0.25f, 0.25f},
      glm::mat3(glm::rotate(glm::rotate(glm::mat4(1.0f), glm::radians(20.0f), glm::vec3(1, 0, 0)), glm::radians(35.0f),
                            glm::vec3(0, 0, 1))));
  return scene;
}

TEST(GatherConvexEdges, NoIsolatedPeaksAlongConvexEdgesAtSeveralOrientations) {
  const Scene scene = convexBoxesScene();
  Light light;
  light.type = LightType::Spot;
  light.position = {0.2f, 2.4f, 0.4f};
  light.direction = glm::normalize(glm::vec3(-0.1f, -1.0f, -0.3f));
  light.intensity = 10.0f;
  light.innerConeAngle = 0.8f;
  light.outerConeAngle = 1.0f;
  Camera cam;
  cam.eye = {0.3f, 1.8f, 1.9f};
  cam.target = {0.0f, 0.6f, -0.6f};
  cam.yfov = glm::radians(60.0f);
  cam.width = cam.height = 128;
  // The first sizes the sweep would take apart from the bundled ones (scripts/spike-sweep runs all).
  for (int size : sweepSizes({56, 88, 120})) {
    const PeakReport r = isolatedPeaks(scene, {light}, cam, size, 0.03f, 0.02f);
    std::printf("convex boxes, RSM %d: %d band pixels, %d isolated peaks%s%s\n", size, r.checked, r.peaks,
                r.peaks ? "; worst " : "", r.worst.c_str());
    EXPECT_GT(r.checked, 300);
    EXPECT_EQ(r.peaks, 0) << "RSM " << size << ": " << r.worst;
  }
}

}  // namespace
}  // namespace rsmref
