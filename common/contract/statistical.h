#pragma once
// Statistical validation of a port whose random numbers differ from the golden's (`rsmref validate
// --statistical`, docs/port-contract.md §18).
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/validate.h"
#include "common/core/image.h"

namespace rsmref::analysis {

// Two-sided p-value of Student's t with nu degrees of freedom: I_{ν/(ν+t²)}(ν/2, 1/2).
double studentTwoSidedP(double t, double nu);
// Regularized incomplete beta I_x(a, b) (continued fraction, Numerical Recipes 6.4).
double regularizedIncompleteBeta(double x, double a, double b);

// ---- Pooled tests with power (issue 22, docs/port-contract.md §18) -------------------------------------------

// Standard normal distribution: Φ(z) = ½ erfc(−z/√2), and its quantile Φ⁻¹(p) for p in (0, 1) (Acklam's rational
// approximation, refined by one Halley step on erfc: within 1e-13 of the tables, 1e-12 relative in the tails).
double normalCdf(double z);
double normalQuantile(double p);
// Quantile of Student's t with nu degrees of freedom: the t with P(T ≤ t) = p (inverts studentTwoSidedP by
// bisection; p in (0, 1), nu > 0).
double studentQuantile(double p, double nu);
// The t with P(T > t) = tail, tail in (0, 0.5]: computed from the tail, so that tails below 1e-16 (where 1 − tail
// rounds to 1) keep their quantile.
double studentUpperQuantile(double tail, double nu);

// Power of the two-sided level-a z test against a true mean shift of `shift` standard errors, the normal
// approximation P = Φ(shift − z_{1−a/2}) + Φ(−shift − z_{1−a/2}) (Chow, Shao & Wang, "Sample Size
// Calculations in Clinical Research", 2nd ed. 2008, §3.1, one-sample test of a mean; Cohen 1988, ch. 2).
double zTestPower(double shift, double a);
// The same for a t test with nu degrees of freedom, approximated as the z test's with Student's t in place of
// the normal (Chow, Shao & Wang 2008, §3.1, where σ is estimated): P = F_ν(shift − t_{1−a/2,ν}) + F_ν(−shift −
// t_{1−a/2,ν}); nu ≥ 1e5 is zTestPower.
double tTestPower(double shift, double a, double nu);
// The smallest shift, in standard errors, that the two-sided level-a test detects with probability `power`: the
// root of tTestPower(x, a, nu) = power, ≈ t_{1−a/2,ν} + t_{power,ν} (the second term of the power is < 1e-3 there);
// 0 when power ≤ a (no shift is needed).
double detectableShift(double a, double power, double nu = std::numeric_limits<double>::infinity());

// Holm (1979) over a family of p-values: sort ascending, reject p_(k) while p_(k) ≤ α/(m − k) (k = 0-based rank);
// the family-wise error rate is at most α whatever the dependence between the tests.
struct HolmDecision {
  std::vector<uint8_t> rejected;  // per input p-value
  std::vector<double> threshold;  // the α/(m − k) each p was held against (0 when the step-down stopped before)
  int rejectedCount = 0;
};
HolmDecision holm(const std::vector<double>& p, double alpha);

// The golden side's estimator noise: K seeds of rsmref's own indirect_raw (`rsmref golden --seeds K`, file
// kGoldenSeedsFile) reduced to, per indirect pixel, the mean and the unbiased sample variance over the seeds of the
// luminance Y of E_ind: channels Y_mean, Y_var and mask (1 where every seed's mask is 1); header
// kAttrSeeds = the seeds, JSON array. Throws Error when fewer than 2 images or their sizes differ.
inline const std::string kGoldenSeedsFile = "indirect_raw_seeds.exr";
inline const std::string kSeedMeanChannel = "Y_mean";
inline const std::string kSeedVarianceChannel = "Y_var";
inline const std::string kAttrSeeds = "rsmref:seeds";
Image seedStatisticsImage(const std::vector<Image>& indirectRawSeeds, const std::vector<uint32_t>& seeds);
// The number of seeds of such an image (its kAttrSeeds), 0 when absent or not a JSON array of ≥ 2 numbers.
int seedCount(const Image& seedStatistics);

// One test of the family: is the mean of d = Y(port) − Y(golden) over a region's pixels 0?
//   with seeds (K ≥ 2): Y(golden) = Y_mean, and Var d(p) = σ²(p)(1 + 1/K) (the port's noise is taken to be the
//     estimator's: the same distribution with other random numbers), σ²(p) estimated under H0 from the K + 1
//     draws, ((K − 1) Y_var + K/(K + 1) d²)/K; the pixels' noise is independent (each pixel draws its own
//     pattern, §1, §5), so SE = √(Σ Var d)/n, t = mean(d)/SE with Satterthwaite's ν = (Σ v)² / Σ (v²/K)
//     degrees of freedom;
//   without seeds: the paired t-test, SE = sd(d)/√n, ν = n − 1.
// Two-sided p from Student's t. SE = 0: p = 1 when mean(d) = 0, else 0 (with seeds SE = 0 means d = 0).
struct RegionTest {
  std::string family;  // "image", "material", "depth", "tile"; "stage" for StageMean tests
  std::string name;
  int64_t n = 0;
  double meanPort = 0, meanGolden = 0, meanDiff = 0, se = 0, t = 0, dof = 0, p = 1;
  // The standard error and degrees of freedom from the golden side's noise alone (with seeds: (1 + 1/K) s²; the
  // test's se and dof also count the port's own deviation, estimated under H0), and the number of pixels that
  // carry the region's golden variance, (Σ v)² / Σ v².
  double seGolden = 0, dofGolden = 0, effectivePixels = 0;
  // The smallest |bias| of this region's mean (luminance units, and relative to meanGolden) that its test detects
  // with the report's power at the Bonferroni level α/m (Holm rejects at least what Bonferroni rejects, so this is
  // what the family is sure to find), and its power against a bias of 1 % of meanGolden at that level.
  double detectable = 0, detectableRelative = 0, powerAtOnePercent = 0;
  double holmThreshold = 0;
  bool rejected = false;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // tiles only
};

struct StatisticalOptions {
  double alpha = 0.01;  // family-wise, over every test below
  int tileSize = 8;
  int depthBands = 4;             // equal-count bands of the golden's depth
  int maxMaterials = 8;           // the most frequent albedos; the rest pooled as "other albedos"
  int minRegionPixels = 16;       // regions (tiles too) with fewer valid pixels are not tested
  double minEffectivePixels = 8;  // with seeds: regions whose golden variance sits in fewer pixels are not tested
  double power = 0.9;             // of the detectable-bias statement
};

struct StatisticalReport {
  StatisticalOptions options;
  int seeds = 0;                        // K of the golden side (0: paired tests)
  std::vector<RegionTest> tests;        // image, then materials, depth bands, tiles
  std::map<std::string, int> untested;  // "tile: too few valid pixels" → count (their assumptions do not hold)
  int rejected = 0;
  double bonferroniLevel = 0;  // α/m of the detectable-bias statement
  Verdict verdict = Verdict::Pass;
  // The statement of what the family can detect (relative to the region's golden mean; +inf when undefined):
  // global = the image test; local = the worst (largest) over the material and depth regions; tile = the median tile.
  double detectableGlobal = 0, detectableLocalWorst = 0, detectableTileMedian = 0;
  std::string localWorstRegion;
  const RegionTest* find(const std::string& family, const std::string& name) const;
};

// Per indirect pixel, a material label (≥ 0, < names.size()) or −1: which region of the "material" family the
// pixel belongs to. Empty: no material family.
struct MaterialLabels {
  std::vector<int> label;
  std::vector<std::string> names;
};
// Labels from the albedo the G-buffer stores at each indirect pixel's shading point (gbufferAlbedo[p] for indirect
// pixel p, -1 components where there is none): albedos equal to 1/256 are one material; the maxMaterials − 1
// most frequent with ≥ minRegionPixels pixels are regions of their own, the rest one region "other albedos".
MaterialLabels materialLabelsFromAlbedo(const std::vector<std::array<float, 3>>& gbufferAlbedo,
                                        const std::vector<uint8_t>& valid, const StatisticalOptions& o);

// The blurred and composed stages (indirect, final): their noise is correlated over the blur's footprint, so the
// per-pixel variance says nothing about their mean's. The golden side's K seeds give K image means m_k (mean
// luminance over the valid pixels, meanLuminance); under H0 the port's image mean has their distribution, so
// t = (m_port − mean m_k) / (sd(m_k) √(1 + 1/K)) has Student's t with K − 1 degrees of freedom.
struct StageMean {
  std::string stage;          // "indirect", "final"
  double port = 0;            // the port's image mean
  std::vector<double> seeds;  // the golden seeds' image means (≥ 2)
};
// Mean over the pixels whose mask is 1 of the luminance of triplet `base` (E_ind, final).
double meanLuminance(const Image& image, const std::string& base);

// The whole family on indirect_raw (and the stage means, tests of family "stage", which judge those stages): portRaw
// and goldenRaw are indirect_raw images (E_ind triplet, depth, mask); seedStats is seedStatisticsImage's output for the
// golden, or nullptr; materials may be empty. Holm over every test at options.alpha. Throws Error when the sizes
// differ.
StatisticalReport statisticalValidate(const Image& portRaw, const Image& goldenRaw, const Image* seedStats,
                                      const MaterialLabels& materials, const StatisticalOptions& o,
                                      const std::vector<StageMean>& stageMeans = {});
// Whether the report rejected a "stage" test of that stage; and whether it rejected any test of indirect_raw.
bool stageRejected(const StatisticalReport& r, const std::string& stage);
bool indirectRawRejected(const StatisticalReport& r);

nlohmann::json statisticalReportJson(const StatisticalReport& r);
// The lines validate prints: the region tests (tiles summarised) and the detectable-bias statement.
std::string statisticalReportText(const StatisticalReport& r);

}  // namespace rsmref::analysis
