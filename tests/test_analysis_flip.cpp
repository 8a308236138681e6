#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <glm/gtc/constants.hpp>

#include "common/analysis/flip.h"
#include "common/core/parallel.h"

using namespace rsmref::analysis;

namespace {

// An independent LDR-FLIP colour term for a uniform pair, written from the paper's definitions with the
// published IEC 61966-2-1 sRGB matrix and CIE L*a*b* (D65 white 0.95047, 1, 1.08883), not from flip.cpp.
// On a uniform field the CSF filters (unit sum, replicated borders) are the identity and both feature
// detectors give 0, so ΔE = ΔE_c.
struct Lab {
  double l, a, b;
};

double lin(double s) { return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4); }

Lab huntLabOfLinear(double r, double g, double b) {
  const double X = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
  const double Y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
  const double Z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
  auto f = [](double t) { return t > 216.0 / 24389.0 ? std::cbrt(t) : (24389.0 / 27.0 * t + 16.0) / 116.0; };
  const double fx = f(X / 0.95047), fy = f(Y / 1.0), fz = f(Z / 1.08883);
  const double L = 116 * fy - 16, A = 500 * (fx - fy), B = 200 * (fy - fz);
  return {L, 0.01 * L * A, 0.01 * L * B};  // Hunt adjustment
}

double hyab(const Lab& p, const Lab& q) { return std::fabs(p.l - q.l) + std::hypot(p.a - q.a, p.b - q.b); }

double handColourTerm(std::array<double, 3> refSrgb, std::array<double, 3> testSrgb) {
  const Lab r = huntLabOfLinear(lin(refSrgb[0]), lin(refSrgb[1]), lin(refSrgb[2]));
  const Lab t = huntLabOfLinear(lin(testSrgb[0]), lin(testSrgb[1]), lin(testSrgb[2]));
  const double cmax = std::pow(hyab(huntLabOfLinear(0, 1, 0), huntLabOfLinear(0, 0, 1)), 0.7);
  const double e = std::pow(hyab(r, t), 0.7), pc = 0.4 * cmax;
  return e < pc ? 0.95 * e / pc : 0.95 + 0.05 * (e - pc) / (cmax - pc);
}

std::vector<float> uniform(int w, int h, std::array<double, 3> c) {
  std::vector<float> v(3 * w * h);
  for (int i = 0; i < w * h; ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(c[k]);
  return v;
}

}  // namespace

TEST(Flip, DefaultPixelsPerDegreeIsTheReferenceImplementations) {
  EXPECT_NEAR(defaultPixelsPerDegree(), 3840.0 * glm::pi<double>() / 180.0, 1e-12);
  EXPECT_NEAR(defaultPixelsPerDegree(), 67.0206, 1e-4);
}

TEST(Flip, IdenticalImagesGiveZeroEverywhere) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> img(3 * 24 * 20);
  for (auto& v : img) v = u(rng);
  for (float e : ldrFlip(img, img, 24, 20, defaultPixelsPerDegree())) EXPECT_EQ(e, 0.0f);
  for (auto& v : img) v *= 20.0f;  // HDR values
  const std::vector<uint8_t> valid(24 * 20, 1);
  const FlipExposures ex = hdrExposureRange(img, 24, 20, valid);
  for (float e : hdrFlip(img, img, 24, 20, defaultPixelsPerDegree(), ex)) EXPECT_EQ(e, 0.0f);
}

TEST(Flip, UniformPairEqualsTheHandComputedColourTerm) {
  const std::array<std::array<double, 3>, 4> refs = {{{0.5, 0.5, 0.5}, {0.2, 0.6, 0.3}, {0.9, 0.1, 0.1}, {0, 0, 0}}};
  const std::array<std::array<double, 3>, 4> tests = {
      {{0.55, 0.5, 0.45}, {0.25, 0.5, 0.4}, {0.1, 0.1, 0.9}, {1, 1, 1}}};
  for (size_t i = 0; i < refs.size(); ++i) {
    const auto map = ldrFlip(uniform(9, 7, refs[i]), uniform(9, 7, tests[i]), 9, 7, defaultPixelsPerDegree());
    const double expected = handColourTerm(refs[i], tests[i]);
    for (float e : map) EXPECT_NEAR(e, expected, 2e-4) << "pair " << i;
  }
}

// c_max is the Hunt-adjusted HyAB distance of green and blue: that pair maps to exactly 1. Black vs white lies
// above p_c · c_max, in the compressed top 5 % of the range (0.967…), not at 1.
TEST(Flip, NormalisationGreenBlueIsOneBlackWhiteBelowIt) {
  for (float e : ldrFlip(uniform(4, 4, {0, 1, 0}), uniform(4, 4, {0, 0, 1}), 4, 4, 67.0)) EXPECT_NEAR(e, 1.0, 1e-5);
  const double bw = handColourTerm({0, 0, 0}, {1, 1, 1});
  EXPECT_GT(bw, 0.95);
  EXPECT_LT(bw, 0.99);
  for (float e : ldrFlip(uniform(4, 4, {0, 0, 0}), uniform(4, 4, {1, 1, 1}), 4, 4, 67.0)) EXPECT_NEAR(e, bw, 2e-4);
}

TEST(Flip, GrowsMonotonicallyWithTheDifference) {
  double last = -1;
  for (double k = 0.0; k <= 0.5; k += 0.05) {
    const auto map = ldrFlip(uniform(6, 6, {0.4, 0.4, 0.4}), uniform(6, 6, {0.4 + k, 0.4 + k, 0.4 + k}), 6, 6, 67.0);
    EXPECT_GT(map[0], last);
    last = map[0];
  }
}

// A vertical edge moved by two pixels: FLIP is large along the edges (feature and colour terms) and zero far
// from them, where both images are uniform and equal.
TEST(Flip, ShiftedEdgeIsLocalised) {
  const int W = 64, H = 8;
  std::vector<float> ref(3 * W * H), test(3 * W * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int k = 0; k < 3; ++k) {
        ref[3 * (y * W + x) + k] = x < 30 ? 0.1f : 0.9f;
        test[3 * (y * W + x) + k] = x < 32 ? 0.1f : 0.9f;
      }
  const auto map = ldrFlip(ref, test, W, H, 67.0);
  EXPECT_GT(map[4 * W + 31], 0.5f);
  EXPECT_EQ(map[4 * W + 0], 0.0f);
  EXPECT_EQ(map[4 * W + 63], 0.0f);
}

TEST(Flip, AcesToneMapAndExposureRange) {
  EXPECT_EQ(acesToneMap(0.0, 0.0), 0.0);
  EXPECT_EQ(acesToneMap(-3.0, 0.0), 0.0);
  EXPECT_EQ(acesToneMap(1e30, 0.0), 1.0);
  // x_0.85: T(x) = 0.85, found by bisection here (T is increasing), independently of the closed form.
  double lo = 0, hi = 100;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (acesToneMap(mid, 0.0) < 0.85 ? lo : hi) = mid;
  }
  const double x85 = lo;
  // Reference with luminance 4 on one half and 1 on the other (grey pixels: Y = value): median of an even count
  // is the mean of the middle two = (1 + 4) / 2.
  std::vector<float> ref(3 * 4);
  const float vals[4] = {1, 1, 4, 4};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) ref[3 * i + k] = vals[i];
  const std::vector<uint8_t> valid(4, 1);
  FlipExposures ex = hdrExposureRange(ref, 4, 1, valid);
  EXPECT_NEAR(ex.start, std::log2(x85 / 4.0), 1e-9);
  EXPECT_NEAR(ex.stop, std::log2(x85 / 2.5), 1e-9);
  EXPECT_EQ(ex.count, 2);  // max(2, ⌈log2(4 / 2.5)⌉)
  // Masked to the bright half: start = stop, one exposure.
  ex = hdrExposureRange(ref, 4, 1, {0, 0, 1, 1});
  EXPECT_EQ(ex.start, ex.stop);
  EXPECT_EQ(ex.count, 1);
}

// HDR-FLIP of a uniform pair at one exposure is LDR-FLIP of the tone-mapped colours.
TEST(Flip, HdrOfUniformPairIsLdrOfToneMappedColours) {
  const double r = 2.0, t = 3.0;
  const std::vector<uint8_t> valid(16, 1);
  const auto refImg = uniform(4, 4, {r, r, r}), testImg = uniform(4, 4, {t, t, t});
  const FlipExposures ex = hdrExposureRange(refImg, 4, 4, valid);
  ASSERT_EQ(ex.count, 1);
  const auto map = hdrFlip(refImg, testImg, 4, 4, 67.0, ex);
  auto srgb = [](double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055; };
  const double tr = srgb(acesToneMap(r, ex.start)), tt = srgb(acesToneMap(t, ex.start));
  const double expected = handColourTerm({tr, tr, tr}, {tt, tt, tt});
  for (float e : map) EXPECT_NEAR(e, expected, 2e-4);
  EXPECT_NEAR(acesToneMap(r, ex.start), 0.85, 1e-9);  // the start exposure maps the maximum to 0.85
}

TEST(Flip, WeightedPercentileFollowsTheFlipTool) {
  // Sorted {1,2,3,4}, cumulative {1,3,6,10}: q = 50 → target 5 → index 2 → (3 + 4) / 2.
  EXPECT_DOUBLE_EQ(flipWeightedPercentile({4, 1, 3, 2}, 50), 3.5);
  // q = 25 → target 2.5 → index 1 → (2 + 3) / 2; q = 75 → target 7.5 → index 3 (last) → 4.
  EXPECT_DOUBLE_EQ(flipWeightedPercentile({4, 1, 3, 2}, 25), 2.5);
  EXPECT_DOUBLE_EQ(flipWeightedPercentile({4, 1, 3, 2}, 75), 4.0);
  const FlipStats s = flipStats({0.1f, 0.2f, 0.9f, 0.5f}, {1, 1, 0, 1});
  EXPECT_NEAR(s.mean, (0.1 + 0.2 + 0.5) / 3, 1e-7);
  EXPECT_FLOAT_EQ(static_cast<float>(s.max), 0.5f);
  EXPECT_FLOAT_EQ(static_cast<float>(s.min), 0.1f);
}

// Every pixel is computed on its own in fixed chunks: one thread and all threads give the same bits.
TEST(Flip, SameBitsForAnyThreadCount) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.0f, 4.0f);
  const int W = 70, H = 50;
  std::vector<float> a(3 * W * H), b(3 * W * H);
  for (auto& v : a) v = u(rng);
  for (auto& v : b) v = u(rng);
  const std::vector<uint8_t> valid(W * H, 1);
  const FlipExposures ex = hdrExposureRange(a, W, H, valid);
  const auto all = hdrFlip(a, b, W, H, 67.0, ex);
  std::vector<float> one;
  {
    rsmref::ThreadLimit limit(1);
    one = hdrFlip(a, b, W, H, 67.0, ex);
  }
  EXPECT_EQ(all, one);
}
