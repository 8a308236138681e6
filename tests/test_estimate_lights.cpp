// Several lights in the estimator library (common/estimate/light_estimate.h): one light's indirect buffer is the
// Estimator's own, bit for bit; a point light's is the sum of its six faces' Estimators and each face adds only
// what its own RSM holds (a face sampled alone against a room lit only there); the fp16 accumulation rounds each
// sum to half as an RGBA16F target does; radial and mlb refuse a cube.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/estimate/estimator.h"
#include "common/estimate/light_estimate.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

struct Rendered {
  Scene scene;
  std::vector<LightRsms> lights;
  GBuffer gbuffer;
};

Rendered render(const std::string& folder, int rsmSize, int gbufferSize) {
  Rendered r;
  r.scene = loadGltf(test::dataDir() + "/" + folder + "/" + folder + ".gltf");
  ResolvedSetup setup = resolveSetup(r.scene, SetupOverrides{});
  setup.camera.width = setup.camera.height = gbufferSize;
  RsmOptions ro;
  ro.size = rsmSize;
  r.lights = renderLightRsms(r.scene, setup.lights, ro);
  r.gbuffer = renderGBuffer(r.scene, setup.camera, r.lights[0], GBufferOptions{});
  return r;
}

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

double total(const std::vector<glm::vec3>& v) {
  double s = 0.0;
  for (const glm::vec3& e : v) s += double(e.x) + e.y + e.z;
  return s;
}

EstimateOptions rsmOptions() {
  EstimateOptions o;
  o.method = EstimateMethod::Rsm;
  o.rsmSamples = 64;
  o.rmax = 0.5f;
  return o;
}

}  // namespace

TEST(EstimateLights, OneSpotLightIsTheEstimatorsOwnBuffer) {
  const Rendered r = render("cornell-box", 32, 24);
  ASSERT_EQ(r.lights.size(), 1u);
  for (EstimateMethod m : {EstimateMethod::Rsm, EstimateMethod::Radial, EstimateMethod::Mlb}) {
    EstimateOptions o;
    o.method = m;
    const IndirectBuffer own = Estimator(r.lights[0].rsms[0], o).estimate(r.gbuffer);
    const IndirectBuffer viaLight = estimateLight(r.lights[0], r.gbuffer, o);
    const IndirectBuffer summed = sumIndirect({viaLight}, o.fp16);
    EXPECT_TRUE(sameBits(own.irradiance, viaLight.irradiance));
    EXPECT_TRUE(sameBits(own.irradianceNoVis, summed.irradianceNoVis));
    EXPECT_EQ(own.stats.samplesRetrieved, summed.stats.samplesRetrieved);
    EXPECT_GT(total(own.irradiance), 0.0);
  }
}

// The point light 'bulb' of several-lights: its buffer is Σ over the six faces, in face order, of each face's
// Estimator; every face's samples come from that face's RSM only, so the stats add up too.
TEST(EstimateLights, PointLightIsTheSumOfItsSixFaces) {
  const Rendered r = render("several-lights", 32, 24);
  ASSERT_EQ(r.lights.size(), 3u);
  const LightRsms& bulb = r.lights[2];
  ASSERT_EQ(bulb.rsms.size(), 6u);
  const EstimateOptions o = rsmOptions();
  LightEstimateTimes times;
  const IndirectBuffer sum = estimateLight(bulb, r.gbuffer, o, &times);
  EXPECT_GT(times.secondsPrepare, 0.0);
  EXPECT_GT(times.secondsSampling, 0.0);
  std::vector<glm::vec3> expected(sum.irradiance.size(), glm::vec3(0.0f));
  uint64_t retrieved = 0, behind = 0;
  int facesContributing = 0;
  for (const Rsm& face : bulb.rsms) {
    const IndirectBuffer f = Estimator(face, o).estimate(r.gbuffer);
    for (size_t i = 0; i < expected.size(); ++i) expected[i] += f.irradiance[i];
    retrieved += f.stats.samplesRetrieved;
    behind += f.stats.pixelsBehindLight;
    facesContributing += total(f.irradiance) > 0.0;
  }
  EXPECT_TRUE(sameBits(sum.irradiance, expected));
  EXPECT_EQ(sum.stats.samplesRetrieved, retrieved);
  EXPECT_EQ(sum.stats.pixelsBehindLight, behind);
  // Each shading point is behind at least one face's plane (clip w ≤ 0): the face opposite its major axis.
  EXPECT_GE(behind, sum.stats.pixels);
  EXPECT_EQ(sum.stats.pixels, Estimator(bulb.rsms[0], o).estimate(r.gbuffer).stats.pixels) << "pixels, not pairs";
  EXPECT_GE(facesContributing, 2) << "a camera inside the room sees points lit through several faces";
}

// accumulateIndirect with fp16: every sum is rounded to half again (the RGBA16F target after each additive
// blend), so 1 + 2^-11 + 2^-11 stays 1 (each add is a tie to even) where a float sum would not.
TEST(EstimateLights, Fp16AccumulationRoundsEverySum) {
  IndirectBuffer a = makeIndirectBuffer(1, 1), b = makeIndirectBuffer(1, 1);
  a.irradiance[0] = glm::vec3(1.0f);
  b.irradiance[0] = glm::vec3(std::ldexp(1.0f, -11));
  b.irradianceNoVis[0] = glm::vec3(0.25f);
  a.stats.samplesRetrieved = 3;
  b.stats.samplesRetrieved = 4;
  IndirectBuffer half = sumIndirect({a, b, b}, true), full = sumIndirect({a, b, b}, false);
  EXPECT_EQ(half.irradiance[0].x, 1.0f);
  EXPECT_EQ(full.irradiance[0].x, 1.0f + std::ldexp(1.0f, -10));
  EXPECT_EQ(half.irradianceNoVis[0].y, 0.5f);
  EXPECT_EQ(half.stats.samplesRetrieved, 11u);
  EXPECT_EQ(half.stats.pixels, 0u);
  IndirectBuffer other = makeIndirectBuffer(2, 1);
  EXPECT_THROW(accumulateIndirect(half, other, true), Error);
}

TEST(EstimateLights, RadialAndMlbRefuseACubeNamingTheLight) {
  const Rendered r = render("several-lights", 16, 8);
  for (EstimateMethod m : {EstimateMethod::Radial, EstimateMethod::Mlb}) {
    EstimateOptions o;
    o.method = m;
    EXPECT_NE(lightEstimateProblem(r.lights[2], m).find("'bulb'"), std::string::npos);
    EXPECT_EQ(lightEstimateProblem(r.lights[0], m), "");
    const std::string message = test::errorOf([&] { estimateLight(r.lights[2], r.gbuffer, o); });
    EXPECT_NE(message.find("no cube version"), std::string::npos) << message;
  }
  EXPECT_EQ(lightEstimateProblem(r.lights[2], EstimateMethod::Rsm), "");
}
