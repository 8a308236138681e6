#include <glm/gtc/constants.hpp>

#include "common/contract/statistical.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>

#include "common/analysis/metrics.h"
#include "common/core/channels.h"
#include "common/core/error.h"

namespace rsmref::analysis {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(v > 0 ? "inf" : "-inf"); }
}  // namespace

double regularizedIncompleteBeta(double x, double a, double b) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double lnFront = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  // The continued fraction converges fast for x < (a + 1)/(a + b + 2); use the symmetry otherwise.
  auto cf = [](double x, double a, double b) {
    constexpr double kTiny = 1e-300, kEps = 1e-15;
    double c = 1, d = 1 - (a + b) * x / (a + 1);
    if (std::fabs(d) < kTiny) d = kTiny;
    d = 1 / d;
    double h = d;
    for (int m = 1; m <= 100000; ++m) {  // O(√max(a, b)) terms: ν = 1e9 needs ~2e4
      const int m2 = 2 * m;
      double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
      d = 1 + aa * d;
      if (std::fabs(d) < kTiny) d = kTiny;
      c = 1 + aa / c;
      if (std::fabs(c) < kTiny) c = kTiny;
      d = 1 / d;
      h *= d * c;
      aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
      d = 1 + aa * d;
      if (std::fabs(d) < kTiny) d = kTiny;
      c = 1 + aa / c;
      if (std::fabs(c) < kTiny) c = kTiny;
      d = 1 / d;
      const double del = d * c;
      h *= del;
      if (std::fabs(del - 1) < kEps) break;
    }
    return h;
  };
  if (x < (a + 1) / (a + b + 2)) return std::exp(lnFront) * cf(x, a, b) / a;
  return 1 - std::exp(lnFront) * cf(1 - x, b, a) / b;
}

double studentTwoSidedP(double t, double nu) {
  if (std::isnan(t)) return 1;
  if (std::isinf(t)) return 0;
  return regularizedIncompleteBeta(nu / (nu + t * t), nu / 2, 0.5);
}

double normalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

double normalQuantile(double p) {
  if (!(p > 0 && p < 1)) throw Error("normalQuantile: p = " + std::to_string(p) + " is not in (0, 1)");
  // Acklam (2003): rational approximations in the centre and the tails (relative error 1.15e-9).
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                                 1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                 6.680131188771972e+01, -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                 -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                 3.754408661907416e+00};
  constexpr double pLow = 0.02425;
  double x;
  if (p < pLow || p > 1 - pLow) {
    const double q = std::sqrt(-2 * std::log(p < pLow ? p : 1 - p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    if (p > 1 - pLow) x = -x;
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  // One Halley step on Φ(x) − p (Acklam's refinement) brings it to full double precision.
  const double e = normalCdf(x) - p;
  const double u = e * std::sqrt(2 * glm::pi<double>()) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

double studentQuantile(double p, double nu) {
  if (!(p > 0 && p < 1) || !(nu > 0)) throw Error("studentQuantile: needs p in (0, 1) and nu > 0");
  if (p == 0.5) return 0;
  const double t = studentUpperQuantile(p > 0.5 ? 1 - p : p, nu);
  return p > 0.5 ? t : -t;
}

double studentUpperQuantile(double tail, double nu) {
  if (!(tail > 0 && tail <= 0.5) || !(nu > 0)) throw Error("studentUpperQuantile: needs tail in (0, 0.5] and nu > 0");
  const double twoSided = 2 * tail;  // P(|T| > t) of the wanted t
  double lo = 0, hi = 1;
  while (studentTwoSidedP(hi, nu) > twoSided && hi < 1e300) hi *= 2;
  for (int i = 0; i < 400 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (studentTwoSidedP(mid, nu) > twoSided ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double zTestPower(double shift, double a) {
  const double z = -normalQuantile(a / 2);
  return normalCdf(shift - z) + normalCdf(-shift - z);
}

namespace {
// Beyond this, Student's t is taken as the normal: t_{p,ν} − z_p ≈ (z³ + z)/(4ν) < 1e-4 relative for the levels
// used here (A&S 26.7.5), and the incomplete beta would cost O(√ν) terms per evaluation.
constexpr double kNormalDof = 1e5;
double studentCdf(double t, double nu) {
  const double tail = 0.5 * studentTwoSidedP(std::fabs(t), nu);
  return t >= 0 ? 1 - tail : tail;
}
// t_{1−a/2,ν} from the upper tail a/2 itself: 1 − a/2 rounds to 1 for a below about 1e-16 (issue 35: --alpha 1e-17).
double criticalValue(double a, double nu) {
  return nu < kNormalDof ? studentUpperQuantile(a / 2, nu) : -normalQuantile(a / 2);
}
double powerAt(double shift, double critical, double nu) {
  if (!(nu < kNormalDof)) return normalCdf(shift - critical) + normalCdf(-shift - critical);
  return studentCdf(shift - critical, nu) + studentCdf(-shift - critical, nu);
}
}  // namespace

double tTestPower(double shift, double a, double nu) { return powerAt(shift, criticalValue(a, nu), nu); }

double detectableShift(double a, double power, double nu) {
  if (!(a > 0 && a < 1 && power > 0 && power < 1)) throw Error("detectableShift: needs alpha and power in (0, 1)");
  if (power <= a) return 0;  // the power at no shift at all is a
  const double critical = criticalValue(a, nu);
  const double upper = nu < kNormalDof ? studentQuantile(power, nu) : normalQuantile(power);
  double lo = 0, hi = critical + upper + 1;
  for (int i = 0; i < 200 && hi - lo > 1e-9 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (powerAt(mid, critical, nu) < power ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

HolmDecision holm(const std::vector<double>& p, double alpha) {
  HolmDecision h;
  h.rejected.assign(p.size(), 0);
  h.threshold.assign(p.size(), 0.0);
  std::vector<size_t> order(p.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  const size_t m = p.size();
  for (size_t k = 0; k < m; ++k) {
    const size_t i = order[k];
    h.threshold[i] = alpha / static_cast<double>(m - k);
    if (!(p[i] <= h.threshold[i])) break;
    h.rejected[i] = 1;
    ++h.rejectedCount;
  }
  return h;
}

namespace {

std::vector<double> luminanceOf(const Image& image) {
  const auto names = channels::rgb(channels::kIndirect);
  return pixelScalar(image, ChannelSet{{names[0], names[1], names[2]}, true});
}

}  // namespace

Image seedStatisticsImage(const std::vector<Image>& indirectRawSeeds, const std::vector<uint32_t>& seeds) {
  if (indirectRawSeeds.size() < 2 || seeds.size() != indirectRawSeeds.size())
    throw Error("seed statistics need at least 2 seeds, one image each");
  const Image& first = indirectRawSeeds.front();
  const size_t n = static_cast<size_t>(first.width) * first.height;
  std::vector<double> sum(n, 0.0), sum2(n, 0.0);
  std::vector<float> mask(n, 1.0f);
  std::vector<std::vector<double>> ys;
  for (const Image& img : indirectRawSeeds) {
    if (img.width != first.width || img.height != first.height) throw Error("seed images differ in size");
    ys.push_back(luminanceOf(img));
    const std::vector<float> m = img.plane(channels::kMask);
    for (size_t p = 0; p < n; ++p)
      if (!(m[p] >= 0.5f)) mask[p] = 0.0f;
  }
  const double k = static_cast<double>(ys.size());
  Image out(first.width, first.height, {kSeedMeanChannel, kSeedVarianceChannel, channels::kMask});
  for (size_t p = 0; p < n; ++p) {
    double mean = 0;
    for (const auto& y : ys) mean += y[p];
    mean /= k;
    double ss = 0;
    for (const auto& y : ys) ss += (y[p] - mean) * (y[p] - mean);
    out.pixels[p * 3 + 0] = static_cast<float>(mean);
    out.pixels[p * 3 + 1] = static_cast<float>(ss / (k - 1));
    out.pixels[p * 3 + 2] = mask[p];
  }
  out.strings[kAttrSeeds] = nlohmann::json(seeds).dump();
  return out;
}

int seedCount(const Image& seedStatistics) {
  auto it = seedStatistics.strings.find(kAttrSeeds);
  if (it == seedStatistics.strings.end()) return 0;
  const nlohmann::json j = nlohmann::json::parse(it->second, nullptr, false);
  if (!j.is_array() || j.size() < 2) return 0;
  for (const auto& v : j)
    if (!v.is_number_unsigned()) return 0;
  return static_cast<int>(j.size());
}

const RegionTest* StatisticalReport::find(const std::string& family, const std::string& name) const {
  for (const RegionTest& t : tests)
    if (t.family == family && t.name == name) return &t;
  return nullptr;
}

MaterialLabels materialLabelsFromAlbedo(const std::vector<std::array<float, 3>>& gbufferAlbedo,
                                        const std::vector<uint8_t>& valid, const StatisticalOptions& o) {
  MaterialLabels m;
  std::map<std::array<int, 3>, int64_t> count;
  auto key = [](const std::array<float, 3>& a) {
    return std::array<int, 3>{static_cast<int>(std::lround(a[0] * 256)), static_cast<int>(std::lround(a[1] * 256)),
                              static_cast<int>(std::lround(a[2] * 256))};
  };
  for (size_t p = 0; p < gbufferAlbedo.size(); ++p)
    if (valid[p]) ++count[key(gbufferAlbedo[p])];
  std::vector<std::pair<std::array<int, 3>, int64_t>> byCount(count.begin(), count.end());
  std::stable_sort(byCount.begin(), byCount.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::map<std::array<int, 3>, int> labelOf;
  for (const auto& [k, c] : byCount) {
    if (c < o.minRegionPixels || static_cast<int>(m.names.size()) >= o.maxMaterials - 1) break;
    labelOf[k] = static_cast<int>(m.names.size());
    char buf[64];
    std::snprintf(buf, sizeof buf, "albedo %.3f,%.3f,%.3f", k[0] / 256.0, k[1] / 256.0, k[2] / 256.0);
    m.names.push_back(buf);
  }
  const int other = static_cast<int>(m.names.size());
  int64_t others = 0;
  m.label.assign(gbufferAlbedo.size(), -1);
  for (size_t p = 0; p < gbufferAlbedo.size(); ++p) {
    if (!valid[p]) continue;
    auto it = labelOf.find(key(gbufferAlbedo[p]));
    m.label[p] = it != labelOf.end() ? it->second : other;
    if (it == labelOf.end()) ++others;
  }
  if (others >= o.minRegionPixels) {
    m.names.push_back("other albedos");
  } else {
    for (int& l : m.label)
      if (l == other) l = -1;
  }
  if (m.names.size() < 2) return {};  // one material is the image test again
  return m;
}

namespace {

// t = meanDiff / se and its two-sided p with r.dof degrees of freedom; with se = 0 the difference is exact:
// p = 1 when it is 0, else 0.
void setTestStatistic(RegionTest& r) {
  if (r.se > 0) {
    r.t = r.meanDiff / r.se;
    r.p = studentTwoSidedP(r.t, r.dof);
  } else {
    r.t = r.meanDiff == 0 ? 0 : (r.meanDiff > 0 ? kInf : -kInf);
    r.p = r.meanDiff == 0 ? 1 : 0;
  }
}

// Satterthwaite's degrees of freedom of Σ v when each v has dofEach: (Σ v)² / Σ (v² / dofEach); fallback when
// every v is 0.
double satterthwaite(double sumV, double sumV2, double dofEach, double fallback) {
  return sumV2 > 0 ? sumV * sumV / (sumV2 / dofEach) : fallback;
}

// The mean test of d over the pixels where in(p) holds (RegionTest's definitions). seedVar: the golden seeds'
// per-pixel variance s²(p) (nullptr: paired differences).
RegionTest regionTest(const std::vector<double>& yPort, const std::vector<double>& yGolden,
                      const std::vector<double>* seedVar, int seeds, const std::function<bool(size_t)>& in) {
  RegionTest r;
  const double k = seeds;
  double sp = 0, sg = 0, sv = 0, sv2 = 0, sg2 = 0, sgv = 0;
  for (size_t p = 0; p < yPort.size(); ++p) {
    if (!in(p)) continue;
    ++r.n;
    sp += yPort[p];
    sg += yGolden[p];
    if (!seedVar) continue;
    // The golden seeds' variance alone (the power statement), and the variance of d estimated under H0 from the
    // K + 1 draws, the port's among them: the sample variance of K values s² (K − 1 degrees of freedom) with one
    // more at distance d from their mean is ((K − 1) s² + K/(K + 1) d²)/K, K degrees of freedom. Estimated under
    // the null (a score test rather than a Wald test), it keeps the test's level where K seeds cannot estimate
    // s²: a pixel whose K seeds agree (s² = 0, a rare contribution unseen) but whose port value differs no longer
    // gives SE = 0 and p = 0, and one pixel moves t by at most √K (issue 35).
    const double d = yPort[p] - yGolden[p];
    const double vGolden = (1 + 1 / k) * (*seedVar)[p];
    const double vNull = (1 + 1 / k) * ((k - 1) * (*seedVar)[p] + k / (k + 1) * d * d) / k;
    sv += vNull;
    sv2 += vNull * vNull;
    sg2 += vGolden;
    sgv += vGolden * vGolden;
  }
  if (r.n < 2) return r;
  const double n = static_cast<double>(r.n);
  r.meanPort = sp / n;
  r.meanGolden = sg / n;
  r.meanDiff = r.meanPort - r.meanGolden;
  if (seedVar) {
    r.se = std::sqrt(sv) / n;
    r.dof = satterthwaite(sv, sv2, k, n);
    r.seGolden = std::sqrt(sg2) / n;
    r.dofGolden = satterthwaite(sg2, sgv, k - 1, n);
    r.effectivePixels = sgv > 0 ? sg2 * sg2 / sgv : 0;
  } else {
    double ss = 0;
    for (size_t p = 0; p < yPort.size(); ++p)
      if (in(p)) {
        const double d = (yPort[p] - yGolden[p]) - r.meanDiff;
        ss += d * d;
      }
    r.se = r.seGolden = std::sqrt(ss / (n - 1)) / std::sqrt(n);
    r.dof = r.dofGolden = n - 1;
    r.effectivePixels = n;
  }
  setTestStatistic(r);
  return r;
}

// Depth bands of equal pixel count (by the golden's depth, ties by pixel order): band of each valid pixel.
std::vector<int> depthBands(const std::vector<float>& depth, const std::vector<uint8_t>& valid, int bands,
                            std::vector<std::string>& names) {
  std::vector<size_t> order;
  for (size_t p = 0; p < depth.size(); ++p)
    if (valid[p]) order.push_back(p);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return depth[a] < depth[b]; });
  std::vector<int> band(depth.size(), -1);
  const size_t n = order.size();
  for (int b = 0; b < bands && n > 0; ++b) {
    const size_t lo = n * b / bands, hi = n * (b + 1) / bands;
    if (hi <= lo) continue;
    for (size_t k = lo; k < hi; ++k) band[order[k]] = b;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g-%.3g", depth[order[lo]], depth[order[hi - 1]]);
    names.push_back(buf);
  }
  return band;
}

// From the golden side's noise alone (seGolden, dofGolden): what the test can see does not depend on the port.
void addPowerStatement(RegionTest& t, double level, double power) {
  const double shift = detectableShift(level, power, t.dofGolden);
  t.detectable = shift * t.seGolden;
  t.detectableRelative = t.meanGolden > 0 ? t.detectable / t.meanGolden : kInf;
  t.powerAtOnePercent =
      t.seGolden > 0 ? tTestPower(0.01 * std::fabs(t.meanGolden) / t.seGolden, level, t.dofGolden) : 1.0;
}

RegionTest stageMeanTest(const StageMean& s) {
  RegionTest r;
  r.family = "stage";
  r.name = s.stage;
  r.n = static_cast<int64_t>(s.seeds.size());
  if (r.n < 2) throw Error("statistical validation: the stage mean of " + s.stage + " needs at least 2 seeds");
  const double k = static_cast<double>(r.n);
  for (double m : s.seeds) r.meanGolden += m / k;
  double ss = 0;
  for (double m : s.seeds) ss += (m - r.meanGolden) * (m - r.meanGolden);
  r.meanPort = s.port;
  r.meanDiff = r.meanPort - r.meanGolden;
  r.se = r.seGolden = std::sqrt(ss / (k - 1)) * std::sqrt(1 + 1 / k);
  r.dof = r.dofGolden = k - 1;
  setTestStatistic(r);
  return r;
}

}  // namespace

double meanLuminance(const Image& image, const std::string& base) {
  const auto names = channels::rgb(base);
  const std::vector<double> y = pixelScalar(image, ChannelSet{{names[0], names[1], names[2]}, true});
  const std::vector<uint8_t> valid = validityMask(image, image, channels::kMask);
  double s = 0;
  int64_t n = 0;
  for (size_t p = 0; p < y.size(); ++p)
    if (valid[p]) {
      s += y[p];
      ++n;
    }
  return n > 0 ? s / static_cast<double>(n) : 0.0;
}

bool stageRejected(const StatisticalReport& r, const std::string& stage) {
  for (const RegionTest& t : r.tests)
    if (t.family == "stage" && t.name == stage && t.rejected) return true;
  return false;
}

bool indirectRawRejected(const StatisticalReport& r) {
  for (const RegionTest& t : r.tests)
    if (t.family != "stage" && t.rejected) return true;
  return false;
}

StatisticalReport statisticalValidate(const Image& portRaw, const Image& goldenRaw, const Image* seedStats,
                                      const MaterialLabels& materials, const StatisticalOptions& o,
                                      const std::vector<StageMean>& stageMeans) {
  if (portRaw.width != goldenRaw.width || portRaw.height != goldenRaw.height ||
      (seedStats && (seedStats->width != goldenRaw.width || seedStats->height != goldenRaw.height)))
    throw Error("statistical validation: the port's, the golden's and the seeds' indirect_raw differ in size");
  StatisticalReport r;
  r.options = o;
  r.seeds = seedStats ? seedCount(*seedStats) : 0;
  if (seedStats && r.seeds < 2) throw Error("statistical validation: the seed statistics name fewer than 2 seeds");
  const std::vector<double> yPort = luminanceOf(portRaw);
  std::vector<double> yGolden;
  std::vector<uint8_t> valid = validityMask(portRaw, goldenRaw, channels::kMask);
  std::vector<double> seedVar;
  if (seedStats) {
    const std::vector<float> mean = seedStats->plane(kSeedMeanChannel), var = seedStats->plane(kSeedVarianceChannel),
                             mask = seedStats->plane(channels::kMask);
    for (size_t p = 0; p < mean.size(); ++p) {
      yGolden.push_back(mean[p]);
      seedVar.push_back(var[p]);
      if (!(mask[p] >= 0.5f)) valid[p] = 0;
    }
  } else {
    yGolden = luminanceOf(goldenRaw);
  }
  const std::vector<double>* v = seedStats ? &seedVar : nullptr;
  // A region is tested only where the test's assumptions hold (issue 35): enough valid pixels for its mean to be
  // near normal, and, with seeds, enough of them carrying its variance (effective pixels, (Σ v)² / Σ v² of the
  // golden seeds' variances): a tile whose variance sits in one or two pixels is one or two pixels' skewed
  // distribution, however many it has. Both depend on the golden side only, so that which tests run cannot depend
  // on the port. A region whose golden seeds all agree everywhere (no variance) is tested when it has enough pixels:
  // the port must then agree too, and the variance under H0 (regionTest) judges a difference.
  auto add = [&](const std::string& family, const std::string& name, const std::function<bool(size_t)>& in) {
    RegionTest t = regionTest(yPort, yGolden, v, r.seeds, [&](size_t p) { return valid[p] && in(p); });
    t.family = family;
    t.name = name;
    const bool noVariance = t.seGolden == 0;
    const char* why = t.n < o.minRegionPixels                                   ? "too few valid pixels"
                      : !noVariance && t.effectivePixels < o.minEffectivePixels ? "too few effective pixels"
                                                                                : nullptr;
    if (t.n == 0) return false;
    if (why) {
      ++r.untested[family + ": " + why];
      return false;
    }
    r.tests.push_back(t);
    return true;
  };
  add("image", "all valid pixels", [](size_t) { return true; });
  for (size_t m = 0; m < materials.names.size(); ++m)
    add("material", materials.names[m], [&](size_t p) { return materials.label[p] == static_cast<int>(m); });
  std::vector<std::string> bandNames;
  const std::vector<int> band = goldenRaw.hasChannel(channels::kDepth)
                                    ? depthBands(goldenRaw.plane(channels::kDepth), valid, o.depthBands, bandNames)
                                    : std::vector<int>(valid.size(), -1);
  for (size_t b = 0; b < bandNames.size() && bandNames.size() > 1; ++b)
    add("depth", bandNames[b], [&](size_t p) { return band[p] == static_cast<int>(b); });
  const int W = goldenRaw.width, H = goldenRaw.height;
  for (int ty = 0; ty < H; ty += o.tileSize)
    for (int tx = 0; tx < W; tx += o.tileSize) {
      const int x1 = std::min(W, tx + o.tileSize), y1 = std::min(H, ty + o.tileSize);
      char buf[64];
      std::snprintf(buf, sizeof buf, "tile (%d,%d)-(%d,%d)", tx, ty, x1, y1);
      if (add("tile", buf, [&](size_t p) {
            const int x = static_cast<int>(p % W), y = static_cast<int>(p / W);
            return x >= tx && x < x1 && y >= ty && y < y1;
          })) {
        RegionTest& t = r.tests.back();
        t.x0 = tx;
        t.y0 = ty;
        t.x1 = x1;
        t.y1 = y1;
      }
    }
  for (const StageMean& m : stageMeans) r.tests.push_back(stageMeanTest(m));
  std::vector<double> ps;
  for (const RegionTest& t : r.tests) ps.push_back(t.p);
  const HolmDecision h = holm(ps, o.alpha);
  r.rejected = h.rejectedCount;
  r.bonferroniLevel = o.alpha / static_cast<double>(std::max<size_t>(1, r.tests.size()));
  std::vector<double> tileDetectable;
  r.detectableGlobal = r.detectableLocalWorst = r.detectableTileMedian = kInf;
  double worst = -1;
  for (size_t i = 0; i < r.tests.size(); ++i) {
    RegionTest& t = r.tests[i];
    t.rejected = h.rejected[i];
    t.holmThreshold = h.threshold[i];
    addPowerStatement(t, r.bonferroniLevel, o.power);
    if (t.family == "image") r.detectableGlobal = t.detectableRelative;
    if ((t.family == "material" || t.family == "depth") && t.detectableRelative > worst) {
      worst = t.detectableRelative;
      r.detectableLocalWorst = worst;
      r.localWorstRegion = t.family + " " + t.name;
    }
    if (t.family == "tile") tileDetectable.push_back(t.detectableRelative);
  }
  if (!tileDetectable.empty()) {
    std::sort(tileDetectable.begin(), tileDetectable.end());
    r.detectableTileMedian = tileDetectable[tileDetectable.size() / 2];
  }
  r.verdict = indirectRawRejected(r) ? Verdict::Fail : Verdict::Pass;
  return r;
}

nlohmann::json statisticalReportJson(const StatisticalReport& r) {
  nlohmann::json tests = nlohmann::json::array();
  for (const RegionTest& t : r.tests) {
    nlohmann::json j = {{"family", t.family},
                        {"name", t.name},
                        {"n", t.n},
                        {"meanPort", t.meanPort},
                        {"meanGolden", t.meanGolden},
                        {"meanDiff", t.meanDiff},
                        {"se", t.se},
                        {"t", num(t.t)},
                        {"dof", t.dof},
                        {"p", t.p},
                        {"holmThreshold", t.holmThreshold},
                        {"rejected", t.rejected},
                        {"detectableBias", t.detectable},
                        {"detectableRelativeBias", num(t.detectableRelative)},
                        {"powerAtOnePercentBias", t.powerAtOnePercent},
                        {"effectivePixels", t.effectivePixels}};
    if (t.family == "tile") j["rect"] = {t.x0, t.y0, t.x1, t.y1};
    tests.push_back(j);
  }
  int tiles = 0, tilesRejected = 0;
  double minP = 1;
  for (const RegionTest& t : r.tests) {
    minP = std::min(minP, t.p);
    if (t.family != "tile") continue;
    ++tiles;
    tilesRejected += t.rejected;
  }
  const RegionTest* global = r.find("image", "all valid pixels");
  return {{"test",
           "two-sided mean tests of Y(port) - Y(golden) over the image, materials, depth bands and tiles, "
           "Holm over the whole family"},
          {"variance", r.seeds > 0 ? "golden seeds" : "paired differences"},
          {"seeds", r.seeds},
          {"alpha", r.options.alpha},
          {"tileSize", r.options.tileSize},
          {"family", r.tests.size()},
          {"tested", r.tests.size()},
          {"rejected", r.rejected},
          {"tilesTested", tiles},
          {"tilesRejected", tilesRejected},
          {"untested", r.untested},
          {"minRegionPixels", r.options.minRegionPixels},
          {"minEffectivePixels", r.options.minEffectivePixels},
          {"minP", minP},
          {"verdict", verdictName(r.verdict)},
          {"detectable",
           {{"power", r.options.power},
            {"level", r.bonferroniLevel},
            {"method",
             "normal approximation of the power of a two-sided test at alpha/m (Student's t below 1e5 "
             "degrees of freedom); Holm rejects at least what Bonferroni at alpha/m does"},
            {"globalRelativeBias", num(r.detectableGlobal)},
            {"globalBias", global ? global->detectable : 0.0},
            {"localRelativeBiasWorst", num(r.detectableLocalWorst)},
            {"localWorstRegion", r.localWorstRegion},
            {"tileRelativeBiasMedian", num(r.detectableTileMedian)},
            {"globalPowerAtOnePercentBias", global ? global->powerAtOnePercent : 0.0}}},
          {"tests", tests}};
}

namespace {
std::string percent(double rel) {
  if (!std::isfinite(rel)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f %%", 100 * rel);
  return buf;
}
}  // namespace

std::string statisticalReportText(const StatisticalReport& r) {
  std::string o;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "statistical tests of indirect_raw (luminance of E_ind; variance from %s; Holm over %zu tests, "
                "family-wise alpha %g):\n",
                r.seeds > 0 ? (std::to_string(r.seeds) + " golden seeds").c_str() : "the paired differences",
                r.tests.size(), r.options.alpha);
  o += buf;
  std::snprintf(buf, sizeof buf, "  %-9s %-28s %7s %12s %12s %9s %10s %10s  %s\n", "family", "region", "pixels",
                "golden mean", "port-golden", "relative", "p", "90%-bias", "verdict");
  o += buf;
  // Every pooled test, and the rejected tiles with the smallest p (validate.json lists them all).
  constexpr int kTilesShown = 5;
  std::vector<double> rejectedTileP;
  for (const RegionTest& t : r.tests)
    if (t.family == "tile" && t.rejected) rejectedTileP.push_back(t.p);
  std::sort(rejectedTileP.begin(), rejectedTileP.end());
  const double shownUpTo =
      rejectedTileP.empty() ? -1 : rejectedTileP[std::min<size_t>(kTilesShown, rejectedTileP.size()) - 1];
  int tiles = 0, tilesRejected = 0, tilesShown = 0;
  double tileMinP = 1;
  for (const RegionTest& t : r.tests) {
    if (t.family == "tile") {
      ++tiles;
      tilesRejected += t.rejected;
      tileMinP = std::min(tileMinP, t.p);
      if (!t.rejected || t.p > shownUpTo || tilesShown >= kTilesShown) continue;
      ++tilesShown;
    }
    const double rel = t.meanGolden != 0 ? t.meanDiff / t.meanGolden : kInf;
    std::snprintf(buf, sizeof buf, "  %-9s %-28s %7lld %12.5g %12.4g %9s %10.3g %10s  %s\n", t.family.c_str(),
                  t.name.c_str(), static_cast<long long>(t.n), t.meanGolden, t.meanDiff, percent(rel).c_str(), t.p,
                  percent(t.detectableRelative).c_str(), t.rejected ? "FAIL" : "pass");
    o += buf;
  }
  std::snprintf(
      buf, sizeof buf, "  tiles: %d of %d (%dx%d) rejected%s, min p %.3g\n", tilesRejected, tiles, r.options.tileSize,
      r.options.tileSize,
      tilesRejected > tilesShown ? (" (" + std::to_string(tilesShown) + " shown; all in validate.json)").c_str() : "",
      tileMinP);
  o += buf;
  if (!r.untested.empty()) {
    std::string list;
    for (const auto& [why, count] : r.untested) list += (list.empty() ? "" : "; ") + why + " " + std::to_string(count);
    std::snprintf(buf, sizeof buf, "under %d valid pixels, or under %g carrying the golden variance",
                  r.options.minRegionPixels, r.options.minEffectivePixels);
    o += "  not tested, their test's assumptions not holding (" + std::string(buf) + "): " + list + "\n";
  }
  const RegionTest* global = r.find("image", "all valid pixels");
  std::snprintf(buf, sizeof buf,
                "could have missed (%.0f %% power of a two-sided test at alpha/m = %.3g, normal approximation): a "
                "global bias below %s of "
                "the mean; a bias confined to one material or depth band below %s (worst: %s); one confined to "
                "one tile below %s (median tile). Power against a 1 %% global bias: %.3f\n",
                100 * r.options.power, r.bonferroniLevel, percent(r.detectableGlobal).c_str(),
                percent(r.detectableLocalWorst).c_str(), r.localWorstRegion.empty() ? "-" : r.localWorstRegion.c_str(),
                percent(r.detectableTileMedian).c_str(), global ? global->powerAtOnePercent : 0.0);
  o += buf;
  for (const RegionTest& t : r.tests)
    if (t.family == "stage") {
      std::snprintf(buf, sizeof buf,
                    "  and in the image mean of %s (%lld golden seeds' means, t test): a bias below %s of its mean\n",
                    t.name.c_str(), static_cast<long long>(t.n), percent(t.detectableRelative).c_str());
      o += buf;
    }
  return o;
}

}  // namespace rsmref::analysis
