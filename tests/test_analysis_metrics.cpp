#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "common/analysis/metrics.h"
#include "common/core/error.h"

using namespace rsmref;
using namespace rsmref::analysis;

namespace {

Image single(int w, int h, const std::vector<float>& v) {
  Image img(w, h, {"v"});
  for (size_t i = 0; i < v.size(); ++i) img.pixels[i] = v[i];
  return img;
}

}  // namespace

// ref = [1 2; 3 4], test = [1 3; 1 8]: d = [0 1; -2 4].
TEST(Metrics, TwoByTwoAgainstHandValues) {
  const Image ref = single(2, 2, {1, 2, 3, 4}), test = single(2, 2, {1, 3, 1, 8});
  const ChannelSet set = resolveChannels(ref, "v");
  ASSERT_EQ(set.names.size(), 1u);
  EXPECT_FALSE(set.rgbTriplet);
  const auto valid = validityMask(test, ref, "mask");
  const ErrorMetrics m = computeMetrics(test, ref, set, valid);
  EXPECT_EQ(m.validPixels, 4);
  EXPECT_DOUBLE_EQ(m.mae, 7.0 / 4.0);
  EXPECT_DOUBLE_EQ(m.mse, 21.0 / 4.0);
  EXPECT_DOUBLE_EQ(m.rmse, std::sqrt(21.0 / 4.0));
  EXPECT_NEAR(m.relMse, (0.0 / 1.01 + 1.0 / 4.01 + 4.0 / 9.01 + 16.0 / 16.01) / 4.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.peak, 4.0);
  EXPECT_NEAR(m.psnr, 10.0 * std::log10(16.0 / 5.25), 1e-12);
  EXPECT_DOUBLE_EQ(m.maxAbsError, 4.0);
  EXPECT_EQ(m.maxX, 1);
  EXPECT_EQ(m.maxY, 1);
  EXPECT_EQ(m.maxChannel, "v");
  // |d| = {0, 1, 2, 4}: p50 at rank 1.5 → 1.5; p90 at rank 2.7 → 2 + 0.7 · 2; p99.9 at rank 2.997.
  EXPECT_DOUBLE_EQ(m.percentiles[0], 1.5);
  EXPECT_NEAR(m.percentiles[1], 3.4, 1e-12);
  EXPECT_NEAR(m.percentiles[4], 2.0 + 0.997 * 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.sumTest, 13.0);
  EXPECT_DOUBLE_EQ(m.sumRef, 10.0);
  EXPECT_DOUBLE_EQ(m.meanSignedError, 0.75);
}

TEST(Metrics, MaskOfEitherImageExcludesPixels) {
  Image ref = single(2, 2, {1, 2, 3, 4}), test = single(2, 2, {1, 3, 1, 8});
  ref.addChannel("mask", 1.0f);
  ref.at(1, 1, ref.requireChannel("mask")) = 0.0f;  // drop the pixel with the largest error
  const ChannelSet set = resolveChannels(ref, "v");
  auto valid = validityMask(test, ref, "mask");
  EXPECT_EQ(std::count(valid.begin(), valid.end(), 1), 3);
  ErrorMetrics m = computeMetrics(test, ref, set, valid);
  EXPECT_EQ(m.validPixels, 3);
  EXPECT_DOUBLE_EQ(m.mae, 1.0);
  EXPECT_DOUBLE_EQ(m.mse, 5.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.maxAbsError, 2.0);
  EXPECT_EQ(m.maxX, 0);
  EXPECT_EQ(m.maxY, 1);
  EXPECT_DOUBLE_EQ(m.peak, 3.0);  // the masked-out 4 is not the peak

  // The test's mask counts too: both masks must be 1.
  test.addChannel("mask", 1.0f);
  test.at(0, 1, test.requireChannel("mask")) = 0.0f;
  valid = validityMask(test, ref, "mask");
  m = computeMetrics(test, ref, set, valid);
  EXPECT_EQ(m.validPixels, 2);
  EXPECT_DOUBLE_EQ(m.mae, 0.5);
  // No mask channel name: every pixel.
  valid = validityMask(test, ref, "");
  EXPECT_EQ(computeMetrics(test, ref, set, valid).validPixels, 4);
}

TEST(Metrics, RgbTripletUsesLuminanceWeightsForPixelErrors) {
  Image ref(1, 1, {"E_ind.R", "E_ind.G", "E_ind.B"}), test = ref;
  test.pixels = {1.0f, 0.0f, 0.0f};  // only R differs, by 1
  const ChannelSet set = resolveChannels(ref, "E_ind");
  ASSERT_TRUE(set.rgbTriplet);
  ASSERT_EQ(set.names, (std::vector<std::string>{"E_ind.R", "E_ind.G", "E_ind.B"}));
  const ErrorMetrics m = computeMetrics(test, ref, set, validityMask(test, ref, "mask"));
  EXPECT_DOUBLE_EQ(m.mae, 1.0 / 3.0);         // per channel
  EXPECT_DOUBLE_EQ(m.percentiles[0], kLumR);  // per pixel: 0.2126 · |ΔR|
  EXPECT_EQ(m.maxChannel, "E_ind.R");
  EXPECT_THROW(resolveChannels(ref, "L_ind"), Error);
  const ChannelSet listed = resolveChannels(ref, "E_ind.G,E_ind.B");
  EXPECT_EQ(listed.names.size(), 2u);
  EXPECT_FALSE(listed.rgbTriplet);
}

TEST(Metrics, PercentilesOfKnownData) {
  std::vector<double> v(101);
  std::iota(v.begin(), v.end(), 1.0);  // 1..101
  std::mt19937 rng(7);
  std::shuffle(v.begin(), v.end(), rng);
  EXPECT_DOUBLE_EQ(percentile(v, 50), 51.0);
  EXPECT_DOUBLE_EQ(percentile(v, 90), 91.0);
  EXPECT_NEAR(percentile(v, 99.9), 100.9, 1e-12);
  EXPECT_DOUBLE_EQ(percentile(v, 0), 1.0);
  EXPECT_DOUBLE_EQ(percentile(v, 100), 101.0);
  EXPECT_DOUBLE_EQ(percentile({}, 50), 0.0);
}

TEST(Metrics, SsimIsOneForIdenticalImages) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 5.0f);
  std::vector<float> v(16 * 12);
  for (auto& x : v) x = u(rng);
  const Image a = single(16, 12, v);
  const auto valid = validityMask(a, a, "mask");
  const ErrorMetrics m = computeMetrics(a, a, resolveChannels(a, "v"), valid);
  EXPECT_DOUBLE_EQ(m.ssim, 1.0);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_TRUE(std::isinf(m.psnr));
}

// Uniform images x ≡ a, y ≡ b: every window has zero variance and covariance, so Wang's SSIM reduces to the
// luminance term (2ab + C1) / (a² + b² + C1), with C1 = (K1 L)² and L = max(y) = b.
TEST(Metrics, SsimOfUniformPairIsTheLuminanceTerm) {
  for (const auto& [a, b] : {std::pair{2.0, 1.0}, std::pair{0.5, 3.0}}) {
    const Image x = single(5, 4, std::vector<float>(20, static_cast<float>(a)));
    const Image y = single(5, 4, std::vector<float>(20, static_cast<float>(b)));
    const ErrorMetrics m = computeMetrics(x, y, resolveChannels(y, "v"), validityMask(x, y, ""));
    const double c1 = (0.01 * b) * (0.01 * b);
    EXPECT_NEAR(m.ssim, (2 * a * b + c1) / (a * a + b * b + c1), 1e-12) << a << " " << b;
    EXPECT_DOUBLE_EQ(m.ssimDynamicRange, b);
  }
}

// A pixel masked out takes no part in any window: images that differ only there have SSIM 1 and MSE 0.
TEST(Metrics, SsimIgnoresMaskedPixels) {
  std::vector<float> v(9);
  for (int i = 0; i < 9; ++i) v[i] = 0.3f * i;
  Image ref = single(3, 3, v), test = single(3, 3, v);
  test.pixels[4] = 100.0f;
  ref.addChannel("mask", 1.0f);
  ref.at(1, 1, ref.requireChannel("mask")) = 0.0f;
  const ErrorMetrics m = computeMetrics(test, ref, resolveChannels(ref, "v"), validityMask(test, ref, "mask"));
  EXPECT_DOUBLE_EQ(m.ssim, 1.0);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_EQ(m.validPixels, 8);
}

// Wang's SSIM of a 1 × 2 pair computed by hand: both pixels see the same window (weights equal, g(1) = g(0)·
// e^{-1/(2σ²)} for the neighbour), so μ, σ² and σ_xy are weighted two-point statistics.
TEST(Metrics, SsimOfTwoPixelPairByHand) {
  const Image y = single(2, 1, {1.0f, 3.0f}), x = single(2, 1, {2.0f, 2.5f});
  const ErrorMetrics m = computeMetrics(x, y, resolveChannels(y, "v"), validityMask(x, y, ""));
  const double g1 = std::exp(-1.0 / (2 * 1.5 * 1.5));
  double total = 0;
  for (int centre = 0; centre < 2; ++centre) {
    const double w[2] = {centre == 0 ? 1.0 : g1, centre == 1 ? 1.0 : g1};
    const double ws = w[0] + w[1];
    const double xs[2] = {2.0, 2.5}, ys[2] = {1.0, 3.0};
    double mx = 0, my = 0;
    for (int i = 0; i < 2; ++i) mx += w[i] * xs[i] / ws, my += w[i] * ys[i] / ws;
    double vx = 0, vy = 0, cxy = 0;
    for (int i = 0; i < 2; ++i) {
      vx += w[i] / ws * (xs[i] - mx) * (xs[i] - mx);
      vy += w[i] / ws * (ys[i] - my) * (ys[i] - my);
      cxy += w[i] / ws * (xs[i] - mx) * (ys[i] - my);
    }
    const double c1 = (0.01 * 3.0) * (0.01 * 3.0), c2 = (0.03 * 3.0) * (0.03 * 3.0);
    total += (2 * mx * my + c1) * (2 * cxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
  }
  EXPECT_NEAR(m.ssim, total / 2, 1e-12);
  EXPECT_LT(m.ssim, 0.9);
}

TEST(Metrics, DeterministicAcrossCalls) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  Image a(40, 30, {"E_ind.R", "E_ind.G", "E_ind.B"}), b = a;
  for (auto& x : a.pixels) x = u(rng);
  for (auto& x : b.pixels) x = u(rng);
  const ChannelSet set = resolveChannels(a, "E_ind");
  const auto valid = validityMask(a, b, "mask");
  const ErrorMetrics m1 = computeMetrics(a, b, set, valid), m2 = computeMetrics(a, b, set, valid);
  EXPECT_EQ(m1.mse, m2.mse);
  EXPECT_EQ(m1.ssim, m2.ssim);
  EXPECT_EQ(m1.percentiles, m2.percentiles);
}

TEST(Metrics, NonFiniteValuesAreCountedNotHidden) {
  const Image ref = single(2, 1, {1, 2});
  const Image test = single(2, 1, {std::numeric_limits<float>::quiet_NaN(), 2});
  const ErrorMetrics m = computeMetrics(test, ref, resolveChannels(ref, "v"), validityMask(test, ref, ""));
  EXPECT_EQ(m.nonFiniteTest, 1);
  EXPECT_EQ(m.nonFiniteRef, 0);
  EXPECT_TRUE(std::isnan(m.mae));
}
