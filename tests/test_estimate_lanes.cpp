// Every accelerator of the RSM sampling pass (the eight-lane sampler of common/estimate/radial_lanes.h in its AVX2
// and SSE2 builds, the per-pixel one of radial_sampling_fast.h) against the plain definitions (Schedule::Plain:
// radial_sampling.h, rsm_gather.h): the same bits for every pixel and the same sample counts, over a grid of
// configurations (the three methods, both rsm weightings, the three micro-linear-buffer variants, slot counts up
// to the lane limit, path shapes, kernels, fp16, r_max, odd buffer sizes, a light straight down and one off every
// axis, pixels without a surface, behind the light, samples outside the RSM and on texels without a surface),
// beyond the lanes' limits (over 256 samples per path, over 32 slots), and on the bundled scenes in the thesis's
// configuration. Also the lane templates of the kernel and the slot mapping at eight lanes against their scalar
// definitions, and the vectorized blur against the blur's formula evaluated pixel by pixel.
// Eight-float GCC vectors are passed to always_inline templates only: no ABI is involved.
#pragma GCC diagnostic ignored "-Wpsabi"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <iomanip>
#include <random>
#include <sstream>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "common/contract/golden.h"
#include "common/core/error.h"
#include "common/core/vpl_kernel.h"
#include "common/core/vpl_kernel_lanes.h"
#include "common/estimate/blur_plain.h"
#include "common/estimate/estimator.h"
#include "common/estimate/light_estimate.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/micro_linear_buffer_lanes.h"
#include "common/estimate/post_process.h"
#include "common/estimate/radial_lanes.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

typedef float Lanes8 __attribute__((vector_size(32)));
typedef int32_t Lanes8i __attribute__((vector_size(32)));

uint32_t bitsOf(float v) {
  uint32_t b;
  std::memcpy(&b, &v, 4);
  return b;
}

// An RSM of random records (the sampler only reads them, so they need not come from a rasterization): positions
// in a slab below a perspective spot light, random normals, some facing away, about 10 % of texels empty. oblique:
// the light looks down at the slab off every axis (its eye space shares no axis with world space), else straight
// down the world's −y.
Rsm randomRsm(int size, uint32_t seed, bool oblique = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), pos(0.0f, 1.0f);
  Rsm r;
  r.view.type = LightType::Spot;
  r.view.width = r.view.height = size;
  r.view.lightFromWorld = oblique ? glm::lookAt(glm::vec3(0.9f, 2.8f, -0.7f), glm::vec3(0.1f, 0.0f, 0.2f),
                                                glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f)))
                                  : glm::lookAt(glm::vec3(0, 3, 0), glm::vec3(0), glm::vec3(0, 0, -1));
  r.view.clipFromLight = glm::perspective(glm::radians(90.0f), 1.0f, 0.1f, 20.0f);
  r.resize(size, size);
  const size_t n = r.texelCount();
  for (size_t i = 0; i < n; ++i) {
    r.pWorld[i] = glm::vec3(3.0f * u(rng), 0.5f * u(rng), 3.0f * u(rng));
    glm::vec3 nv(0.4f * u(rng), 1.0f, 0.4f * u(rng));
    if (pos(rng) < 0.1f) nv = -nv;
    r.nWorld[i] = glm::normalize(nv);
    r.depth[i] = 3.0f - r.pWorld[i].y;
    r.flux[i] = glm::vec3(pos(rng), pos(rng), pos(rng)) * 1e-3f;
    r.albedo[i] = glm::vec3(0.5f);
    r.area[i] = 1e-4f * (1.0f + pos(rng));
    r.valid[i] = pos(rng) < 0.9f ? 1 : 0;
  }
  return r;
}

// Shading points around the lit slab; some above the light (behind it: clip w ≤ 0), some without a surface.
GBuffer randomGBuffer(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), pos(0.0f, 1.0f);
  GBuffer g;
  g.resize(width, height);
  const size_t n = g.pixelCount();
  std::fill(g.albedo.begin(), g.albedo.end(), glm::vec3(0.5f));
  for (size_t i = 0; i < n; ++i) {
    g.pWorld[i] = glm::vec3(3.5f * u(rng), pos(rng) < 0.05f ? 4.0f : 0.6f * u(rng), 3.5f * u(rng));
    g.nWorld[i] = glm::normalize(glm::vec3(0.5f * u(rng), pos(rng) < 0.8f ? 1.0f : -1.0f, 0.5f * u(rng)));
    g.depth[i] = 2.0f + pos(rng);
    g.valid[i] = pos(rng) < 0.93f ? 1 : 0;
  }
  return g;
}

std::string exact(float v) {
  std::ostringstream s;
  s << std::setprecision(9) << v;
  return s.str();
}

// Every pixel's irradiance with and without visibility, bit for bit, and the counts.
void expectSameEstimate(const IndirectBuffer& lanes, const IndirectBuffer& pixels, const std::string& what) {
  EXPECT_EQ(lanes.width, pixels.width);
  EXPECT_EQ(lanes.height, pixels.height);
  int64_t differing = 0;
  std::string first;
  for (size_t i = 0; i < pixels.irradiance.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const bool same = bitsOf(lanes.irradiance[i][c]) == bitsOf(pixels.irradiance[i][c]) &&
                        bitsOf(lanes.irradianceNoVis[i][c]) == bitsOf(pixels.irradianceNoVis[i][c]);
      if (!same && differing++ == 0)
        first = "pixel " + std::to_string(i) + " channel " + std::to_string(c) + ": lanes " +
                exact(lanes.irradiance[i][c]) + ", per pixel " + exact(pixels.irradiance[i][c]);
    }
  EXPECT_EQ(differing, 0) << what << ": first difference " << first;
  EXPECT_EQ(lanes.valid, pixels.valid) << what;
  EXPECT_EQ(lanes.gbufferIndex, pixels.gbufferIndex) << what;
  const EstimatorStats &a = lanes.stats, &b = pixels.stats;
  EXPECT_EQ(a.pixels, b.pixels) << what;
  EXPECT_EQ(a.pixelsBehindLight, b.pixelsBehindLight) << what;
  EXPECT_EQ(a.samplesRetrieved, b.samplesRetrieved) << what;
  EXPECT_EQ(a.samplesOutside, b.samplesOutside) << what;
  EXPECT_EQ(a.samplesInvalid, b.samplesInvalid) << what;
  EXPECT_EQ(a.samplesBeyondRmax, b.samplesBeyondRmax) << what;
  EXPECT_EQ(a.samplesOccluded, b.samplesOccluded) << what;
}

// An estimate of E_ind only (withNoVis = false): no irradianceNoVis, and E_ind, the pixels and the counts of
// the full estimate bit for bit.
void expectSameVisibleEstimate(const IndirectBuffer& visibleOnly, const IndirectBuffer& full, const std::string& what) {
  EXPECT_TRUE(visibleOnly.irradianceNoVis.empty()) << what;
  IndirectBuffer withFullNoVis = visibleOnly;
  withFullNoVis.irradianceNoVis = full.irradianceNoVis;
  expectSameEstimate(withFullNoVis, full, what + " (E_ind only)");
}

// Every accelerated schedule (the eight lanes with AVX2 where available and their baseline build, the per-pixel
// accelerator) against the plain definitions (Schedule::Plain: radial_sampling.h, rsm_gather.h), with and without
// the irradiance without visibility. Returns the number of retrieved samples (to show the comparison is not
// vacuous).
uint64_t expectSchedulesAgree(const Estimator& est, const GBuffer& g, const std::string& what) {
  const IndirectBuffer plain = est.estimate(g, Estimator::Schedule::Plain);
  const std::pair<Estimator::Schedule, const char*> schedules[] = {
      {Estimator::Schedule::Lanes, " (lanes)"},
      {Estimator::Schedule::LanesBaseline, " (baseline lanes)"},
      {Estimator::Schedule::PerPixel, " (per pixel)"},
      {Estimator::Schedule::Plain, " (plain)"}};
  for (const auto& [schedule, name] : schedules) {
    if (schedule != Estimator::Schedule::Plain) expectSameEstimate(est.estimate(g, schedule), plain, what + name);
    expectSameVisibleEstimate(est.estimate(g, schedule, false), plain, what + name);
  }
  return plain.stats.samplesRetrieved;
}

}  // namespace

TEST(EstimateLanes, EqualsPixelByPixelOverAGridOfConfigurations) {
  const Rsm rsms[2] = {randomRsm(96, 1), randomRsm(96, 1, true)};
  const GBuffer g = randomGBuffer(75, 42, 2);  // 38 × 21 indirect pixels at 1/2: rows end mid-group
  struct Shape {
    int paths, samples;
  };
  // The lanes' chunks of 32 samples hold whole paths (10, 3, 11 per path: 3, 10, 2 of them) or parts of one (33, 37,
  // 256): a new micro linear buffer mid-chunk, and chunks that start or end mid-path.
  const Shape shapes[] = {{15, 10}, {1, 1}, {7, 37}, {2, 256}, {40, 3}, {5, 11}, {9, 33}};
  constexpr int kShapes = sizeof(shapes) / sizeof(shapes[0]);
  const int slotCounts[] = {1, 2, 5, 17, kMaxRadialLaneSlots};
  const MlbVariant variants[] = {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless};
  VplKernel kernels[4];
  kernels[1].discTerm = false;
  kernels[2].kind = KernelKind::Thesis;
  kernels[3].kind = KernelKind::Thesis;
  kernels[3].minDistance = 0.3f;
  const float rmaxes[] = {0.25f, 0.04f, 1.5f};
  int configurations = 0;
  uint64_t occluded = 0, behind = 0, outside = 0, invalid = 0, beyond = 0;
  for (int i = 0; i < 60; ++i) {
    EstimateOptions o;
    o.method = i % 4 == 0 ? EstimateMethod::Radial : i % 8 == 3 ? EstimateMethod::Rsm : EstimateMethod::Mlb;
    o.rsmSamples = (i / 8) % 3 == 0 ? 400 : (i / 8) % 3 == 1 ? 37 : 600;  // rsm: one group, a partial one, two
    o.weights = (i / 8) % 2 ? RsmWeights::Unbiased : RsmWeights::Paper;
    o.variant = variants[i % 3];
    o.slots = slotCounts[(i / 3) % 5];
    o.paths = shapes[i % kShapes].paths;
    o.samplesPerPath = shapes[i % kShapes].samples;
    o.kernel = kernels[(i / 2) % 4];
    o.rmax = rmaxes[(i / 7) % 3];
    o.fp16 = i % 6 == 5;
    o.seed = static_cast<uint32_t>(i * 7919);
    o.indirectScale = i % 10 == 9 ? 1.0f : 0.5f;
    const Estimator est(rsms[(i / 5) % 2], o);  // the light straight down, or off every axis
    const std::string what = "configuration " + std::to_string(i);
    EXPECT_GT(expectSchedulesAgree(est, g, what), 0u) << what;
    const IndirectBuffer b = est.estimate(g);
    occluded += b.stats.samplesOccluded;
    behind += b.stats.pixelsBehindLight;
    outside += b.stats.samplesOutside;
    invalid += b.stats.samplesInvalid;
    beyond += b.stats.samplesBeyondRmax;
    ++configurations;
  }
  EXPECT_EQ(configurations, 60);
  // Every masked-out case occurred somewhere in the grid.
  EXPECT_GT(occluded, 0u);
  EXPECT_GT(behind, 0u);
  EXPECT_GT(outside, 0u);
  EXPECT_GT(invalid, 0u);
  EXPECT_GT(beyond, 0u);
}

TEST(EstimateLanes, EqualsPixelByPixelOnTheBundledScenesInTheThesisConfiguration) {
  for (const std::string folder : {"cornell-box", "leak-wall"}) {
    const Scene scene = loadGltf(test::dataDir() + "/" + folder + "/" + folder + ".gltf");
    ResolvedSetup setup = resolveSetup(scene, SetupOverrides{});
    setup.camera.width = setup.camera.height = 128;
    RsmOptions ro;
    ro.size = 128;
    const Rsm rsm = renderRsm(scene, setup.onlyLight(), ro);
    const GBuffer g = renderGBuffer(scene, setup.camera, rsm, GBufferOptions{});
    for (MlbVariant v : {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless}) {
      EstimateOptions o;  // the thesis's 15 × 10 samples, 5 slots, indirect 1/2
      o.variant = v;
      const Estimator est(rsm, o);
      expectSchedulesAgree(est, g, folder + " variant " + std::to_string(static_cast<int>(v)));
    }
    for (EstimateMethod m : {EstimateMethod::Radial, EstimateMethod::Rsm}) {
      EstimateOptions o;
      o.method = m;
      expectSchedulesAgree(Estimator(rsm, o), g, folder + (m == EstimateMethod::Rsm ? " rsm" : " radial"));
    }
  }
}

// Configurations outside the lanes' limits (paths over 256 samples, more than 32 slots) go pixel by pixel:
// still the same bits.
TEST(EstimateLanes, ConfigurationsBeyondTheLaneLimitsFallBackToPixelByPixel) {
  const Rsm rsm = randomRsm(64, 3);
  const GBuffer g = randomGBuffer(30, 30, 4);
  EstimateOptions o;
  o.samplesPerPath = 300;
  o.paths = 2;
  EXPECT_FALSE(radialLanesSupported(Estimator(rsm, o).radialParams(), o.slots));
  expectSchedulesAgree(Estimator(rsm, o), g, "300 samples per path");
  o = EstimateOptions{};
  o.slots = kMaxRadialLaneSlots + 1;
  expectSchedulesAgree(Estimator(rsm, o), g, "33 slots");
}

TEST(CoreKernel, EightWideIsBitIdenticalToTheScalarKernel) {
  std::mt19937 rng(999);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f), a(0.0f, 0.05f);
  auto unit = [&] { return glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f)); };
  VplKernel kernels[4];
  kernels[1].discTerm = false;
  kernels[2].kind = KernelKind::Thesis;
  kernels[3].kind = KernelKind::Thesis;
  kernels[3].minDistance = 0.3f;
  int nonzero = 0;
  for (const VplKernel& k : kernels)
    for (int trial = 0; trial < 5000; ++trial) {
      Lanes8 sx, sy, sz, snx, sny, snz, px, py, pz, nx, ny, nz, area;
      for (int l = 0; l < 8; ++l) {  // a different shading point in every lane
        const glm::vec3 x(u(rng), u(rng), u(rng)), n = unit();
        glm::vec3 p(u(rng), u(rng), u(rng)), m = unit();
        if (l == 0 && trial % 5 == 0) p = x;   // coincident
        if (l == 1 && trial % 3 == 0) m = -n;  // facing away
        sx[l] = x.x;
        sy[l] = x.y;
        sz[l] = x.z;
        snx[l] = n.x;
        sny[l] = n.y;
        snz[l] = n.z;
        px[l] = p.x;
        py[l] = p.y;
        pz[l] = p.z;
        nx[l] = m.x;
        ny[l] = m.y;
        nz[l] = m.z;
        area[l] = trial % 7 == 0 ? 0.0f : a(rng);
      }
      const Lanes8 g8 = vplGeometryTermLanes<Lanes8>(k, sx, sy, sz, snx, sny, snz, px, py, pz, nx, ny, nz, area);
      for (int l = 0; l < 8; ++l) {
        const float g = vplGeometryTerm(k, {sx[l], sy[l], sz[l]}, {snx[l], sny[l], snz[l]}, {px[l], py[l], pz[l]},
                                        {nx[l], ny[l], nz[l]}, area[l]);
        ASSERT_EQ(bitsOf(g), bitsOf(g8[l])) << "lane " << l << ": " << g << " vs " << g8[l];
        nonzero += g != 0.0f;
      }
    }
  EXPECT_GT(nonzero, 4 * 5000 * 8 / 8);
}

namespace {
// Eight displacements (dx, dy, dz) uniform in [−3, 3]³, as the slot-map tests draw them.
void randomDisplacements(std::mt19937& rng, Lanes8& dx, Lanes8& dy, Lanes8& dz) {
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int l = 0; l < 8; ++l) {
    dx[l] = u(rng);
    dy[l] = u(rng);
    dz[l] = u(rng);
  }
}
}  // namespace

TEST(EstimateSlotMap, EightWideEqualsScalar) {
  std::mt19937 rng(4242);
  for (int M = 1; M <= kMaxRadialLaneSlots; ++M) {
    const MlbSlotMap map(M);
    for (int trial = 0; trial < 2000; ++trial) {
      Lanes8 dx, dy, dz;
      randomDisplacements(rng, dx, dy, dz);
      if (trial % 5 == 0) dz[0] = 0.0f;
      if (trial % 7 == 0) dx[1] = dy[1] = 0.0f;
      if (trial % 9 == 0) dx[2] = dy[2] = dz[2] = 0.0f;
      const Lanes8i idx = mlbSlotLanes<Lanes8>(map, dx, dy, dz);
      for (int l = 0; l < 8; ++l) ASSERT_EQ(idx[l], map.slot(dx[l], dy[l], dz[l])) << "M " << M << " lane " << l;
    }
  }
}

// The sampler's form of the slot mapping (boundaries padded by NaN to a multiple of four, four per step) against
// the scalar definition, for every lane slot count, with displacements on the boundaries themselves (dz² = h2·c_k
// up to rounding), zeros of both signs, infinities and NaN.
TEST(EstimateSlotMap, PaddedEightWideEqualsScalar) {
  std::mt19937 rng(977);
  const float specials[] = {0.0f, -0.0f, INFINITY, -INFINITY, NAN, 1e-30f, -1e30f};
  for (int M = 1; M <= kMaxRadialLaneSlots; ++M) {
    const MlbSlotMap map(M);
    const int n = M - 1, padded = paddedSlotBoundaries(n);
    ASSERT_EQ(padded % kSlotBoundaryStep, 0);
    ASSERT_GE(padded, n);
    ASSERT_GE(padded, kSlotBoundaryStep);  // M = 1 too: one step of NaN boundaries
    ASSERT_LT(padded, std::max(n, 1) + kSlotBoundaryStep);
    Lanes8 c[paddedSlotBoundaries(kMaxRadialLaneSlots - 1)];
    for (int k = 0; k < padded; ++k) {
      const float v = k < n ? map.signedSquaredTangents()[k] : std::nanf("");
      for (int l = 0; l < 8; ++l) c[k][l] = v;
    }
    int onBoundary = 0;
    for (int trial = 0; trial < 2000; ++trial) {
      Lanes8 dx, dy, dz;
      randomDisplacements(rng, dx, dy, dz);
      if (n > 0 && trial % 3 == 0) {  // dz on boundary k: dz·|dz| = h2·c_k, rounded, and its neighbours
        const float ck = map.signedSquaredTangents()[trial % n];
        const float h2 = dx[3] * dx[3] + dy[3] * dy[3];
        const float z = std::copysign(std::sqrt(std::fabs(h2 * ck)), ck);
        dz[3] = z;
        dz[4] = std::nextafter(z, INFINITY);
        dz[5] = std::nextafter(z, -INFINITY);
        dx[4] = dx[5] = dx[3];
        dy[4] = dy[5] = dy[3];
        ++onBoundary;
      }
      if (trial % 5 == 0) dz[0] = specials[trial % 7];
      if (trial % 7 == 0) dx[1] = dy[1] = specials[(trial / 7) % 7];
      if (trial % 11 == 0) dx[2] = dy[2] = dz[2] = 0.0f;
      if (trial % 13 == 0) dx[6] = specials[(trial / 13) % 7];
      const Lanes8i idx = mlbSlotLanesPadded<Lanes8>(c, padded, dx, dy, dz);
      for (int l = 0; l < 8; ++l) {
        ASSERT_EQ(idx[l], map.slot(dx[l], dy[l], dz[l]))
            << "M " << M << " lane " << l << " d " << exact(dx[l]) << " " << exact(dy[l]) << " " << exact(dz[l]);
      }
    }
    if (n > 0) {
      EXPECT_GT(onBoundary, 600) << M;
    }
  }
}

namespace {

// A G-buffer of random depths and normals with holes, and an indirect buffer of random signals with holes.
GBuffer randomGBuffer(int width, int height, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), pos(0.0f, 1.0f);
  GBuffer g;
  g.resize(width, height);
  const size_t n = g.pixelCount();
  std::fill(g.albedo.begin(), g.albedo.end(), glm::vec3(0.5f));
  for (size_t i = 0; i < n; ++i) {
    g.depth[i] = 2.0f + (pos(rng) < 0.2f ? 1.0f : 0.0f) + 0.05f * pos(rng);
    g.nWorld[i] = glm::normalize(glm::vec3(0.6f * u(rng), 1.0f, 0.6f * u(rng)));
    g.valid[i] = pos(rng) < 0.9f ? 1 : 0;
  }
  return g;
}
IndirectBuffer randomIndirectBuffer(int width, int height, std::mt19937& rng) {
  std::uniform_real_distribution<float> pos(0.0f, 1.0f);
  IndirectBuffer b = makeIndirectBuffer(width, height);
  for (size_t i = 0; i < b.valid.size(); ++i) {
    b.valid[i] = pos(rng) < 0.8f ? 1 : 0;
    b.irradiance[i] = glm::vec3(pos(rng), pos(rng) < 0.1f ? 0.0f : pos(rng), 10.0f * pos(rng));
    b.irradianceNoVis[i] = b.irradiance[i] + glm::vec3(pos(rng));
  }
  return b;
}

}  // namespace

// The blur's vectorized rows (eight pixels per step, AVX2 where available) and its 2-D form give every pixel the
// bits of the formula evaluated pixel by pixel, on a G-buffer with random depths, normals and holes, a width that
// is not a multiple of eight, one, two and three signals, and integral and non-integral normal exponents.
TEST(EstimatePostProcess, VectorizedBlurEqualsThePixelByPixelFormula) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<float> pos(0.0f, 1.0f);
  const GBuffer g = randomGBuffer(45, 23, rng);
  const size_t n = g.pixelCount();
  std::vector<glm::vec3> a(n), b(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = glm::vec3(pos(rng), pos(rng), pos(rng));
    b[i] = glm::vec3(pos(rng), 0.0f, 10.0f * pos(rng));
  }
  for (const BlurOptions& o :
       {BlurOptions{}, BlurOptions{true, 5, 0.02f, 2.5f, true}, BlurOptions{true, 31, 0.1f, 3.0f, true},
        BlurOptions{true, 9, 0.05f, 8.0f, false}, BlurOptions{true, 5, 0.05f, 1.5f, false}}) {
    // Two signals (six channels), one (three: the frame's case) and three (a group of six, then three).
    std::vector<glm::vec3> fa = a, fb = b, alone = a, ta = a, tb = b, tc = a;
    edgeAwareBlur(g, o, {&fa, &fb});
    edgeAwareBlur(g, o, {&alone});
    edgeAwareBlur(g, o, {&ta, &tb, &tc});
    const std::vector<glm::vec3> ra = edgeAwareBlurPlain(g, o, a), rb = edgeAwareBlurPlain(g, o, b);
    int differing = 0, smoothed = 0;
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        differing += bitsOf(fa[i][c]) != bitsOf(ra[i][c]);
        differing += bitsOf(fb[i][c]) != bitsOf(rb[i][c]);
        differing += bitsOf(alone[i][c]) != bitsOf(ra[i][c]);
        differing += bitsOf(ta[i][c]) != bitsOf(ra[i][c]) || bitsOf(tb[i][c]) != bitsOf(rb[i][c]) ||
                     bitsOf(tc[i][c]) != bitsOf(ra[i][c]);
        smoothed += g.valid[i] && fa[i][c] != a[i][c];
      }
    EXPECT_EQ(differing, 0) << "blur size " << o.size << ", exponent " << o.normalExponent
                            << (o.separable ? ", separable" : ", 2-D");
    EXPECT_GT(smoothed, static_cast<int>(n));  // the blur changed the image: the comparison is not vacuous
  }
}

// The upsampling's eight-pixel rows (AVX2 where available) give every G-buffer pixel the bits of the formula
// evaluated pixel by pixel: the thesis's 1/2 scale, scale 1, ratios that are not integral either way, widths that
// are not multiples of eight, holes in both buffers (a G-buffer pixel whose four taps have no surface gets 0).
TEST(EstimatePostProcess, VectorizedUpsamplingEqualsThePixelByPixelFormula) {
  std::mt19937 rng(91);
  const int sizes[][4] = {{32, 32, 64, 64}, {13, 7, 45, 23}, {45, 23, 45, 23}, {20, 9, 37, 31}, {50, 40, 17, 13}};
  for (const auto& s : sizes) {
    const IndirectBuffer ind = randomIndirectBuffer(s[0], s[1], rng);
    const GBuffer g = randomGBuffer(s[2], s[3], rng);
    for (const std::vector<glm::vec3>* signal : {&ind.irradiance, &ind.irradianceNoVis}) {
      const std::vector<glm::vec3> fast = upsampleIndirect(ind, *signal, g),
                                   plain = upsampleIndirectPlain(ind, *signal, g);
      ASSERT_EQ(fast.size(), plain.size());
      int differing = 0, blended = 0;
      for (size_t i = 0; i < fast.size(); ++i)
        for (int c = 0; c < 3; ++c) {
          differing += bitsOf(fast[i][c]) != bitsOf(plain[i][c]);
          blended += plain[i][c] != 0.0f;
        }
      EXPECT_EQ(differing, 0) << s[0] << "x" << s[1] << " -> " << s[2] << "x" << s[3];
      EXPECT_GT(blended, static_cast<int>(fast.size()));  // most pixels got a value: the comparison is not vacuous
    }
  }
}

// The frame's post-process (upsampling, the blur written straight from the upsampled buffer into its outputs) is the
// plain upsampling followed by the plain blur, bit for bit, with and without the no-visibility signal and with the
// blur off; indirectRaw keeps the unblurred values.
TEST(EstimatePostProcess, FrameIsThePlainUpsamplingThenThePlainBlur) {
  std::mt19937 rng(93);
  const IndirectBuffer ind = randomIndirectBuffer(23, 12, rng);
  const GBuffer g = randomGBuffer(45, 23, rng);
  const std::vector<glm::vec3> raw = upsampleIndirectPlain(ind, ind.irradiance, g);
  const std::vector<glm::vec3> rawNoVis = upsampleIndirectPlain(ind, ind.irradianceNoVis, g);
  BlurOptions off;
  off.enabled = false;
  for (const BlurOptions& o : {BlurOptions{}, off})
    for (bool withNoVis : {true, false}) {
      const EstimateFrame f = postProcess(ind, g, o, withNoVis);
      const std::vector<glm::vec3> blurred = o.enabled ? edgeAwareBlurPlain(g, o, raw) : raw;
      const std::vector<glm::vec3> blurredNoVis =
          withNoVis ? (o.enabled ? edgeAwareBlurPlain(g, o, rawNoVis) : rawNoVis) : blurred;
      ASSERT_EQ(f.indirectRaw.size(), raw.size());
      ASSERT_EQ(f.indirect.size(), raw.size());
      ASSERT_EQ(f.indirectNoVis.size(), raw.size());
      int differing = 0, smoothed = 0;
      for (size_t i = 0; i < raw.size(); ++i)
        for (int c = 0; c < 3; ++c) {
          differing += bitsOf(f.indirectRaw[i][c]) != bitsOf(raw[i][c]);
          differing += bitsOf(f.indirect[i][c]) != bitsOf(blurred[i][c]);
          differing += bitsOf(f.indirectNoVis[i][c]) != bitsOf(blurredNoVis[i][c]);
          smoothed += f.indirect[i][c] != raw[i][c];
        }
      EXPECT_EQ(differing, 0) << (o.enabled ? "blur" : "no blur") << (withNoVis ? ", with" : ", without")
                              << " the no-visibility signal";
      if (o.enabled) {
        EXPECT_GT(smoothed, static_cast<int>(raw.size()));
      }
    }
}

// An indirect buffer estimated without the no-visibility signal: post-processing E_ind alone gives the full
// buffer's frame bit for bit, and asking for the no-visibility signal it lacks is refused in one line.
TEST(EstimatePostProcess, VisibleOnlyEstimateGivesTheSameFrameAndRefusesTheNoVisSignal) {
  const Rsm rsm = randomRsm(64, 5);
  const GBuffer g = randomGBuffer(48, 40, 6);
  EstimateOptions o;  // mlb, the thesis's Improved buffer
  const Estimator est(rsm, o);
  const IndirectBuffer full = est.estimate(g), visibleOnly = est.estimate(g, Estimator::Schedule::Lanes, false);
  ASSERT_TRUE(visibleOnly.irradianceNoVis.empty());
  ASSERT_GT(full.stats.samplesOccluded, 0u);
  const EstimateFrame a = postProcess(full, g, BlurOptions{}, false),
                      b = postProcess(visibleOnly, g, BlurOptions{}, false);
  ASSERT_EQ(a.indirect.size(), b.indirect.size());
  int differing = 0;
  for (size_t i = 0; i < a.indirect.size(); ++i)
    for (int c = 0; c < 3; ++c) differing += bitsOf(a.indirect[i][c]) != bitsOf(b.indirect[i][c]);
  EXPECT_EQ(differing, 0);
  try {
    postProcess(visibleOnly, g, BlurOptions{}, true);
    ADD_FAILURE() << "the missing no-visibility signal was not refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("without visibility"), std::string::npos) << e.what();
  }
}

// The other readers of the no-visibility signal refuse a buffer estimated without it, instead of reading past its
// end: the sum of several lights' buffers and the golden's indirect_raw stage.
TEST(EstimatePostProcess, VisibleOnlyEstimateIsRefusedBySumsAndTheRawStage) {
  const Rsm rsm = randomRsm(64, 5);
  const GBuffer g = randomGBuffer(48, 40, 6);
  const Estimator est(rsm, EstimateOptions{});
  IndirectBuffer full = est.estimate(g);
  const IndirectBuffer visibleOnly = est.estimate(g, Estimator::Schedule::Lanes, false);
  const auto expectRefused = [](const std::function<void()>& f, const char* what) {
    try {
      f();
      ADD_FAILURE() << what << ": the missing no-visibility signal was not refused";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("without visibility"), std::string::npos) << e.what();
    }
  };
  expectRefused([&] { accumulateIndirect(full, visibleOnly, false); }, "accumulateIndirect");
  expectRefused([&] { indirectRawImage(visibleOnly); }, "indirectRawImage");
  IndirectBuffer sum = visibleOnly;
  accumulateIndirect(sum, visibleOnly, false);  // two E_ind-only buffers sum
  EXPECT_TRUE(sum.irradianceNoVis.empty());
  EXPECT_EQ(sum.irradiance[0], visibleOnly.irradiance[0] + visibleOnly.irradiance[0]);
}
