// The validator's building blocks on hand-made images: each per-pixel error definition, idiff-style judging,
// blame, Student's t p-values against tabulated values, and the false-alarm rate of the --statistical tests.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "common/analysis/compare.h"
#include "common/contract/stages.h"
#include "common/contract/statistical.h"
#include "common/contract/thresholds.h"
#include "common/contract/validate.h"
#include "common/core/image.h"

namespace rsmref::analysis {
namespace {

Image image(int w, int h, std::vector<std::string> ch, float fill) {
  Image img(w, h, ch);
  std::fill(img.pixels.begin(), img.pixels.end(), fill);
  return img;
}

MetricSpec spec(const std::string& name, MetricKind kind, std::vector<std::string> ch, double warn, double fail) {
  MetricSpec m{name, kind, std::move(ch), "", {}};
  m.defaults.warn = warn;
  m.defaults.fail = fail;
  return m;
}

TEST(ValidateMetrics, EachErrorDefinition) {
  Image a = image(2, 1, {"N.X", "N.Y", "N.Z", "mask"}, 0.0f), b = a;
  for (Image* im : {&a, &b}) im->at(0, 0, 3) = im->at(1, 0, 3) = 1.0f;
  a.at(0, 0, 2) = 1.0f;  // +z
  b.at(0, 0, 0) = 1.0f;  // +x: 90°
  a.at(1, 0, 2) = 2.0f;  // +z, length 2
  b.at(1, 0, 2) = 1.0f;  // +z, length 1
  const auto angle = spec("normal", MetricKind::Angle, {"N.X", "N.Y", "N.Z"}, 1, 10);
  MetricResult r = evaluateMetric(a, b, angle, angle.defaults);
  EXPECT_NEAR(r.error[0], 90.0, 1e-9);
  EXPECT_NEAR(r.error[1], 0.0, 1e-12);
  EXPECT_EQ(r.worstX, 0);
  const auto len = spec("normal_length", MetricKind::Length, {"N.X", "N.Y", "N.Z"}, 1e-3, 1e-2);
  r = evaluateMetric(a, b, len, len.defaults);
  EXPECT_NEAR(r.error[0], 0.0, 1e-12);
  EXPECT_NEAR(r.error[1], 1.0, 1e-12);
  const auto euclid = spec("position", MetricKind::Euclid, {"N.X", "N.Y", "N.Z"}, 1e-3, 1e-2);
  r = evaluateMetric(a, b, euclid, euclid.defaults);
  EXPECT_NEAR(r.error[0], std::sqrt(2.0), 1e-7);

  // Relative error with the floor f · max|b|: b = (100, 0.01), a = b + 0.001.
  Image p = image(2, 1, {"flux.R", "mask"}, 1.0f), q = p;
  q.at(0, 0, 0) = 100.0f;
  q.at(1, 0, 0) = 0.01f;
  p.at(0, 0, 0) = 100.5f;
  p.at(1, 0, 0) = 0.02f;
  const auto rel = spec("flux", MetricKind::Relative, {"flux.R"}, 1e-3, 1e-2);
  r = evaluateMetric(p, q, rel, rel.defaults);
  EXPECT_NEAR(r.error[0], 0.005, 1e-9);
  EXPECT_NEAR(r.error[1], (0.02f - 0.01f) / (kRelativeFloorFraction * 100.0), 1e-6);  // not 1.0: the floor holds

  // Coverage counts mask disagreements over every pixel; the other metrics skip pixels invalid in either.
  p.at(1, 0, 1) = 0.0f;
  const auto cov = spec("coverage", MetricKind::Coverage, {"mask"}, 0.5, 0.5);
  r = evaluateMetric(p, q, cov, cov.defaults);
  EXPECT_EQ(r.failPixels, 1);
  r = evaluateMetric(p, q, rel, rel.defaults);
  EXPECT_EQ(r.pixels, 1);
}

TEST(ValidateMetrics, JudgeFollowsIdiff) {
  MetricResult m;
  m.pixels = 1000;
  m.thresholds.warn = 1;
  m.thresholds.fail = 2;
  m.thresholds.failPercent = 1.0;  // 10 pixels
  m.failPixels = 10;
  m.warnPixels = 10;
  m.worst = 3;
  EXPECT_EQ(judge(m), Verdict::Warn);  // 10 ≤ 1 % of 1000: tolerated, but reported
  m.failPixels = 11;
  m.warnPixels = 11;
  EXPECT_EQ(judge(m), Verdict::Fail);
  m.thresholds.allowFailures = 11;
  EXPECT_EQ(judge(m), Verdict::Warn);  // allowfailures: both conditions must hold to fail
  m.thresholds.hardFail = 2.5;
  EXPECT_EQ(judge(m), Verdict::Fail);  // one pixel over the hard bound
  m = MetricResult{};
  m.pixels = 100;
  m.thresholds.warn = 1;
  m.thresholds.fail = 2;
  m.warnPixels = 1;
  EXPECT_EQ(judge(m), Verdict::Warn);
  m.thresholds.warnPercent = 1;
  EXPECT_EQ(judge(m), Verdict::Pass);
}

// §17, fp16 storage: a float that lies on the midpoint of two halves stores as either, so two correct fp16 stores
// differ by one half ulp; the metric reduces each channel's difference by halfUlp of the larger magnitude.
TEST(ValidateMetrics, HalfStorageForgivesOneHalfUlpPerChannel) {
  EXPECT_EQ(halfUlp(1.0), std::ldexp(1.0, -10));
  EXPECT_EQ(halfUlp(1.999), std::ldexp(1.0, -10));
  EXPECT_EQ(halfUlp(-0.75), std::ldexp(1.0, -11));
  EXPECT_EQ(halfUlp(2.0), std::ldexp(1.0, -9));
  EXPECT_EQ(halfUlp(1e-6), std::ldexp(1.0, -24));  // subnormal halves: fixed spacing 2^-24
  EXPECT_EQ(halfUlp(65504.0), 32.0);
  EXPECT_EQ(halfUlp(1e9), 32.0);  // beyond the largest half (stored as inf): its spacing
  // Two neighbouring halves are one ulp apart, by the definition of the spacing.
  for (float v : {0.3f, 1.0f, 1.7f, 3.1f, 700.0f}) {
    const float h = quantizeHalf(v);
    EXPECT_EQ(quantizeHalf(h + float(halfUlp(h))) - h, float(halfUlp(h))) << v;
  }
  Image a = image(3, 1, {"P.X", "P.Y", "P.Z", "depth", "mask"}, 1.0f), b = a;
  const float u = float(halfUlp(1.5));
  a.at(0, 0, 0) = 1.5f;
  b.at(0, 0, 0) = 1.5f + u;  // one ulp: forgiven
  a.at(1, 0, 0) = 1.5f;
  b.at(1, 0, 0) = 1.5f + 3 * u;  // three: two remain
  a.at(2, 0, 3) = 1.5f;
  b.at(2, 0, 3) = 1.5f + 2 * u;  // depth (Abs): one remains
  const auto pos = spec("position", MetricKind::Euclid, {"P.X", "P.Y", "P.Z"}, 1e-4, 1e-2);
  const auto depth = spec("depth", MetricKind::Abs, {"depth"}, 1e-4, 1e-2);
  MetricResult r = evaluateMetric(a, b, pos, pos.defaults, true);
  EXPECT_EQ(r.error[0], 0.0);
  EXPECT_NEAR(r.error[1], 2 * u, 1e-12);
  EXPECT_GT(evaluateMetric(a, b, pos, pos.defaults, false).error[0], 0.0);
  EXPECT_NEAR(evaluateMetric(a, b, depth, depth.defaults, true).error[2], u, 1e-12);
}

// §17, the replay: pixels where the port matches its replay but not the golden are upstream. They count toward
// the failure allowance and never toward a warning; pixels where the port differs from its replay do both.
TEST(ValidateMetrics, UpstreamPixelsCountTowardFailureNotWarning) {
  Image port = image(10, 10, {"E.R", "mask"}, 1.0f), golden = port, replay = port;
  const auto m = spec("decisions", MetricKind::Relative, {"E.R"}, 1e-3, 1e-3);
  auto withAllowance = [&] {
    Thresholds t = m.defaults;
    t.failPercent = 5.0;  // 5 of 100 pixels
    return t;
  }();
  for (int x = 0; x < 4; ++x) {  // 4 pixels inherited: port and replay agree, the golden not
    port.at(x, 0, 0) = replay.at(x, 0, 0) = 1.1f;
  }
  MetricResult g = evaluateMetric(port, golden, m, withAllowance);
  const MetricResult r = evaluateMetric(port, replay, m, withAllowance);
  EXPECT_EQ(g.verdict, Verdict::Warn);  // without the replay: 4 failing pixels warn
  attributeUpstream(g, r);
  EXPECT_EQ(g.upstreamWarnPixels, 4);
  EXPECT_EQ(g.upstreamFailPixels, 4);
  EXPECT_EQ(g.verdict, Verdict::Pass);
  EXPECT_EQ(r.verdict, Verdict::Pass);
  // One pixel of the port's own: the port warns against the golden and its replay.
  port.at(5, 5, 0) = 1.2f;
  g = evaluateMetric(port, golden, m, withAllowance);
  attributeUpstream(g, evaluateMetric(port, replay, m, withAllowance));
  EXPECT_EQ(g.upstreamFailPixels, 4);
  EXPECT_EQ(g.verdict, Verdict::Warn);
  // Upstream beyond the allowance fails: a bias that every earlier stage kept within its tolerance still adds up.
  for (int x = 0; x < 10; ++x) port.at(x, 1, 0) = replay.at(x, 1, 0) = 1.1f;
  port.at(5, 5, 0) = 1.0f;
  g = evaluateMetric(port, golden, m, withAllowance);
  attributeUpstream(g, evaluateMetric(port, replay, m, withAllowance));
  EXPECT_EQ(g.upstreamFailPixels, 14);
  EXPECT_EQ(g.failPixels, 14);
  EXPECT_EQ(g.verdict, Verdict::Fail);
}

// §17, rasterization edges: a pixel on a geometric edge of the golden may show the other surface in a correct
// port (subpixel snapping); such pixels count toward the failure allowance, not toward a warning.
TEST(ValidateMetrics, RasterEdgesAreWhereTheGoldenChangesSurface) {
  // 8 × 4: left half a floor (normal +y, depth 2), right half a wall (normal +x, depth 2.5); row 3 has no surface
  // in columns 0–1; one penumbra pixel at (7, 0) (it and its neighbours are edge pixels).
  Image g = image(8, 4, {"N.X", "N.Y", "N.Z", "depth", "shadow", "mask"}, 0.0f);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) {
      const bool wall = x >= 4;
      g.at(x, y, wall ? 0 : 1) = 1.0f;
      g.at(x, y, 3) = wall ? 2.5f : 2.0f;
      g.at(x, y, 5) = (y == 3 && x < 2) ? 0.0f : 1.0f;
    }
  g.at(7, 0, 4) = 0.5f;
  const std::vector<uint8_t> e = rasterEdgePixels(g);
  auto at = [&](int x, int y) { return e[static_cast<size_t>(y) * 8 + x] != 0; };
  EXPECT_TRUE(at(3, 1) && at(4, 1));  // the crease: normal and depth change
  EXPECT_FALSE(at(2, 1) || at(5, 1) || at(6, 2));
  EXPECT_TRUE(at(0, 2) && at(2, 2) && at(1, 3));              // next to the hole
  EXPECT_TRUE(at(7, 0) && at(6, 0) && at(6, 1) && at(7, 1));  // around the penumbra pixel
  EXPECT_FALSE(at(5, 0) || at(7, 3) || at(0, 0));
  // A port that shows the floor at one crease pixel: a warning without the edge rule, a pass with it; ten
  // off-edge pixels wrong still fail.
  Image port = g;
  port.at(4, 1, 0) = 0.0f;
  port.at(4, 1, 1) = 1.0f;
  StageSpec stage{"gbuffer", {spec("normal", MetricKind::Angle, {"N.X", "N.Y", "N.Z"}, 0.05, 0.5)}};
  stage.metrics[0].defaults.failPercent = 10.0;
  StageResult r = compareStage(port, g, stage, ThresholdTable{});
  EXPECT_EQ(r.verdict, Verdict::Warn);
  excuseEdgePixels(r, e);
  EXPECT_EQ(r.metrics[0].edgeFailPixels, 1);
  EXPECT_EQ(r.verdict, Verdict::Pass);
  for (int x = 5; x < 8; ++x)
    for (int y = 0; y < 3; ++y) port.at(x, y, 2) = 0.5f;  // nine wall pixels tilted, five of them on no edge
  r = compareStage(port, g, stage, ThresholdTable{});
  excuseEdgePixels(r, e);
  EXPECT_EQ(r.metrics[0].failPixels, 10);
  EXPECT_EQ(r.verdict, Verdict::Fail);
}

TEST(ValidateMetrics, BlameMarksEveryLaterStage) {
  std::vector<StageResult> s(4);
  s[0].name = "rsm";
  s[0].verdict = Verdict::Warn;
  s[1].name = "gbuffer";
  s[1].verdict = Verdict::Fail;
  s[2].name = "indirect_raw";
  s[2].verdict = Verdict::Pass;
  s[3].name = "indirect";
  s[3].verdict = Verdict::Fail;
  EXPECT_EQ(assignBlame(s), "gbuffer");
  EXPECT_EQ(s[0].downstreamOf, "");
  EXPECT_EQ(s[1].downstreamOf, "");
  EXPECT_EQ(s[2].downstreamOf, "gbuffer");
  EXPECT_EQ(s[3].downstreamOf, "gbuffer");
  EXPECT_EQ(exitCodeFor(s), 2);
}

TEST(ValidateMetrics, SizeAndChannelMismatchesThrow) {
  const Image a = image(4, 4, {"E_ind.R", "E_ind.G", "E_ind.B", "mask"}, 1.0f);
  const Image b = image(4, 2, {"E_ind.R", "E_ind.G", "E_ind.B", "mask"}, 1.0f);
  const Image c = image(4, 4, {"E_ind.R", "mask"}, 1.0f);
  const StageSpec& indirect = *findStage("indirect");
  EXPECT_THROW(checkStageComparable(a, "a", b, "b", indirect), MismatchError);
  EXPECT_THROW(checkStageComparable(c, "c", a, "a", indirect), MismatchError);
  EXPECT_NO_THROW(checkStageComparable(a, "a", a, "a", indirect));
}

TEST(ValidateStatistics, StudentTMatchesTables) {
  // Two-sided p-values: t_{0.975, 10} = 2.228139 (p = 0.05), t_{0.995, 20} = 2.845340 (p = 0.01), t_{0.975, 30}
  // = 2.042272, t = 1.959964 with ν → ∞ is the normal's 0.05.
  EXPECT_NEAR(studentTwoSidedP(2.228139, 10), 0.05, 1e-6);
  EXPECT_NEAR(studentTwoSidedP(2.845340, 20), 0.01, 1e-6);
  EXPECT_NEAR(studentTwoSidedP(2.042272, 30), 0.05, 1e-6);
  EXPECT_NEAR(studentTwoSidedP(1.959964, 1e7), 0.05, 1e-5);
  EXPECT_NEAR(studentTwoSidedP(0.0, 5), 1.0, 1e-12);
  EXPECT_NEAR(studentTwoSidedP(1.0, 1), 0.5, 1e-9);  // Cauchy: P(|T| > 1) = 1/2
}

// Noise-only ports: the family-wise false-alarm rate over 64 tiles of 64 pixels stays at or below α = 0.01
// (Holm), and a bias of a quarter of the per-pixel noise σ per tile is found nearly always.
TEST(ValidateStatistics, FalseAlarmRateIsControlledOverAllTiles) {
  constexpr int kTrials = 1000, kSize = 64;
  std::mt19937 rng(12345);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  const std::vector<std::string> ch = {"E_ind.R", "E_ind.G", "E_ind.B", "mask"};
  auto noisy = [&](float bias) {
    Image img = image(kSize, kSize, ch, 1.0f);
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const float v = 10.0f + bias + noise(rng);
        for (int c = 0; c < 3; ++c) img.at(x, y, c) = v;
      }
    return img;
  };
  int falseAlarms = 0, detections = 0;
  for (int t = 0; t < kTrials; ++t) {
    const Image golden = noisy(0.0f);
    if (statisticalValidate(noisy(0.0f), golden, nullptr, {}, {}).rejected > 0) ++falseAlarms;
    if (t < 100 && statisticalValidate(noisy(0.5f), golden, nullptr, {}, {}).rejected > 0) ++detections;
  }
  // Binomial(1000, ≤ 0.01): mean ≤ 10; P(X > 22) < 1e-3. And the test does reject sometimes (it is not vacuous).
  std::printf("false alarms %d / %d trials (alpha 0.01 over the image and 64 tiles), detections %d / 100\n",
              falseAlarms, kTrials, detections);
  EXPECT_LE(falseAlarms, 22);
  EXPECT_GE(falseAlarms, 1);
  EXPECT_GE(detections, 95);
}

TEST(ValidateThresholds, OverridesAndBadFiles) {
  ThresholdTable t = thresholdTable();
  applyThresholdOverrides(t, nlohmann::json::parse(R"({"rsm": {"flux": {"fail": 0.5, "hardfail": "inf"}}})"), "t.json");
  EXPECT_EQ(t["rsm"]["flux"].fail, 0.5);
  EXPECT_TRUE(std::isinf(t["rsm"]["flux"].hardFail));
  EXPECT_THROW(applyThresholdOverrides(t, nlohmann::json::parse(R"({"rsmx": {}})"), "t.json"), InputError);
  EXPECT_THROW(applyThresholdOverrides(t, nlohmann::json::parse(R"({"rsm": {"fluxx": {}}})"), "t.json"), InputError);
  EXPECT_THROW(applyThresholdOverrides(t, nlohmann::json::parse(R"({"rsm": {"flux": {"fial": 1}}})"), "t.json"),
               InputError);
}

}  // namespace
}  // namespace rsmref::analysis
