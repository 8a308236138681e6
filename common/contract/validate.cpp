#include <glm/gtc/constants.hpp>

#include "common/contract/validate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "common/analysis/compare.h"
#include "common/analysis/flip.h"
#include "common/analysis/metrics.h"
#include "common/core/channels.h"
#include "common/core/error.h"

namespace rsmref::analysis {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A decision metric counts the pixels that gathered light on either side: where both sums are exactly zero
// there was nothing to decide, and counting them would let a golden with little indirect light (most pixels
// reaching no pixel light) dilute a bug in the few that do below the allowance.
void excludeUnlitPixels(const Image& port, const Image& golden, const std::vector<int>& cp, const std::vector<int>& cg,
                        std::vector<uint8_t>& compared) {
  const size_t pc = port.channels.size(), gc = golden.channels.size();
  for (size_t p = 0; p < compared.size(); ++p) {
    if (!compared[p]) continue;
    bool lit = false;
    for (size_t c = 0; c < cp.size() && !lit; ++c)
      lit = port.pixels[p * pc + cp[c]] != 0.0f || golden.pixels[p * gc + cg[c]] != 0.0f;
    compared[p] = lit ? 1 : 0;
  }
}

}  // namespace

const char* judgementName(Judgement j) {
  switch (j) {
    case Judgement::Decisions:
      return "decisions";
    case Judgement::Allowance:
      return "allowance";
    default:
      return "always";
  }
}

bool hasDecisionMetrics(const StageSpec& spec) {
  for (const MetricSpec& m : spec.metrics)
    if (m.judgement == Judgement::Decisions) return true;
  return false;
}

const char* verdictName(Verdict v) {
  switch (v) {
    case Verdict::Pass:
      return "PASS";
    case Verdict::Warn:
      return "WARN";
    case Verdict::Fail:
      return "FAIL";
    default:
      return "absent";
  }
}

void requireFinitePixels(const Image& image, const std::string& file) {
  const std::string problem = nonFiniteProblem(image);
  if (!problem.empty()) throw InputError(file, problem + ": a dump must hold finite values only");
}

Image readStageDump(const std::string& path, int64_t maxPixels) {
  Image image = readExr(path, maxPixels);
  requireFinitePixels(image, path);
  return image;
}

void checkStageComparable(const Image& port, const std::string& portFile, const Image& golden,
                          const std::string& goldenFile, const StageSpec& spec) {
  if (port.width != golden.width || port.height != golden.height)
    throw MismatchError(portFile + " is " + std::to_string(port.width) + "x" + std::to_string(port.height) + " but " +
                        goldenFile + " is " + std::to_string(golden.width) + "x" + std::to_string(golden.height));
  for (const MetricSpec& m : spec.metrics)
    for (const std::string& c : m.channels) {
      if (!port.hasChannel(c)) throw MismatchError(portFile + ": has no channel '" + c + "' (stage " + spec.name + ")");
      if (!golden.hasChannel(c))
        throw MismatchError(goldenFile + ": has no channel '" + c + "' (stage " + spec.name + ")");
    }
}

Verdict judge(MetricResult& m) {
  const Thresholds& t = m.thresholds;
  const double n = static_cast<double>(m.pixels);
  if (m.worst > t.hardFail) return m.verdict = Verdict::Fail;
  if (m.failPixels > t.allowFailures && static_cast<double>(m.failPixels) > t.failPercent / 100.0 * n)
    return m.verdict = Verdict::Fail;
  const int64_t ownFail = m.failPixels - m.upstreamFailPixels - m.edgeFailPixels,
                ownWarn = m.warnPixels - m.upstreamWarnPixels - m.edgeWarnPixels;
  if (ownFail > 0 || static_cast<double>(ownWarn) > t.warnPercent / 100.0 * n) return m.verdict = Verdict::Warn;
  return m.verdict = Verdict::Pass;
}

namespace {
// The warning and failing pixels of m where excused(p) holds, counted into warn and fail (the upstream and the edge
// rule share this count); then m is judged again.
template <class Excused>
void countExcused(MetricResult& m, Excused excused, int64_t& warn, int64_t& fail) {
  warn = fail = 0;
  for (size_t p = 0; p < m.error.size(); ++p) {
    if (!m.compared[p] || !(m.error[p] > m.thresholds.warn) || !excused(p)) continue;
    ++warn;
    if (m.error[p] > m.thresholds.fail) ++fail;
  }
  judge(m);
}
}  // namespace

void attributeUpstream(MetricResult& g, const MetricResult& r) {
  countExcused(
      g, [&](size_t p) { return p < r.error.size() && r.compared[p] && r.error[p] <= r.thresholds.warn; },
      g.upstreamWarnPixels, g.upstreamFailPixels);
}

MetricResult evaluateMetric(const Image& port, const Image& golden, const MetricSpec& spec, const Thresholds& t,
                            bool halfStorage) {
  MetricResult r;
  r.name = spec.name;
  r.unit = spec.unit;
  r.thresholds = t;
  const int W = golden.width, H = golden.height;
  const size_t n = static_cast<size_t>(W) * H;
  r.error.assign(n, 0.0);
  if (spec.kind == MetricKind::Coverage) {
    r.compared.assign(n, 1);
    const int cp = port.channelIndex(spec.channels[0]), cg = golden.channelIndex(spec.channels[0]);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        r.error[static_cast<size_t>(y) * W + x] =
            ((port.at(x, y, cp) >= 0.5f) != (golden.at(x, y, cg) >= 0.5f)) ? 1.0 : 0.0;
  } else {
    r.compared = validityMask(port, golden, channels::kMask);
    std::vector<int> cp, cg;
    for (const std::string& c : spec.channels) {
      cp.push_back(port.requireChannel(c));
      cg.push_back(golden.requireChannel(c));
    }
    const size_t nc = spec.channels.size();
    if (spec.judgement == Judgement::Decisions) excludeUnlitPixels(port, golden, cp, cg, r.compared);
    if (spec.kind == MetricKind::Flip) {
      std::vector<float> ref(n * 3), test(n * 3);
      for (size_t p = 0; p < n; ++p)
        for (int c = 0; c < 3; ++c) {
          // Pixels outside the mask count as black in both, so FLIP's filters see the same borders.
          ref[p * 3 + c] = r.compared[p] ? golden.pixels[p * golden.channels.size() + cg[c]] : 0.0f;
          test[p * 3 + c] = r.compared[p] ? port.pixels[p * port.channels.size() + cp[c]] : 0.0f;
        }
      const FlipExposures ex = hdrExposureRange(ref, W, H, r.compared);
      const std::vector<float> map = hdrFlip(ref, test, W, H, defaultPixelsPerDegree(), ex);
      for (size_t p = 0; p < n; ++p) r.error[p] = r.compared[p] ? map[p] : 0.0;
    } else {
      std::vector<double> floor(nc, 0.0);
      if (spec.kind == MetricKind::Relative) {
        for (size_t c = 0; c < nc; ++c) {
          double mx = 0;
          for (size_t p = 0; p < n; ++p)
            if (r.compared[p]) mx = std::max(mx, std::fabs(double(golden.pixels[p * golden.channels.size() + cg[c]])));
          floor[c] = kRelativeFloorFraction * mx;
        }
      }
      for (size_t p = 0; p < n; ++p) {
        if (!r.compared[p]) continue;
        double a[3] = {0, 0, 0}, b[3] = {0, 0, 0}, diff[3] = {0, 0, 0};
        double e = 0;
        for (size_t c = 0; c < nc; ++c) {
          const double vp = port.pixels[p * port.channels.size() + cp[c]];
          const double vg = golden.pixels[p * golden.channels.size() + cg[c]];
          double dv = std::fabs(vp - vg);
          if (halfStorage) dv = std::max(0.0, dv - halfUlp(std::max(std::fabs(vp), std::fabs(vg))));
          if (c < 3) {
            a[c] = vp;
            b[c] = vg;
            diff[c] = dv;
          }
          if (spec.kind == MetricKind::Abs) e = std::max(e, dv);
          if (spec.kind == MetricKind::Relative) {
            const double d = std::max(std::fabs(vg), floor[c]);
            e = std::max(e, d > 0 ? dv / d : (dv == 0 ? 0.0 : kInf));
          }
        }
        if (spec.kind == MetricKind::Euclid) {
          e = std::sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]);
        } else if (spec.kind == MetricKind::Angle) {
          const double cx = a[1] * b[2] - a[2] * b[1], cy = a[2] * b[0] - a[0] * b[2], cz = a[0] * b[1] - a[1] * b[0];
          const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
          e = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot) * (180.0 / glm::pi<double>());
        } else if (spec.kind == MetricKind::Length) {
          e = std::fabs(std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) -
                        std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]));
        }
        if (std::isnan(e)) e = kInf;  // a NaN in a port's dump fails its pixel
        r.error[p] = e;
      }
    }
  }
  double sum = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * W + x;
      if (!r.compared[p]) continue;
      const double e = r.error[p];
      ++r.pixels;
      sum += e;
      if (e > t.warn) ++r.warnPixels;
      if (e > t.fail) ++r.failPixels;
      if (r.worstX < 0 || e > r.worst) {
        r.worst = e;
        r.worstX = x;
        r.worstY = y;
      }
    }
  r.mean = r.pixels > 0 ? sum / static_cast<double>(r.pixels) : 0.0;
  judge(r);
  return r;
}

std::vector<uint8_t> rasterEdgePixels(const Image& g) {
  const int W = g.width, H = g.height;
  std::vector<uint8_t> edge(static_cast<size_t>(W) * H, 0);
  const int mask = g.channelIndex(channels::kMask), depth = g.channelIndex(channels::kDepth),
            shadow = g.channelIndex(channels::kShadowDensity);
  const auto n = channels::xyz(channels::kNormal);
  const int nx = g.channelIndex(n[0]), ny = g.channelIndex(n[1]), nz = g.channelIndex(n[2]);
  const bool normals = nx >= 0 && ny >= 0 && nz >= 0;
  const double cosLimit = std::cos(kEdgeNormalDegrees * glm::pi<double>() / 180.0);
  auto covered = [&](int x, int y) { return mask < 0 || g.at(x, y, mask) >= 0.5f; };
  auto differ = [&](int x, int y, int qx, int qy) {
    if (covered(x, y) != covered(qx, qy)) return true;
    if (!covered(x, y)) return false;
    if (depth >= 0) {
      const double d = g.at(x, y, depth), dq = g.at(qx, qy, depth);
      if (std::fabs(d - dq) > kEdgeDepthRelative * std::fabs(d)) return true;
    }
    if (shadow >= 0 && g.at(x, y, shadow) != g.at(qx, qy, shadow)) return true;
    if (normals) {
      const glm::dvec3 a(g.at(x, y, nx), g.at(x, y, ny), g.at(x, y, nz)),
          b(g.at(qx, qy, nx), g.at(qx, qy, ny), g.at(qx, qy, nz));
      const double la = glm::length(a), lb = glm::length(b);
      if (la > 0 && lb > 0 && glm::dot(a, b) < cosLimit * la * lb) return true;
    }
    return false;
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int dy = -1; dy <= 1 && !edge[static_cast<size_t>(y) * W + x]; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if ((dx == 0 && dy == 0) || qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
          if (differ(x, y, qx, qy)) {
            edge[static_cast<size_t>(y) * W + x] = 1;
            break;
          }
        }
  return edge;
}

void excuseEdgePixels(StageResult& s, const std::vector<uint8_t>& edge) {
  s.verdict = Verdict::Pass;
  for (MetricResult& m : s.metrics) {
    countExcused(
        m, [&](size_t p) { return p < edge.size() && edge[p]; }, m.edgeWarnPixels, m.edgeFailPixels);
    s.verdict = std::max(s.verdict, m.verdict);
  }
}

namespace {
Thresholds thresholdsOf(const ThresholdTable& table, const StageSpec& spec, const MetricSpec& m) {
  auto st = table.find(spec.name);
  if (st != table.end()) {
    auto mt = st->second.find(m.name);
    if (mt != st->second.end()) return mt->second;
  }
  return m.defaults;
}
bool applies(const MetricSpec& m, Judgement j) { return m.judgement == Judgement::Always || m.judgement == j; }
}  // namespace

StageResult compareStage(const Image& port, const Image& golden, const StageSpec& spec, const ThresholdTable& table,
                         Judgement judgement, bool halfStorage) {
  StageResult s;
  s.name = spec.name;
  s.width = golden.width;
  s.height = golden.height;
  s.verdict = Verdict::Pass;
  s.judgement = judgement;
  for (const MetricSpec& m : spec.metrics) {
    if (!applies(m, judgement)) continue;
    s.metrics.push_back(evaluateMetric(port, golden, m, thresholdsOf(table, spec, m), halfStorage));
    s.verdict = std::max(s.verdict, s.metrics.back().verdict);
  }
  return s;
}

StageResult compareStageWithReplay(const Image& port, const Image& golden, const Image& replay, const StageSpec& spec,
                                   const ThresholdTable& table, Judgement judgement, Judgement replayJudgement,
                                   bool halfStorage) {
  StageResult s = compareStage(port, golden, spec, table, judgement, halfStorage);
  std::vector<MetricResult> vsReplay;
  for (const MetricSpec& m : spec.metrics)
    if (applies(m, replayJudgement)) {
      vsReplay.push_back(evaluateMetric(port, replay, m, thresholdsOf(table, spec, m), halfStorage));
      vsReplay.back().against = "replay";
    }
  for (MetricResult& g : s.metrics) {
    auto twin = std::find_if(vsReplay.begin(), vsReplay.end(), [&](const MetricResult& r) { return r.name == g.name; });
    if (twin != vsReplay.end()) {
      attributeUpstream(g, *twin);
    } else {
      const MetricSpec& m = *std::find_if(spec.metrics.begin(), spec.metrics.end(),
                                          [&](const MetricSpec& x) { return x.name == g.name; });
      attributeUpstream(g, evaluateMetric(port, replay, m, g.thresholds, halfStorage));
    }
  }
  s.verdict = Verdict::Pass;
  for (MetricResult& r : vsReplay) s.metrics.push_back(std::move(r));
  for (const MetricResult& m : s.metrics) s.verdict = std::max(s.verdict, m.verdict);
  return s;
}

std::string assignBlame(std::vector<StageResult>& stages) {
  std::string first;
  for (StageResult& s : stages) {
    if (!first.empty())
      s.downstreamOf = first;
    else if (s.verdict == Verdict::Fail)
      first = s.name;
  }
  return first;
}

int exitCodeFor(const std::vector<StageResult>& stages) {
  int code = 0;
  for (const StageResult& s : stages)
    if (s.verdict != Verdict::Absent) code = std::max(code, static_cast<int>(s.verdict));
  return code;
}

namespace {
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(v > 0 ? "inf" : "-inf"); }
}  // namespace

nlohmann::json stageJson(const StageResult& s) {
  nlohmann::json j;
  j["stage"] = s.name;
  j["verdict"] = verdictName(s.verdict);
  if (!s.metrics.empty()) j["judgement"] = judgementName(s.judgement);
  if (!s.downstreamOf.empty()) j["downstreamOf"] = s.downstreamOf;
  if (!s.note.empty()) j["note"] = s.note;
  if (s.verdict == Verdict::Absent) return j;
  j["width"] = s.width;
  j["height"] = s.height;
  nlohmann::json ms = nlohmann::json::array();
  for (const MetricResult& m : s.metrics) {
    const Thresholds& t = m.thresholds;
    ms.push_back({{"metric", m.name},
                  {"against", m.against},
                  {"upstreamWarnPixels", m.upstreamWarnPixels},
                  {"upstreamFailPixels", m.upstreamFailPixels},
                  {"edgeWarnPixels", m.edgeWarnPixels},
                  {"edgeFailPixels", m.edgeFailPixels},
                  {"unit", m.unit},
                  {"verdict", verdictName(m.verdict)},
                  {"pixels", m.pixels},
                  {"warnPixels", m.warnPixels},
                  {"failPixels", m.failPixels},
                  {"worst", num(m.worst)},
                  {"worstPixel", {m.worstX, m.worstY}},
                  {"mean", num(m.mean)},
                  {"thresholds",
                   {{"warn", num(t.warn)},
                    {"fail", num(t.fail)},
                    {"failpercent", num(t.failPercent)},
                    {"warnpercent", num(t.warnPercent)},
                    {"hardfail", num(t.hardFail)},
                    {"allowfailures", t.allowFailures}}}});
  }
  j["metrics"] = ms;
  return j;
}

std::string validateTable(const std::vector<StageResult>& stages) {
  std::ostringstream o;
  char buf[256];
  // The legend: what "excused" means is §17's, and a row that fails pixels may still pass by its allowance.
  o << "legend: warn/fail px over the warn/fail threshold; excused: of those, upstream (the port matches its "
       "replay there) or on a raster edge, which count toward the allowance, never toward a warning (§17)\n";
  std::snprintf(buf, sizeof buf, "%-13s %-14s %-7s %12s %-5s %-12s %9s %9s %9s  %s\n", "stage", "metric", "vs", "worst",
                "unit", "at pixel", "warn px", "fail px", "excused", "verdict");
  o << buf;
  for (const StageResult& s : stages) {
    const std::string down = s.downstreamOf.empty() ? "" : "  (downstream of " + s.downstreamOf + ")";
    if (s.verdict == Verdict::Absent || s.metrics.empty()) {
      // Absent, not compared, or judged by the statistical tests (its note says how).
      const std::string what = s.verdict == Verdict::Absent ? (s.note.empty() ? "absent" : s.note)
                                                            : std::string(verdictName(s.verdict)) + " (" + s.note + ")";
      std::snprintf(buf, sizeof buf, "%-13s %-14s %-7s %12s %-5s %-12s %9s %9s %9s  %s%s\n", s.name.c_str(), "-", "",
                    "-", "", "", "", "", "", what.c_str(), down.c_str());
      o << buf;
      continue;
    }
    for (const MetricResult& m : s.metrics) {
      char at[40] = "-";
      if (m.worstX >= 0) std::snprintf(at, sizeof at, "(%d,%d)", m.worstX, m.worstY);
      char upstream[32] = "-";
      if (m.upstreamWarnPixels > 0)
        std::snprintf(upstream, sizeof upstream, "%lld", static_cast<long long>(m.upstreamWarnPixels));
      else if (m.edgeWarnPixels > 0)
        std::snprintf(upstream, sizeof upstream, "%lld edge", static_cast<long long>(m.edgeWarnPixels));
      std::snprintf(buf, sizeof buf, "%-13s %-14s %-7s %12.4g %-5s %-12s %9lld %9lld %9s  %s%s\n", s.name.c_str(),
                    m.name.c_str(), m.against.c_str(), m.worst, m.unit.c_str(), at,
                    static_cast<long long>(m.warnPixels), static_cast<long long>(m.failPixels), upstream,
                    verdictName(m.verdict), down.c_str());
      o << buf;
    }
  }
  return o.str();
}

}  // namespace rsmref::analysis
