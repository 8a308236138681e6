// Estimator library tests on procedurally built RSM / G-buffer data (no scene loading): the hash recipe, the
// slot mapping, Algorithms 2/3/6, Alg. 3 ≡ Alg. 5+6 bit for bit, mlb = radial when slots never collide, the
// convergence of radial and rsm --weights unbiased to an independent all-texel sum, determinism across thread
// counts, and the post-processing's invariants.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

#include <emmintrin.h>
#include <xmmintrin.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <glm/gtc/constants.hpp>

#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/core/vpl_kernel_lanes.h"
#include "common/estimate/estimator.h"
#include "common/estimate/hash.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/micro_linear_buffer_lanes.h"
#include "common/estimate/post_process.h"

using namespace rsmref;

namespace {

// ---- Independent hash implementation (64-bit arithmetic, masks, rotations spelled differently). ----
uint64_t pcgRef(uint64_t v) {
  const uint64_t M = 0xFFFFFFFFull;
  const uint64_t state = (v * 747796405ull + 2891336453ull) & M;
  const uint64_t shift = (state >> 28) + 4;  // 4..19
  const uint64_t word = (((state >> shift) ^ state) * 277803737ull) & M;
  return ((word >> 22) ^ word) & M;
}
uint64_t hash4Ref(uint64_t x, uint64_t y, uint64_t seed, uint64_t i) {
  const uint64_t M = 0xFFFFFFFFull;
  uint64_t h = pcgRef(x);
  h = pcgRef((y + h) & M);
  h = pcgRef((seed + h) & M);
  return pcgRef((i + h) & M);
}

// ---- A procedural scene: a heightfield y = height(x, z) lit by a directional light looking straight down. ----
struct Heightfield {
  std::function<float(float, float)> height;
  std::function<glm::vec3(float, float)> normal;
};

Heightfield bowl(float c) {
  return {[c](float x, float z) { return c * (x * x + z * z); },
          [c](float x, float z) { return glm::normalize(glm::vec3(-2.0f * c * x, 1.0f, -2.0f * c * z)); }};
}

// A V-shaped valley y = slope·|x| whose two sides light each other, with a ridge of height ridgeHeight at
// |x| ≤ halfWidth that blocks the low parts of each side from the other.
Heightfield valleyWithRidge(float slope, float halfWidth, float ridgeHeight) {
  return {[=](float x, float) { return std::fabs(x) <= halfWidth ? ridgeHeight : slope * std::fabs(x); },
          [=](float x, float) {
            if (std::fabs(x) <= halfWidth) return glm::vec3(0.0f, 1.0f, 0.0f);
            return glm::normalize(glm::vec3(x < 0 ? slope : -slope, 1.0f, 0.0f));
          }};
}

// A floor (y = 0) with a wall (y up to wallHeight) at x in [wx0, wx1]: the wall occludes one side from the other.
Heightfield floorWithWall(float wx0, float wx1, float wallHeight) {
  return {[=](float x, float) { return (x >= wx0 && x <= wx1) ? wallHeight : 0.0f; },
          [](float, float) { return glm::vec3(0.0f, 1.0f, 0.0f); }};
}

constexpr float kHalfExtent = 2.0f;  // the light's ortho box is [−2, 2]² (metres)
constexpr float kLightHeight = 10.0f;

Rsm makeRsm(const Heightfield& hf, int size) {
  Rsm r;
  r.view.type = LightType::Directional;
  r.view.width = r.view.height = size;
  r.view.lightFromWorld = glm::lookAt(glm::vec3(0, kLightHeight, 0), glm::vec3(0, 0, 0), glm::vec3(0, 0, -1));
  r.view.clipFromLight = glm::ortho(-kHalfExtent, kHalfExtent, -kHalfExtent, kHalfExtent, 0.1f, 40.0f);
  r.view.orthoHalfExtent = kHalfExtent;
  r.resize(size, size);
  std::fill(r.valid.begin(), r.valid.end(), uint8_t(1));
  const float texelSide = 2.0f * kHalfExtent / size;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const size_t i = r.index(x, y);
      const float lx = ((2.0f * x + 1.0f) / size - 1.0f) * kHalfExtent;  // light x = world x
      const float ly = (1.0f - (2.0f * y + 1.0f) / size) * kHalfExtent;  // light y = world −z
      const float wx = lx, wz = -ly;
      const float h = hf.height(wx, wz);
      const glm::vec3 n3 = hf.normal(wx, wz);
      r.pWorld[i] = glm::vec3(wx, h, wz);
      r.depth[i] = kLightHeight - h;
      r.nWorld[i] = n3;
      r.albedo[i] = glm::vec3(0.8f, 0.5f, 0.3f);
      r.area[i] = texelSide * texelSide / n3.y;
      // Irradiance 1 W/m² on a surface facing the light: the texel's incident flux is E · texel area (ortho).
      r.flux[i] = r.albedo[i] * (texelSide * texelSide);
    }
  return r;
}

// Shading points on the same surface, lifted 1 mm along the normal, on a size × size grid covering the box.
GBuffer makeGBuffer(const Heightfield& hf, int size, float inset = 0.9f) {
  GBuffer g;
  g.resize(size, size);
  std::fill(g.albedo.begin(), g.albedo.end(), glm::vec3(0.5f));
  std::fill(g.valid.begin(), g.valid.end(), 1);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const size_t i = g.index(x, y);
      const float wx = ((2.0f * x + 1.0f) / size - 1.0f) * kHalfExtent * inset;
      const float wz = ((2.0f * y + 1.0f) / size - 1.0f) * kHalfExtent * inset;
      const glm::vec3 nrm = hf.normal(wx, wz);
      g.pWorld[i] = glm::vec3(wx, hf.height(wx, wz), wz) + 1e-3f * nrm;
      g.nWorld[i] = nrm;
      g.depth[i] = 5.0f + 0.1f * wz;
    }
  return g;
}

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

EstimateOptions fullRes(EstimateMethod m) {
  EstimateOptions o;
  o.method = m;
  o.indirectScale = 1.0f;
  return o;
}

// Independent all-texel sum within r_max: every valid texel whose centre lies within R texels of the shading
// point's projection, through the one kernel.
glm::vec3 allTexelSum(const Rsm& rsm, const glm::vec3& p, const glm::vec3& n, float R, const VplKernel& k) {
  const glm::vec4 c = rsm.view.clipFromLight * rsm.view.lightFromWorld * glm::vec4(p, 1.0f);
  const double s = (c.x / c.w + 1.0) * 0.5 * rsm.width, t = (1.0 - c.y / c.w) * 0.5 * rsm.height;
  glm::dvec3 sum(0.0);
  for (int y = 0; y < rsm.height; ++y)
    for (int x = 0; x < rsm.width; ++x) {
      const double dx = x + 0.5 - s, dy = y + 0.5 - t;
      if (dx * dx + dy * dy > double(R) * R) continue;
      const size_t i = rsm.index(x, y);
      if (!rsm.valid[i]) continue;
      const double g = vplGeometryTerm(k, p, n, rsm.pWorld[i], rsm.nWorld[i], rsm.area[i]);
      sum += g * glm::dvec3(rsm.flux[i]);
    }
  return glm::vec3(sum);
}

// The estimators evaluate the kernel four pixel lights at a time (vplGeometryTerm4); lane by lane it must give the
// scalar definition's bits, for every kernel variant and for the degenerate cases (coincident points, back
// faces, grazing pairs, zero areas).
TEST(CoreKernel, FourWideIsBitIdenticalToTheScalarKernel) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f), a(0.0f, 0.05f);
  auto unit = [&] {
    glm::vec3 v(u(rng), u(rng), u(rng));
    return glm::length(v) > 0.0f ? glm::normalize(v) : glm::vec3(0, 1, 0);
  };
  VplKernel kernels[5];
  kernels[1].discTerm = false;
  kernels[2].kind = KernelKind::Thesis;
  kernels[3].kind = KernelKind::Thesis;
  kernels[3].minDistance = 0.3f;
  kernels[4].kind = KernelKind::Thesis;
  kernels[4].minDistance = 1e-20f;
  int compared = 0, nonzero = 0;
  for (const VplKernel& k : kernels)
    for (int trial = 0; trial < 20000; ++trial) {
      const glm::vec3 x(u(rng), u(rng), u(rng)), n = unit();
      float px[4], py[4], pz[4], nx[4], ny[4], nz[4], area[4];
      for (int l = 0; l < 4; ++l) {
        glm::vec3 p(u(rng), u(rng), u(rng)), m = unit();
        if (trial % 17 == 0 && l == 0) p = x;                                // coincident: d2 = 0
        if (trial % 13 == 0 && l == 1) m = -n;                               // facing away
        if (trial % 11 == 0 && l == 2) p = x + 1e-20f * glm::vec3(1, 0, 0);  // d2 underflows
        px[l] = p.x;
        py[l] = p.y;
        pz[l] = p.z;
        nx[l] = m.x;
        ny[l] = m.y;
        nz[l] = m.z;
        area[l] = (trial % 7 == 0) ? 0.0f : a(rng);
      }
      float g4[4];
      _mm_storeu_ps(g4, vplGeometryTerm4(k, x, n, _mm_loadu_ps(px), _mm_loadu_ps(py), _mm_loadu_ps(pz),
                                         _mm_loadu_ps(nx), _mm_loadu_ps(ny), _mm_loadu_ps(nz), _mm_loadu_ps(area)));
      for (int l = 0; l < 4; ++l) {
        const float g = vplGeometryTerm(k, x, n, {px[l], py[l], pz[l]}, {nx[l], ny[l], nz[l]}, area[l]);
        uint32_t bs, bv;
        std::memcpy(&bs, &g, 4);
        std::memcpy(&bv, &g4[l], 4);
        ASSERT_EQ(bs, bv) << "kernel " << static_cast<int>(k.kind) << " lane " << l << ": " << g << " vs " << g4[l];
        ++compared;
        nonzero += g != 0.0f;
      }
    }
  EXPECT_EQ(compared, 5 * 20000 * 4);
  EXPECT_GT(nonzero, compared / 8);  // the comparison covered contributing pairs, not just rejected ones
}

TEST(EstimateSlotMap, FourWideEqualsScalar) {
  std::mt19937 rng(777);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int M = 1; M <= kMaxFourWideSlots; ++M) {
    const MlbSlotMap map(M);
    for (int trial = 0; trial < 5000; ++trial) {
      float dx[4], dy[4], dz[4];
      for (int l = 0; l < 4; ++l) {
        dx[l] = u(rng);
        dy[l] = u(rng);
        dz[l] = u(rng);
      }
      if (trial % 5 == 0) dz[0] = 0.0f;                  // on the horizon
      if (trial % 7 == 0) dx[1] = dy[1] = 0.0f;          // straight up or down
      if (trial % 9 == 0) dx[2] = dy[2] = dz[2] = 0.0f;  // the shading point itself
      int idx[4];
      _mm_storeu_si128(reinterpret_cast<__m128i*>(idx),
                       mlbSlot4(map, _mm_loadu_ps(dx), _mm_loadu_ps(dy), _mm_loadu_ps(dz)));
      for (int l = 0; l < 4; ++l) ASSERT_EQ(idx[l], map.slot(dx[l], dy[l], dz[l])) << "M " << M << " lane " << l;
    }
  }
}

}  // namespace

TEST(EstimateHash, MatchesIndependentImplementation) {
  std::mt19937 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const uint32_t x = rng(), y = rng(), s = rng(), k = rng();
    ASSERT_EQ(uint64_t(pcgHash(x)), pcgRef(x));
    ASSERT_EQ(uint64_t(hash4(x, y, s, k)), hash4Ref(x, y, s, k));
  }
  // Small inputs as a port would use them (pixel, seed 0, sample index).
  for (uint32_t x = 0; x < 4; ++x)
    for (uint32_t k = 0; k < 4; ++k) EXPECT_EQ(uint64_t(hash4(x, 3, 0, k)), hash4Ref(x, 3, 0, k));
  // The float recipe: top 24 bits times 2^-24, exact, in [0, 1).
  for (uint32_t h : {0u, 1u, 255u, 256u, 0x80000000u, 0xFFFFFFFFu, 0x12345678u}) {
    const double expected = std::ldexp(double(h >> 8), -24);
    EXPECT_EQ(double(unitFloat(h)), expected) << h;
    EXPECT_LT(unitFloat(h), 1.0f);
  }
  EXPECT_EQ(unitFloat(0xFFFFFFFFu), 1.0f - std::ldexp(1.0f, -24));
}

TEST(EstimateSlotMap, BoundaryAnglesAndAtan2Agreement) {
  for (int M : {1, 2, 3, 4, 5, 8, 17, 64, 1 << 20}) {
    const MlbSlotMap map(M);
    EXPECT_EQ(map.slot(0.0f, 0.0f, -1.0f), 0) << M;      // φ = −π/2
    EXPECT_EQ(map.slot(0.3f, -0.4f, 0.0f), M / 2) << M;  // φ = 0 → floor(M/2)
    EXPECT_EQ(map.slot(0.0f, 0.0f, 1.0f), M - 1) << M;   // φ = +π/2
    EXPECT_EQ(map.slot(1e-20f, 0.0f, -1.0f), 0) << M;
    std::mt19937 rng(M);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    int checked = 0;
    for (int i = 0; i < 20000; ++i) {
      const float dx = u(rng), dy = u(rng), dz = u(rng) * (i % 3 == 0 ? 20.0f : 1.0f);
      const double phi = std::atan2(double(dz), std::sqrt(double(dx) * dx + double(dy) * dy));
      const double f = (phi + glm::pi<double>() / 2) / glm::pi<double>() * M;
      if (std::fabs(f - std::round(f)) < 1e-4 + 1e-6 * M / glm::pi<double>())
        continue;  // within float rounding of a boundary
      const int expected = std::min(M - 1, int(std::floor(f)));
      ASSERT_EQ(map.slot(dx, dy, dz), expected) << "M=" << M << " Δ=" << dx << "," << dy << "," << dz;
      ++checked;
    }
    EXPECT_GT(checked, 5000) << M;
  }
}

TEST(EstimateMlb, AlgorithmsOnAHandTrace) {
  const int slots[] = {2, 2, 3, 2, 4, 4, 3, 0};
  const float basic[] = {1, 0, 1, 0, 1, 0, 0, 1};     // Algorithm 2
  const float improved[] = {1, 1, 1, 0, 1, 1, 0, 1};  // Algorithm 3: 2,2 and 4,4 propagate
  for (MlbVariant v : {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless}) {
    MicroLinearBuffer b(5, v);
    for (int pass = 0; pass < 2; ++pass) {  // the reset between paths restores every slot
      b.beginPath();
      for (int i = 0; i < 8; ++i) {
        const float expected = v == MlbVariant::Basic ? basic[i] : improved[i];
        EXPECT_EQ(b.visibility(slots[i]), expected) << int(v) << " sample " << i;
      }
    }
  }
  // Large M uses the touched-slot reset: same behaviour.
  MicroLinearBuffer big(1 << 20, MlbVariant::Branchless);
  big.beginPath();
  EXPECT_EQ(big.visibility(12345), 1.0f);
  EXPECT_EQ(big.visibility(7), 1.0f);
  EXPECT_EQ(big.visibility(12345), 0.0f);
  big.beginPath();
  EXPECT_EQ(big.visibility(12345), 1.0f);
}

TEST(EstimateMlb, ImprovedAndBranchlessAreBitIdentical) {
  const Rsm rsm = makeRsm(valleyWithRidge(0.5f, 0.1f, 0.8f), 128);
  const GBuffer g = makeGBuffer(valleyWithRidge(0.5f, 0.1f, 0.8f), 64);
  for (int M : {3, 5, 8}) {
    EstimateOptions o = fullRes(EstimateMethod::Mlb);
    o.slots = M;
    o.variant = MlbVariant::Improved;
    const IndirectBuffer a = Estimator(rsm, o).estimate(g);
    o.variant = MlbVariant::Branchless;
    const IndirectBuffer b = Estimator(rsm, o).estimate(g);
    EXPECT_TRUE(sameBits(a.irradiance, b.irradiance)) << "M=" << M;
    EXPECT_TRUE(sameBits(a.irradianceNoVis, b.irradianceNoVis));
    EXPECT_GT(a.stats.samplesOccluded, 0u);  // the comparison is not vacuous
    EXPECT_EQ(a.stats.samplesOccluded, b.stats.samplesOccluded);
    // And through the post-processing (whole images).
    const EstimateFrame fa = postProcess(a, g, BlurOptions{}), fb = postProcess(b, g, BlurOptions{});
    EXPECT_TRUE(sameBits(fa.indirect, fb.indirect));
  }
}

TEST(EstimateMlb, NoVisibilityHalfEqualsRadial) {
  const Rsm rsm = makeRsm(valleyWithRidge(0.5f, 0.1f, 0.8f), 128);
  const GBuffer g = makeGBuffer(valleyWithRidge(0.5f, 0.1f, 0.8f), 48);
  const IndirectBuffer radial = Estimator(rsm, fullRes(EstimateMethod::Radial)).estimate(g);
  const IndirectBuffer mlb = Estimator(rsm, fullRes(EstimateMethod::Mlb)).estimate(g);
  EXPECT_TRUE(sameBits(radial.irradiance, mlb.irradianceNoVis));
  EXPECT_TRUE(sameBits(radial.irradiance, radial.irradianceNoVis));
}

// With M huge, slots only repeat when two pixel lights have (nearly) the same elevation angle. Where no slot
// repeats non-consecutively along any path (checked from the sampler's own trace, pixel by pixel), Algorithm 3
// must see every sample visible and reproduce radial bit for bit; Algorithm 2 additionally needs no repeat at
// all. The bowl makes elevation angles grow along most paths, so most pixels qualify (asserted: not vacuous).
TEST(EstimateMlb, EqualsRadialWhenSlotsNeverCollide) {
  const Heightfield hf = bowl(0.6f);
  const Rsm rsm = makeRsm(hf, 128);
  const GBuffer g = makeGBuffer(hf, 32);
  const IndirectBuffer radial = Estimator(rsm, fullRes(EstimateMethod::Radial)).estimate(g);
  for (MlbVariant v : {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless}) {
    EstimateOptions o = fullRes(EstimateMethod::Mlb);
    o.slots = 1 << 20;
    o.variant = v;
    const Estimator est(rsm, o);
    const IndirectBuffer mlb = est.estimate(g);
    int qualified = 0;
    MicroLinearBuffer scratch(o.slots, v);
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        const size_t i = g.index(x, y);
        std::vector<SampleRecord> trace;
        Estimator::Result r;
        EstimatorStats st;
        est.estimatePixel(x, y, g.pWorld[i], g.nWorld[i], r, st, &scratch, &trace);
        bool collision = false;
        for (size_t a = 0; a < trace.size() && !collision; ++a)
          for (size_t b = a + 1; b < trace.size() && trace[b].path == trace[a].path; ++b) {
            if (trace[b].slot != trace[a].slot) continue;
            const bool consecutive = (b == a + 1);
            if (v == MlbVariant::Basic || !consecutive) collision = true;
          }
        if (collision) continue;
        ++qualified;
        ASSERT_EQ(std::memcmp(&mlb.irradiance[i], &radial.irradiance[i], sizeof(glm::vec3)), 0)
            << "variant " << int(v) << " pixel " << x << "," << y;
      }
    std::printf("variant %d: %d of %zu pixels without slot collisions\n", int(v), qualified, g.pixelCount());
    // Algorithm 2 differs from radial even then: the nearest samples of a path often retrieve the same texel
    // (r_0, r_1 < 1 texel), hence the same slot, and Algorithm 2 occludes the second. Only 3 and 6 are checked
    // for coverage.
    if (v != MlbVariant::Basic) {
      EXPECT_GT(qualified, int(g.pixelCount()) * 9 / 10);
    }
  }
}

TEST(EstimateMlb, OccluderRemovesLightBehindTheWall) {
  // The ridge hides the low part of each valley side from the other side.
  const Heightfield hf = valleyWithRidge(0.5f, 0.1f, 0.8f);
  const Rsm rsm = makeRsm(hf, 128);
  const GBuffer g = makeGBuffer(hf, 48);
  const IndirectBuffer radial = Estimator(rsm, fullRes(EstimateMethod::Radial)).estimate(g);
  const IndirectBuffer mlb = Estimator(rsm, fullRes(EstimateMethod::Mlb)).estimate(g);
  double er = 0, em = 0;
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    er += radial.irradiance[i].x;
    em += mlb.irradiance[i].x;
  }
  std::printf("floor+wall: radial %.6g, mlb %.6g (ratio %.3f)\n", er, em, em / er);
  EXPECT_LT(em, 0.95 * er);
  EXPECT_GT(em, 0.0);
}

TEST(EstimateConvergence, RadialAndUnbiasedRsmConvergeToAllTexelSum) {
  const Heightfield hf = bowl(0.3f);
  const Rsm rsm = makeRsm(hf, 96);
  const GBuffer g = makeGBuffer(hf, 12, 0.7f);
  VplKernel kernel;  // physical
  EstimateOptions base = fullRes(EstimateMethod::Radial);
  base.rmax = 0.3f;
  const float R = base.rmax * rsm.width;
  std::vector<glm::vec3> truth(g.pixelCount());
  for (size_t i = 0; i < g.pixelCount(); ++i) truth[i] = allTexelSum(rsm, g.pWorld[i], g.nWorld[i], R, kernel);
  auto relError = [&](const IndirectBuffer& b) {
    double num = 0, den = 0;
    for (size_t i = 0; i < g.pixelCount(); ++i) {
      num += std::fabs(double(b.irradiance[i].x) - truth[i].x);
      den += truth[i].x;
    }
    return num / den;
  };
  // radial: P × S grows 4× per step; also average several seeds to show unbiasedness (not just consistency).
  std::vector<double> radialErr;
  for (int step = 0; step < 4; ++step) {
    EstimateOptions o = base;
    o.paths = 15 << step;
    o.samplesPerPath = 10 << step;
    radialErr.push_back(relError(Estimator(rsm, o).estimate(g)));
    std::printf("radial %d×%d: mean |rel error| %.4f\n", o.paths, o.samplesPerPath, radialErr.back());
  }
  for (size_t s = 1; s < radialErr.size(); ++s) EXPECT_LT(radialErr[s], radialErr[s - 1]);
  EXPECT_LT(radialErr.back(), 0.01);
  {
    std::vector<glm::dvec3> mean(g.pixelCount(), glm::dvec3(0.0));
    const int seeds = 64;
    for (int sd = 0; sd < seeds; ++sd) {
      EstimateOptions o = base;
      o.seed = 1000 + sd;
      const IndirectBuffer b = Estimator(rsm, o).estimate(g);
      for (size_t i = 0; i < g.pixelCount(); ++i) mean[i] += glm::dvec3(b.irradiance[i]) / double(seeds);
    }
    double num = 0, den = 0;
    for (size_t i = 0; i < g.pixelCount(); ++i) {
      num += mean[i].x - truth[i].x;
      den += truth[i].x;
    }
    std::printf("radial 15×10, mean of %d seeds: relative bias %.5f\n", seeds, num / den);
    EXPECT_LT(std::fabs(num / den), 0.01);
  }
  std::vector<double> rsmErr;
  double paperErr = 0;
  for (int step = 0; step < 4; ++step) {
    EstimateOptions o = base;
    o.method = EstimateMethod::Rsm;
    o.weights = RsmWeights::Unbiased;
    o.rsmSamples = 100 << (2 * step);
    rsmErr.push_back(relError(Estimator(rsm, o).estimate(g)));
    o.weights = RsmWeights::Paper;
    paperErr = relError(Estimator(rsm, o).estimate(g));
    std::printf("rsm N=%d: unbiased %.4f, paper %.4f\n", o.rsmSamples, rsmErr.back(), paperErr);
  }
  for (size_t s = 1; s < rsmErr.size(); ++s) EXPECT_LT(rsmErr[s], rsmErr[s - 1]);
  EXPECT_LT(rsmErr.back(), 0.01);
  EXPECT_GT(paperErr, 3 * rsmErr.back());  // the paper's ξ1² weighting is biased for this sum
}

TEST(EstimateDeterminism, SameBitsForAnyThreadCount) {
  const Heightfield hf = valleyWithRidge(0.5f, 0.1f, 0.8f);
  const Rsm rsm = makeRsm(hf, 128);
  const GBuffer g = makeGBuffer(hf, 96);
  for (EstimateMethod m : {EstimateMethod::Rsm, EstimateMethod::Radial, EstimateMethod::Mlb}) {
    EstimateOptions o;
    o.method = m;
    std::vector<glm::vec3> one, two;
    {
      ThreadLimit t(1);
      const IndirectBuffer b = Estimator(rsm, o).estimate(g);
      one = postProcess(b, g, BlurOptions{}).indirect;
    }
    {
      ThreadLimit t(2);
      const IndirectBuffer b = Estimator(rsm, o).estimate(g);
      two = postProcess(b, g, BlurOptions{}).indirect;
    }
    EXPECT_TRUE(sameBits(one, two)) << int(m);
  }
}

// The prepared RSM's records sit in huge-page-aligned memory (common/core/huge_pages.h) from one huge page on,
// hold the RSM's values, and keep them through a copy; small buffers keep their type's alignment.
TEST(EstimatePreparedRsm, LargeRecordBuffersAreHugePageAlignedAndHoldTheRsm) {
  const Heightfield hf = valleyWithRidge(0.5f, 0.1f, 0.8f);
  const Rsm rsm = makeRsm(hf, 256);  // 256² records of 64 bytes: 4 MiB
  const PreparedRsm p = prepareRsm(rsm, false);
  ASSERT_EQ(p.texels.size(), rsm.texelCount());
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p.texels.data()) % kHugePageBytes, 0u);
  const PreparedRsm copy = p;
  EXPECT_EQ(reinterpret_cast<uintptr_t>(copy.texels.data()) % kHugePageBytes, 0u);
  for (size_t i = 0; i < rsm.texelCount(); i += 997) {
    EXPECT_EQ(p.texels[i].px, rsm.pWorld[i].x) << i;
    EXPECT_EQ(copy.texels[i].nz, rsm.nWorld[i].z) << i;
    EXPECT_EQ(copy.texels[i].fg, rsm.flux[i].y) << i;
    EXPECT_EQ(copy.texels[i].valid, rsm.valid[i] ? 1.0f : 0.0f) << i;
  }
  const PreparedRsm small = prepareRsm(makeRsm(hf, 8), false);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(small.texels.data()) % alignof(PackedTexel), 0u);
  EXPECT_EQ(small.texels[9].py, makeRsm(hf, 8).pWorld[9].y);
}

TEST(EstimatePostProcess, UpsampleKeepsShadedPixelsAndBlurKeepsConstantsAndEdges) {
  const Heightfield hf = floorWithWall(-0.3f, 0.0f, 0.8f);
  const Rsm rsm = makeRsm(hf, 64);
  GBuffer g = makeGBuffer(hf, 64);
  EstimateOptions o;
  o.method = EstimateMethod::Radial;
  const IndirectBuffer ind = Estimator(rsm, o).estimate(g);
  ASSERT_EQ(ind.width, 32);
  const std::vector<glm::vec3> up = upsampleIndirect(ind, ind.irradiance, g);
  for (int y = 0; y < ind.height; ++y)
    for (int x = 0; x < ind.width; ++x) EXPECT_EQ(up[g.index(2 * x, 2 * y)], ind.irradiance[size_t(y) * ind.width + x]);
  // A constant signal stays constant (weights are normalised).
  std::vector<glm::vec3> constant(g.pixelCount(), glm::vec3(2.0f, 3.0f, 4.0f));
  edgeAwareBlur(g, BlurOptions{}, {&constant});
  for (const glm::vec3& v : constant) EXPECT_NEAR(v.y, 3.0f, 1e-5f);
  // Two depth layers (left half near, right half far) with different values do not mix.
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) g.depth[g.index(x, y)] = x < 32 ? 2.0f : 4.0f;
  std::vector<glm::vec3> step(g.pixelCount());
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) step[g.index(x, y)] = glm::vec3(x < 32 ? 1.0f : 5.0f);
  for (bool separable : {true, false}) {
    std::vector<glm::vec3> s = step;
    BlurOptions bo;
    bo.separable = separable;
    edgeAwareBlur(g, bo, {&s});
    EXPECT_NEAR(s[g.index(31, 10)].x, 1.0f, 1e-5f);
    EXPECT_NEAR(s[g.index(32, 10)].x, 5.0f, 1e-5f);
  }
}

TEST(EstimateKernel, EverySampleUsesTheSelectedKernel) {
  const Heightfield hf = bowl(0.4f);
  const Rsm rsm = makeRsm(hf, 64);
  const GBuffer g = makeGBuffer(hf, 8);
  for (KernelKind kind : {KernelKind::Physical, KernelKind::Thesis}) {
    EstimateOptions o = fullRes(EstimateMethod::Mlb);
    o.kernel.kind = kind;
    const Estimator est(rsm, o);
    MicroLinearBuffer mlb(o.slots, o.variant);
    const size_t i = g.index(3, 4);
    std::vector<SampleRecord> trace;
    Estimator::Result r;
    EstimatorStats st;
    ASSERT_TRUE(est.estimatePixel(3, 4, g.pWorld[i], g.nWorld[i], r, st, &mlb, &trace));
    ASSERT_GT(trace.size(), 100u);
    glm::vec3 sumNoVis(0.0f), sum(0.0f);
    for (const SampleRecord& s : trace) {
      const size_t t = rsm.index(s.texelX, s.texelY);
      const float gExpected =
          vplGeometryTerm(o.kernel, g.pWorld[i], g.nWorld[i], rsm.pWorld[t], rsm.nWorld[t], rsm.area[t]);
      ASSERT_EQ(s.geometry, gExpected);
      const glm::vec3 c = (s.weight * s.geometry) * rsm.flux[t];
      sumNoVis += c;
      if (s.visibility != 0.0f) sum += c;
    }
    // The trace replays the sums exactly (same order, same operations).
    EXPECT_EQ(sumNoVis, r.irradianceNoVis);
    EXPECT_EQ(sum, r.irradiance);
  }
}

TEST(EstimatePrecision, Fp16StaysCloseToFp32AndLandsOnHalfValues) {
  const Heightfield hf = valleyWithRidge(0.5f, 0.1f, 0.8f);
  const Rsm rsm = makeRsm(hf, 128);
  const GBuffer g = makeGBuffer(hf, 64);
  EstimateOptions o;
  const IndirectBuffer full = Estimator(rsm, o).estimate(g);
  o.fp16 = true;
  const IndirectBuffer half = Estimator(rsm, o).estimate(g);
  double num = 0, den = 0;
  for (size_t i = 0; i < full.irradiance.size(); ++i) {
    EXPECT_EQ(half.irradiance[i].x, quantizeHalf(half.irradiance[i].x));
    num += std::fabs(double(half.irradiance[i].x) - full.irradiance[i].x);
    den += full.irradiance[i].x;
  }
  std::printf("fp16 vs fp32: mean relative difference %.2e\n", num / den);
  EXPECT_GT(num, 0.0);
  EXPECT_LT(num / den, 0.02);
}

// The path direction's exact float recipe (radial_pattern.h, contract §5) is a cos/sin good to about an ulp over
// the angles the pattern produces, agrees with the C library to the last bit for most angles, and is exact at 0.
TEST(EstimatePathDirection, RecipeIsAccurateOverThePatternsAngles) {
  float c0, s0;
  pathCosSin(0.0f, c0, s0);
  EXPECT_EQ(c0, 1.0f);
  EXPECT_EQ(s0, 0.0f);
  std::mt19937 rng(2468);
  std::uniform_real_distribution<float> u(-3.2f, 12.6f);  // θ_j ∈ [−π, 4π] for any angle jitter ≤ 1
  double worst = 0.0;
  int sameAsLibm = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const float theta = u(rng);
    float c, s;
    pathCosSin(theta, c, s);
    const double ec = std::fabs(c - std::cos(static_cast<double>(theta)));
    const double es = std::fabs(s - std::sin(static_cast<double>(theta)));
    worst = std::max({worst, ec, es});
    ASSERT_LE(ec, 1.2e-7) << "cos at θ = " << theta;
    ASSERT_LE(es, 1.2e-7) << "sin at θ = " << theta;
    sameAsLibm += (c == std::cos(theta)) && (s == std::sin(theta));
  }
  EXPECT_GT(worst, 0.0);
  EXPECT_GT(sameAsLibm, n / 2);
  std::printf("path direction: worst absolute error %.3g over %d angles; %d identical to the C library\n", worst, n,
              sameAsLibm);
}
