// The statistics of `rsmref validate --statistical` (common/contract/statistical.h) against closed forms and
// tables: normal and t quantiles, the power of a two-sided z test, Holm on known p-values; then the family of
// mean tests on synthetic noise images whose per-pixel σ is known: its false-alarm rate stays at or below α, and
// a bias of the size the detectable-bias statement names is found at least as often as the stated power.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <glm/gtc/constants.hpp>

#include "common/contract/statistical.h"
#include "common/core/error.h"

namespace rsmref::analysis {
namespace {

TEST(Statistics, NormalQuantileMatchesTables) {
  EXPECT_NEAR(normalQuantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(normalQuantile(0.9), 1.2815515655446004, 1e-13);
  EXPECT_NEAR(normalQuantile(0.005), -2.5758293035489004, 1e-12);
  EXPECT_NEAR(normalQuantile(0.5), 0.0, 1e-15);
  for (double p : {1e-12, 1e-6, 0.01, 0.3, 0.7, 0.99, 1 - 1e-9})
    EXPECT_NEAR(normalCdf(normalQuantile(p)) / p, 1.0, 1e-12) << p;
  EXPECT_NEAR(normalCdf(1.0), 0.8413447460685429, 1e-15);
  EXPECT_THROW(normalQuantile(0.0), Error);
  EXPECT_THROW(normalQuantile(1.0), Error);
}

TEST(Statistics, StudentQuantileMatchesClosedForms) {
  EXPECT_NEAR(studentQuantile(0.975, 10), 2.228138851986, 1e-9);
  EXPECT_NEAR(studentQuantile(0.995, 5), 4.032142983557536, 1e-9);
  EXPECT_NEAR(studentQuantile(0.025, 10), -2.228138851986, 1e-9);
  for (double p : {0.6, 0.9, 0.99, 0.999}) {
    // ν = 1 is Cauchy: t = tan(π (p − ½)); ν = 2: t = (2p − 1) / √(2 p (1 − p)).
    EXPECT_NEAR(studentQuantile(p, 1), std::tan(glm::pi<double>() * (p - 0.5)),
                1e-9 * std::tan(glm::pi<double>() * (p - 0.5)))
        << p;
    EXPECT_NEAR(studentQuantile(p, 2), (2 * p - 1) / std::sqrt(2 * p * (1 - p)), 1e-10) << p;
    // ν → ∞ is the normal; at large ν the Cornish-Fisher expansion t ≈ z + (z³ + z)/(4ν) (Abramowitz & Stegun
    // 26.7.5), whose next term is below 1e-9 at ν = 1e4 (the order of the pooled tests' degrees of freedom). The
    // incomplete beta's lgamma differences lose ~1e-16·ν/2 relative there, which bounds the tolerances.
    const double z = normalQuantile(p);
    EXPECT_NEAR(studentQuantile(p, 1e4), z + (z * z * z + z) / 4e4, 1e-6) << p;
    EXPECT_NEAR(studentQuantile(p, 1e9), z, 1e-5) << p;
  }
}

// Issue 35: --alpha 1e-17 made 1 − α/(2m) round to 1, and studentQuantile refused it. The tail's own quantile keeps
// its closed forms far out: ν = 1, t = cot(π q); ν = 2, t = (1 − 2q) / √(2 q (1 − q)).
TEST(Statistics, UpperQuantilesHoldInTheFarTail) {
  for (const double tail : {1e-5, 1e-17, 1e-30, 1e-60}) {
    const double t1 = studentUpperQuantile(tail, 1), t2 = studentUpperQuantile(tail, 2);
    EXPECT_NEAR(t1 / (1 / std::tan(glm::pi<double>() * tail)), 1.0, 1e-9) << tail;
    EXPECT_NEAR(t2 / ((1 - 2 * tail) / std::sqrt(2 * tail * (1 - tail))), 1.0, 1e-9) << tail;
    EXPECT_NEAR(studentTwoSidedP(studentUpperQuantile(tail, 15), 15) / (2 * tail), 1.0, 1e-9) << tail;
  }
  EXPECT_NEAR(studentUpperQuantile(0.025, 10), studentQuantile(0.975, 10), 1e-12);
  // The power statement at such levels is finite and above the one at 0.01; no shift is needed when power ≤ a.
  const double far = detectableShift(1e-17 / 25, 0.9, 15);
  EXPECT_TRUE(std::isfinite(far));
  EXPECT_GT(far, detectableShift(0.01 / 25, 0.9, 15));
  EXPECT_NEAR(tTestPower(far, 1e-17 / 25, 15), 0.9, 1e-6);
  EXPECT_EQ(detectableShift(0.95, 0.9), 0.0);
}

TEST(Statistics, ZTestPowerIsTheNormalApproximation) {
  for (double a : {0.05, 0.01, 1e-4}) {
    EXPECT_NEAR(zTestPower(0.0, a), a, 1e-14);                      // under H0 the power is the level
    const double z = -normalQuantile(a / 2);                        // z_{1-a/2}, from its tail (1 - a/2 loses digits)
    EXPECT_NEAR(zTestPower(z, a), 0.5 + normalCdf(-2 * z), 1e-14);  // a shift of z_{1−a/2} is found half the time
    EXPECT_NEAR(zTestPower(-1.7, a), zTestPower(1.7, a), 1e-15);    // two-sided
    const double x = detectableShift(a, 0.9);
    EXPECT_NEAR(zTestPower(x, a), 0.9, 1e-8);
    // ≈ z_{1−a/2} + z_{0.9}; the far tail adds at most Φ(−2z) to the power, so the root lies a little below.
    EXPECT_LE(x, z + normalQuantile(0.9) + 1e-12);
    EXPECT_GT(x, z + normalQuantile(0.9) - 1e-3);
  }
  // The textbook number: α = 0.05, power 0.8 needs a shift of 1.96 + 0.84 = 2.80 standard errors.
  EXPECT_NEAR(detectableShift(0.05, 0.8), 2.8016, 1e-3);
  // The t version: under H0 its power is the level; at ν = 15 a shift of t_{1−a/2} + t_{0.9} gives ≈ 0.9;
  // at large ν it is the z test's.
  EXPECT_NEAR(tTestPower(0.0, 0.01, 15), 0.01, 1e-9);
  const double x15 = detectableShift(0.01, 0.9, 15);
  EXPECT_NEAR(tTestPower(x15, 0.01, 15), 0.9, 1e-6);
  EXPECT_NEAR(x15, studentQuantile(0.995, 15) + studentQuantile(0.9, 15), 1e-3);
  EXPECT_GT(x15, detectableShift(0.01, 0.9));  // few degrees of freedom need a larger shift
  EXPECT_NEAR(detectableShift(0.01, 0.9, 5e5), detectableShift(0.01, 0.9), 1e-9);
}

// The same power by simulation: a z test of a mean of n normal values with σ known.
TEST(Statistics, ZTestPowerMatchesSimulation) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  constexpr int kTrials = 4000, kN = 50;
  const double a = 0.01, shift = detectableShift(a, 0.9), crit = normalQuantile(1 - a / 2);
  const double bias = shift / std::sqrt(static_cast<double>(kN));  // σ = 1: SE = 1/√n
  int rejected = 0;
  for (int t = 0; t < kTrials; ++t) {
    double s = 0;
    for (int i = 0; i < kN; ++i) s += bias + noise(rng);
    if (std::fabs(s / kN) * std::sqrt(static_cast<double>(kN)) > crit) ++rejected;
  }
  // Binomial(4000, 0.9): sd 19; ±4 sd.
  EXPECT_NEAR(rejected, 0.9 * kTrials, 76);
}

TEST(Statistics, HolmOnKnownPValues) {
  // Sorted: 0.005 ≤ 0.05/4 rejected, 0.01 ≤ 0.05/3 rejected, 0.03 > 0.05/2 stops.
  const HolmDecision h = holm({0.01, 0.04, 0.03, 0.005}, 0.05);
  EXPECT_EQ(h.rejectedCount, 2);
  EXPECT_EQ(h.rejected, (std::vector<uint8_t>{1, 0, 0, 1}));
  EXPECT_NEAR(h.threshold[3], 0.0125, 1e-15);
  EXPECT_NEAR(h.threshold[0], 0.05 / 3, 1e-15);
  EXPECT_NEAR(h.threshold[2], 0.025, 1e-15);
  EXPECT_EQ(h.threshold[1], 0.0);  // never reached
  // Step-down stops at the first acceptance even if a later p is small relative to its own level.
  EXPECT_EQ(holm({0.02, 0.021, 0.022}, 0.05).rejectedCount, 0);   // 0.02 > 0.05/3
  EXPECT_EQ(holm({0.016, 0.024, 0.049}, 0.05).rejectedCount, 3);  // 0.016 ≤ 1/60, 0.024 ≤ 1/40, 0.049 ≤ 0.05
  EXPECT_EQ(holm({}, 0.05).rejectedCount, 0);
}

// Synthetic indirect_raw images: E_ind = signal(p) + σ(p)·noise with a per-pixel σ that varies over the image,
// two "materials" (left and right half), depth rising along y.
constexpr int kW = 32, kH = 32;
double signal(int x, int y) { return 2.0 + 0.05 * x + 0.02 * y; }
double sigma(int x, int) { return x < kW / 2 ? 0.4 : 0.8; }

Image raw(std::mt19937& rng, double biasLeft, double biasRight) {
  std::normal_distribution<double> noise(0.0, 1.0);
  Image img(kW, kH, {"E_ind.R", "E_ind.G", "E_ind.B", "depth", "mask"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double v = signal(x, y) * (1 + (x < kW / 2 ? biasLeft : biasRight)) + sigma(x, y) * noise(rng);
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = static_cast<float>(v);
      img.at(x, y, 3) = 1.0f + 0.1f * y;
      img.at(x, y, 4) = 1.0f;
    }
  return img;
}

Image seedStats(std::mt19937& rng, int k) {
  std::vector<Image> seeds;
  std::vector<uint32_t> ids;
  for (int i = 0; i < k; ++i) {
    seeds.push_back(raw(rng, 0, 0));
    ids.push_back(100 + i);
  }
  return seedStatisticsImage(seeds, ids);
}

MaterialLabels halves() {
  std::vector<std::array<float, 3>> albedo;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      albedo.push_back(x < kW / 2 ? std::array<float, 3>{0.6f, 0.1f, 0.1f} : std::array<float, 3>{0.7f, 0.7f, 0.7f});
  return materialLabelsFromAlbedo(albedo, std::vector<uint8_t>(albedo.size(), 1), StatisticalOptions{});
}

TEST(Statistics, SeedStatisticsAreThePerPixelMeanAndVariance) {
  Image a(2, 1, {"E_ind.R", "E_ind.G", "E_ind.B", "mask"}), b = a, c = a;
  const float va[2] = {1, 4}, vb[2] = {3, 4}, vc[2] = {5, 4};
  for (int x = 0; x < 2; ++x)
    for (int ch = 0; ch < 3; ++ch) {
      a.at(x, 0, ch) = va[x];
      b.at(x, 0, ch) = vb[x];
      c.at(x, 0, ch) = vc[x];
    }
  for (Image* i : {&a, &b, &c}) i->at(0, 0, 3) = i->at(1, 0, 3) = 1;
  c.at(1, 0, 3) = 0;  // one seed without a surface there: not valid
  const Image s = seedStatisticsImage({a, b, c}, {7, 8, 9});
  EXPECT_EQ(seedCount(s), 3);
  EXPECT_FLOAT_EQ(s.at(0, 0, s.requireChannel(kSeedMeanChannel)), 3.0f);      // luminance of grey = the value
  EXPECT_FLOAT_EQ(s.at(0, 0, s.requireChannel(kSeedVarianceChannel)), 4.0f);  // ((−2)² + 0 + 2²) / (3 − 1)
  EXPECT_FLOAT_EQ(s.at(1, 0, s.requireChannel(kSeedVarianceChannel)), 0.0f);
  EXPECT_EQ(s.at(1, 0, s.requireChannel("mask")), 0.0f);
  EXPECT_THROW(seedStatisticsImage({a}, {7}), Error);
}

TEST(Statistics, MaterialsAreTheFrequentAlbedos) {
  const MaterialLabels m = halves();
  ASSERT_EQ(m.names.size(), 2u);
  EXPECT_EQ(m.label[0], m.label[kW / 2 - 1]);
  EXPECT_NE(m.label[0], m.label[kW / 2]);
  // A single albedo is the image test again: no material family.
  std::vector<std::array<float, 3>> one(100, {0.5f, 0.5f, 0.5f});
  EXPECT_TRUE(materialLabelsFromAlbedo(one, std::vector<uint8_t>(100, 1), {}).names.empty());
}

TEST(Statistics, RegionTestUsesTheSeedsVariance) {
  std::mt19937 rng(3);
  const Image stats = seedStats(rng, 8);
  const Image port = raw(rng, 0, 0);
  const StatisticalReport r = statisticalValidate(port, port, &stats, {}, {});
  const RegionTest* all = r.find("image", "all valid pixels");
  ASSERT_NE(all, nullptr);
  // SE = √(Σ_p (1 + 1/K) σ̂²(p)) / n with σ̂² the variance of the K seeds and the port's value under H0,
  // ((K − 1) s² + K/(K + 1) d²)/K; the power statement's SE from the seeds alone, (1 + 1/K) s². Summed here.
  const std::vector<float> var = stats.plane(kSeedVarianceChannel), mean = stats.plane(kSeedMeanChannel);
  double sv = 0, sg = 0, sd = 0;
  for (size_t p = 0; p < var.size(); ++p) {
    const double d = port.pixels[p * 5] - mean[p];
    sv += (1 + 1.0 / 8) * (7 * var[p] + 8.0 / 9 * d * d) / 8;
    sg += (1 + 1.0 / 8) * var[p];
    sd += d;
  }
  const double n = kW * kH;
  EXPECT_NEAR(all->se, std::sqrt(sv) / n, 1e-9 * all->se);
  EXPECT_NEAR(all->seGolden, std::sqrt(sg) / n, 1e-9 * all->seGolden);
  EXPECT_NEAR(all->meanDiff, sd / n, 1e-5);
  EXPECT_NEAR(all->p, studentTwoSidedP(all->meanDiff / all->se, all->dof), 1e-12);
  // σ² = 0.16 on the left and 0.64 on the right: SE ≈ √(1.125 · 0.4 · n) / n.
  EXPECT_NEAR(all->se, std::sqrt(1.125 * 0.4 * n) / n, 0.05 * all->se);
  // Satterthwaite's ν is of the order of n (K − 1).
  EXPECT_GT(all->dof, 0.5 * n * 7);
  EXPECT_EQ(r.seeds, 8);
  // The family: image, 2 materials? (none given), 4 depth bands, 16 tiles.
  EXPECT_EQ(r.tests.size(), 1u + 4u + 16u);
  EXPECT_NEAR(r.bonferroniLevel, 0.01 / 21, 1e-15);
  EXPECT_TRUE(r.untested.empty());
}

// Issue 35: a region where every seed agrees (no variance: a rare contribution none of the K seeds drew) and the
// port differs in one pixel gave SE = 0 and p = 0, a rejection at any α. Under H0 the port is one more draw: the
// variance estimated from all K + 1 bounds one pixel's t by √K. Coherent differences over many pixels still reject.
TEST(Statistics, ZeroVarianceRegionsAndOnePixelsRareValue) {
  constexpr int kK = 16;
  Image seeds(kW, kH, {kSeedMeanChannel, kSeedVarianceChannel, "mask"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool dark = x < 8 && y < 8;  // the seeds agree on 0 there
      seeds.at(x, y, 0) = dark ? 0.0f : 1.0f;
      seeds.at(x, y, 1) = dark ? 0.0f : 0.04f;
      seeds.at(x, y, 2) = 1.0f;
    }
  std::vector<uint32_t> ids(kK);
  for (int k = 0; k < kK; ++k) ids[k] = 100 + k;
  seeds.strings[kAttrSeeds] = nlohmann::json(ids).dump();
  Image port(kW, kH, {"E_ind.R", "E_ind.G", "E_ind.B", "depth", "mask"});
  auto set = [&](int x, int y, float v) {
    for (int c = 0; c < 3; ++c) port.at(x, y, c) = v;
  };
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      set(x, y, x < 8 && y < 8 ? 0.0f : 1.0f);
      port.at(x, y, 3) = 1.0f;
      port.at(x, y, 4) = 1.0f;
    }
  set(3, 2, 5.0f);  // one rare, large value in the dark tile
  const StatisticalReport one = statisticalValidate(port, port, &seeds, {}, {});
  const RegionTest* tile = one.find("tile", "tile (0,0)-(8,8)");
  ASSERT_NE(tile, nullptr);
  EXPECT_EQ(tile->seGolden, 0.0);
  EXPECT_GT(tile->p, 0.0);
  // t = d / √((1 + 1/K) d²/(K + 1)) = √(K (K + 1)/(K + 1)) = √K, whatever d; Satterthwaite's ν = K.
  EXPECT_NEAR(tile->t, std::sqrt(double(kK)), 1e-9);
  EXPECT_NEAR(tile->p, studentTwoSidedP(4.0, kK), 1e-12);
  EXPECT_FALSE(tile->rejected);
  EXPECT_EQ(one.rejected, 0);
  // The whole dark tile at 0.5: a deterministic region that differs everywhere is a bias, and is found.
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) set(x, y, 0.5f);
  const StatisticalReport all = statisticalValidate(port, port, &seeds, {}, {});
  EXPECT_TRUE(all.find("tile", "tile (0,0)-(8,8)")->rejected);
}

// Tiles of fewer than minRegionPixels valid pixels, and tiles whose golden variance sits in fewer than
// minEffectivePixels pixels, are not tested, and the report counts them by reason.
TEST(Statistics, RegionsWithoutTheirAssumptionsAreNotTested) {
  std::mt19937 rng(3);
  const Image stats = seedStats(rng, 8);
  const Image port = raw(rng, 0, 0);
  StatisticalOptions o;
  o.tileSize = 2;  // 4 pixels a tile
  const StatisticalReport small = statisticalValidate(port, port, &stats, {}, o);
  EXPECT_EQ(small.untested.at("tile: too few valid pixels"), (kW / 2) * (kH / 2));
  for (const RegionTest& t : small.tests) EXPECT_NE(t.family, "tile");
  EXPECT_NE(statisticalReportText(small).find("not tested"), std::string::npos);
  // One pixel holding the variance of a 4x4 tile: its mean is that pixel's distribution, not a normal one.
  Image lumpy = stats;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) lumpy.at(x, y, lumpy.requireChannel(kSeedVarianceChannel)) = x + y == 0 ? 1.0f : 1e-6f;
  o.tileSize = 4;
  const StatisticalReport r = statisticalValidate(port, port, &lumpy, {}, o);
  ASSERT_TRUE(r.untested.count("tile: too few effective pixels"));
  EXPECT_EQ(r.find("tile", "tile (0,0)-(4,4)"), nullptr);
  int tiles = 0;
  for (const RegionTest& t : r.tests) tiles += t.family == "tile";
  EXPECT_GE(tiles + r.untested.at("tile: too few effective pixels"), (kW / 4) * (kH / 4));
  EXPECT_GT(tiles, (kW / 4) * (kH / 4) / 2);  // tiles of 16 pixels of similar variance are tested
}

// A stage mean against K = 3 seed means {1, 2, 3}: sd = 1, SE = √(1 + 1/3); t = (m − 2)/SE with 2 degrees of
// freedom, so a port mean of 2 + SE · t_{0.975, 2} has p = 0.05 exactly.
TEST(Statistics, StageMeanIsATTestOverTheSeedMeans) {
  std::mt19937 rng(5);
  const Image stats = seedStats(rng, 4);
  const Image port = raw(rng, 0, 0);
  const double se = std::sqrt(1 + 1.0 / 3), t975 = studentQuantile(0.975, 2);
  const StatisticalReport r =
      statisticalValidate(port, port, &stats, {}, {}, {StageMean{"final", 2 + se * t975, {1, 2, 3}}});
  const RegionTest* t = r.find("stage", "final");
  ASSERT_NE(t, nullptr);
  EXPECT_NEAR(t->se, se, 1e-12);
  EXPECT_EQ(t->dof, 2);
  EXPECT_NEAR(t->p, 0.05, 1e-9);
  EXPECT_NEAR(t->meanGolden, 2, 1e-15);
  // The stage test is in the Holm family but not part of indirect_raw's verdict.
  const StatisticalReport far = statisticalValidate(port, port, &stats, {}, {}, {StageMean{"final", 100, {1, 2, 3}}});
  EXPECT_TRUE(stageRejected(far, "final"));
  EXPECT_FALSE(indirectRawRejected(far));
  EXPECT_EQ(far.verdict, Verdict::Pass);
}

// The decisive properties, by simulation: (1) noise only: the family rejects in at most ~α of the trials;
// (2) a global bias of the stated size is found in ≥ 90 % of the trials; (3) a bias confined to one material,
// of the size stated for that material, likewise — although it is diluted in the image test.
TEST(Statistics, FamilyHasItsLevelAndItsStatedPower) {
  std::mt19937 rng(11);
  constexpr int kK = 8, kTrials = 300;
  const MaterialLabels materials = halves();
  int falseAlarms = 0, globalFound = 0, localFound = 0;
  double statedGlobal = 0, statedLeft = 0;
  for (int t = 0; t < kTrials; ++t) {
    const Image stats = seedStats(rng, kK);
    const StatisticalReport h0 = statisticalValidate(raw(rng, 0, 0), raw(rng, 0, 0), &stats, materials, {});
    falseAlarms += h0.rejected > 0;
    if (t == 0) {
      statedGlobal = h0.detectableGlobal;
      const RegionTest* left = h0.find("material", materials.names[materials.label[0]]);
      ASSERT_NE(left, nullptr);
      statedLeft = left->detectableRelative;
      std::printf("stated: global %.3f %%, left material %.3f %%, worst local %.3f %% (%s), median tile %.3f %%\n",
                  100 * statedGlobal, 100 * statedLeft, 100 * h0.detectableLocalWorst, h0.localWorstRegion.c_str(),
                  100 * h0.detectableTileMedian);
    }
    // The stated relative biases are of the region's golden mean; a relative bias of the whole image.
    globalFound +=
        statisticalValidate(raw(rng, statedGlobal, statedGlobal), raw(rng, 0, 0), &stats, materials, {}).rejected > 0;
    localFound += statisticalValidate(raw(rng, statedLeft, 0), raw(rng, 0, 0), &stats, materials, {}).rejected > 0;
  }
  std::printf("false alarms %d / %d, global bias found %d / %d, left-only bias found %d / %d\n", falseAlarms, kTrials,
              globalFound, kTrials, localFound, kTrials);
  // Binomial(300, ≤ 0.01): P(X > 9) < 1e-3. Binomial(300, ≥ 0.9): P(X < 255) < 1e-3 (mean 270, sd 5.2).
  EXPECT_LE(falseAlarms, 9);
  EXPECT_GE(globalFound, 255);
  EXPECT_GE(localFound, 255);
  EXPECT_GT(statedLeft, statedGlobal);  // a region has fewer pixels than the image
}

}  // namespace
}  // namespace rsmref::analysis
