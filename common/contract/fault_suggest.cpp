#include <glm/gtc/constants.hpp>

#include "common/contract/fault_suggest.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <glm/glm.hpp>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/estimate/micro_linear_buffer.h"

namespace rsmref {

using analysis::StageResult;
using namespace channels;
using analysis::Verdict;

const std::vector<CatalogedFault>& faultCatalogue() {
  static const std::vector<CatalogedFault> c = {
      {"rsm-rows-flipped", "rsm", "§14", "the RSM rendered with GL's bottom-up rows and read as top-down"},
      {"shadow-bias-ignored", "gbuffer", "§15",
       "Algorithm 4 compares RSM depths without the shadow bias (shadow acne)"},
      {"normalized-gbuffer-lookup", "indirect_raw", "§2",
       "the sampling pass reads the G-buffer at a normalised coordinate, not texelFetch"},
      {"half-texel-offset", "indirect_raw", "§3",
       "the projection into the RSM is off by half a texel (texel centres taken as integers)"},
      {"hash-swapped", "indirect_raw", "§1", "hash4(y, x, …) instead of hash4(x, y, …)"},
      {"missing-inv-pi", "indirect_raw", "§8", "the VPL kernel without its 1/π (thesis Eq. 3.2 as printed)"},
      {"world-elevation", "indirect_raw", "§6",
       "the slot's elevation angle taken from world y-up, not the light's eye space"},
      {"light-eye-skipped", "indirect_raw", "§6", "world xyz used as light-eye xyz in the slot mapping"},
      {"slot-off-by-one", "indirect_raw", "§6", "the slot index one too high, clamped to M − 1"},
      {"algorithm-2", "indirect_raw", "§7", "Algorithm 2 (no propagation to the same slot) instead of Algorithm 3"},
      {"buffer-per-pixel", "indirect_raw", "§7",
       "the micro linear buffer reset once per pixel instead of once per sampling path"},
      {"upsample-weights-swapped", "indirect", "§9", "bilinear upsampling with the two neighbours' weights swapped"},
      {"blur-unnormalized", "indirect", "§10", "the edge-aware blur's taps not divided by Σ w"},
      {"direct-twice", "final", "§11", "the direct light added twice in the composition"},
      {"fp16-truncation", "indirect_raw", "§12",
       "half-float stores truncated toward zero instead of rounded to nearest even"},
  };
  return c;
}

const CatalogedFault* findCatalogedFault(const std::string& name) {
  for (const CatalogedFault& f : faultCatalogue())
    if (name == f.name) return &f;
  return nullptr;
}

namespace {

const CatalogedFault& cataloged(const std::string& name) {
  if (const CatalogedFault* f = findCatalogedFault(name)) return *f;
  throw Error("fault_suggest: " + name + " is not in the catalogue");
}

FaultSuggestion suggestion(const std::string& name, double match, const std::string& evidence) {
  const CatalogedFault& f = cataloged(name);
  return {f.name, f.section, f.what, evidence, std::clamp(match, 0.0, 1.0)};
}

std::string percent(double share) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f %%", 100 * share);
  return b;
}

const Image* find(const std::map<StageId, Image>* images, StageId id) {
  if (!images) return nullptr;
  auto it = images->find(id);
  return it == images->end() ? nullptr : &it->second;
}

bool failed(const StageResult& s, const std::string& metric) {
  for (const analysis::MetricResult& m : s.metrics)
    if (m.name == metric && m.verdict == Verdict::Fail) return true;
  return false;
}

const StageResult* stage(const FaultEvidence& e, const std::string& name) {
  for (const StageResult& s : *e.stages)
    if (s.name == name) return &s;
  return nullptr;
}

bool masked(const Image& a, int x, int y) {
  const int m = a.channelIndex(kMask);
  return m < 0 || a.at(x, y, m) > 0.5f;
}

// Share of the pixels (where both are masked and `counted` holds) for which `holds` is true; 0 when none counted.
double shareOf(const Image& a, const Image& b, const std::function<bool(int, int)>& counted,
               const std::function<bool(int, int)>& holds) {
  int64_t n = 0, k = 0;
  for (int y = 0; y < std::min(a.height, b.height); ++y)
    for (int x = 0; x < std::min(a.width, b.width); ++x)
      if (masked(a, x, y) && masked(b, x, y) && counted(x, y)) {
        ++n;
        k += holds(x, y) ? 1 : 0;
      }
  return n == 0 ? 0.0 : double(k) / double(n);
}

float sum3(const Image& img, int x, int y, int c) {
  return img.at(x, y, c) + img.at(x, y, c + 1) + img.at(x, y, c + 2);
}

// The decision judgement's "differs" (§17): relative difference of the RGB sum above kDecisionRounding, floored.
struct Differs {
  const Image &a, &b;
  int ca, cb;
  float floor;
  Differs(const Image& a_, const Image& b_, const std::string& channel)
      : a(a_), b(b_), ca(a_.requireChannel(channel + ".R")), cb(b_.requireChannel(channel + ".R")), floor(0) {
    float top = 0;
    for (int y = 0; y < b.height; ++y)
      for (int x = 0; x < b.width; ++x) top = std::max(top, std::fabs(sum3(b, x, y, cb)));
    floor = float(analysis::kRelativeFloorFraction) * top;
  }
  bool lit(int x, int y) const { return sum3(a, x, y, ca) != 0 || sum3(b, x, y, cb) != 0; }
  bool operator()(int x, int y) const {
    const float va = sum3(a, x, y, ca), vb = sum3(b, x, y, cb);
    return std::fabs(va - vb) > analysis::kDecisionRounding * std::max(std::fabs(vb), floor);
  }
  double share() const {
    return shareOf(
        a, b, [&](int x, int y) { return lit(x, y); }, [&](int x, int y) { return (*this)(x, y); });
  }
};

// --- one test per stage ---

void rsmFaults(const Image& port, const Image& golden, std::vector<FaultSuggestion>& out) {
  const int p = port.requireChannel(kPosition + ".X"), g = golden.requireChannel(kPosition + ".X");
  const int h = golden.height;
  const double upsideDown = shareOf(
      port, golden, [&](int x, int y) { return masked(port, x, h - 1 - y); },
      [&](int x, int y) {
        float d = 0;
        for (int c = 0; c < 3; ++c) d = std::max(d, std::fabs(port.at(x, h - 1 - y, p + c) - golden.at(x, y, g + c)));
        return d <= 5e-3f;
      });
  if (upsideDown > 0.5)
    out.push_back(
        suggestion("rsm-rows-flipped", upsideDown,
                   "the port's RSM row H−1−y holds the golden's row y in " + percent(upsideDown) + " of texels"));
}

void gbufferFaults(const Image& port, const Image& golden, std::vector<FaultSuggestion>& out) {
  const int p = port.requireChannel(kShadowDensity), g = golden.requireChannel(kShadowDensity);
  const auto differs = [&](int x, int y) { return std::fabs(port.at(x, y, p) - golden.at(x, y, g)) > 0.1f; };
  const double darker =
      shareOf(port, golden, differs, [&](int x, int y) { return port.at(x, y, p) > golden.at(x, y, g); });
  if (darker > 0.5)
    out.push_back(suggestion(
        "shadow-bias-ignored", darker,
        "the port is in shadow where the golden is lit in " + percent(darker) + " of the differing pixels (acne)"));
}

// The hypotheses whose replay (rsmref's indirect_raw with that bug) the port's decisions are compared with.
struct Hypothesis {
  const char* fault;
  std::function<GoldenHooks(const Rsm&, const GoldenParams&)> hooks;
  std::function<void(GoldenParams&)> params;
};

std::vector<Hypothesis> decisionHypotheses() {
  // Δ in the light's eye space back to world space: the view matrix is rigid, its inverse rotation the transpose.
  const auto worldMapping = [](bool yUp) {
    return [yUp](const Rsm& rsm, const GoldenParams& p) {
      const glm::mat3 worldFromLight = glm::transpose(glm::mat3(rsm.view.lightFromWorld));
      const MlbSlotMap map(p.estimate.slots);
      GoldenHooks h;
      h.slotMapping = [worldFromLight, map, yUp](float dx, float dy, float dz) {
        const glm::vec3 w = worldFromLight * glm::vec3(dx, dy, dz);
        return yUp ? map.slot(w.x, w.z, w.y) : map.slot(w.x, w.y, w.z);
      };
      return h;
    };
  };
  return {
      {"world-elevation", worldMapping(true), {}},
      {"light-eye-skipped", worldMapping(false), {}},
      {"slot-off-by-one",
       [](const Rsm&, const GoldenParams& p) {
         const MlbSlotMap map(p.estimate.slots);
         GoldenHooks h;
         h.slotMapping = [map](float dx, float dy, float dz) { return map.slot(dx, dy, dz) + 1; };
         return h;
       },
       {}},
      {"algorithm-2", {}, [](GoldenParams& p) { p.estimate.variant = MlbVariant::Basic; }},
  };
}

void decisionFaults(const FaultEvidence& e, const Image& port, const Image& ref, std::vector<FaultSuggestion>& out) {
  const double own = Differs(port, ref, kIndirect).share();
  if (e.sources && e.params && e.params->estimate.method == EstimateMethod::Mlb) {
    for (const Hypothesis& h : decisionHypotheses()) {
      GoldenParams params = *e.params;
      if (h.params) h.params(params);
      const Image replay = replayIndirectRawWith(
          *e.sources, params, [&](const Rsm& rsm) { return h.hooks ? h.hooks(rsm, params) : GoldenHooks{}; });
      const double left = Differs(port, replay, kIndirect).share();
      if (left < 0.5 * own)
        out.push_back(suggestion(h.fault, 1 - left,
                                 "rsmref with this bug reproduces the port's decisions in " + percent(1 - left) +
                                     " of the lit pixels (" + percent(1 - own) + " without it)"));
    }
    if (!out.empty()) return;
  }
  const int p = port.requireChannel(kIndirect + ".R"), r = ref.requireChannel(kIndirect + ".R");
  const Differs differs(port, ref, kIndirect);
  const double dimmer =
      shareOf(port, ref, differs, [&](int x, int y) { return sum3(port, x, y, p) < sum3(ref, x, y, r); });
  out.push_back(suggestion("buffer-per-pixel", 0.5 + 0.5 * dimmer,
                           "the samples are right and no slot mapping or Algorithm 2 reproduces the decisions; " +
                               percent(dimmer) + " of the differing pixels are darker (more light blocked)"));
}

// Share of the RSM values that differ from the golden's where the port's is the smaller in magnitude: ½ for
// rounding to nearest, 1 for stores truncated toward zero.
double truncatedShare(const Image& port, const Image& golden) {
  int64_t n = 0, k = 0;
  for (const std::string& c : port.channels) {
    const int p = port.channelIndex(c), g = golden.channelIndex(c);
    if (g < 0 || c == kMask) continue;
    for (int y = 0; y < std::min(port.height, golden.height); ++y)
      for (int x = 0; x < std::min(port.width, golden.width); ++x) {
        const float a = port.at(x, y, p), b = golden.at(x, y, g);
        if (a == b || !masked(port, x, y) || !masked(golden, x, y)) continue;
        ++n;
        k += std::fabs(a) < std::fabs(b) ? 1 : 0;
      }
  }
  return n < 16 ? 0.0 : double(k) / double(n);
}

void indirectRawFaults(const FaultEvidence& e, const Image& port, const Image& ref, std::vector<FaultSuggestion>& out) {
  const Image *portRsm = find(e.port, StageId::Rsm), *goldenRsm = find(e.golden, StageId::Rsm);
  if (e.params && e.params->fp16 && portRsm && goldenRsm) {
    const double truncated = truncatedShare(*portRsm, *goldenRsm);
    if (truncated > 0.9)
      out.push_back(
          suggestion("fp16-truncation", truncated,
                     "where the port's fp16 RSM differs from the golden's it is the smaller in magnitude in " +
                         percent(truncated) + " of the values (rounding to nearest gives half)"));
  }
  // The shaded point's depth is the port's own G-buffer's at the pixel (its replay has exactly that), whatever
  // came from upstream.
  const Image* rp = find(e.replay, StageId::IndirectRaw);
  const Image& own = rp ? *rp : ref;
  const int pd = port.requireChannel(kDepth), rd = own.requireChannel(kDepth);
  const double moved = shareOf(
      port, own, [](int, int) { return true; },
      [&](int x, int y) {
        return std::fabs(port.at(x, y, pd) - own.at(x, y, rd)) > 1e-5f * std::max(1.0f, std::fabs(own.at(x, y, rd)));
      });
  if (moved > 0.1)
    out.push_back(suggestion(
        "normalized-gbuffer-lookup", 0.5 + 0.5 * moved,
        "the shaded point's depth differs from the G-buffer's at that pixel in " + percent(moved) + " of the pixels"));
  const Differs samples(port, ref, kIndirectNoVis);
  const double sampleShare = samples.share();
  if (sampleShare <= 0.005) {
    if (out.empty() && Differs(port, ref, kIndirect).share() > 0.005) decisionFaults(e, port, ref, out);
    return;
  }
  const int pn = port.requireChannel(kIndirectNoVis + ".R"), rn = ref.requireChannel(kIndirectNoVis + ".R");
  const double timesPi = shareOf(
      port, ref, [&](int x, int y) { return samples.lit(x, y); },
      [&](int x, int y) {
        const double a = sum3(port, x, y, pn), b = sum3(ref, x, y, rn);
        return b > 0 && std::fabs(a / b / glm::pi<double>() - 1) < 0.01;
      });
  if (timesPi > 0.5)
    out.push_back(
        suggestion("missing-inv-pi", timesPi,
                   "the port's irradiance is π times the golden's in " + percent(timesPi) + " of the lit pixels"));
  const auto onDiagonal = [&](int x, int y) { return x == y && samples.lit(x, y); };
  const double diagonal = shareOf(port, ref, onDiagonal, samples);
  const double offDiagonal = shareOf(
      port, ref, [&](int x, int y) { return x != y && samples.lit(x, y); }, samples);
  const bool diagonalLit = shareOf(port, ref, onDiagonal, [](int, int) { return true; }) > 0 || diagonal > 0;
  if (diagonalLit && offDiagonal > 0.3 && diagonal < 0.25 * offDiagonal)
    out.push_back(suggestion("hash-swapped", 1 - diagonal / offDiagonal,
                             "the samples differ in " + percent(offDiagonal) +
                                 " of the lit pixels off the diagonal and " + percent(diagonal) +
                                 " on it (x = y, where a swapped hash is the same)"));
  if (timesPi <= 0.5)
    out.push_back(
        suggestion("half-texel-offset", 0.5 + 0.2 * sampleShare,
                   "the samples differ in " + percent(sampleShare) +
                       " of the lit pixels, by no constant factor: the texels retrieved are not the contract's"));
}

void indirectFaults(const Image& port, const Image& ref, std::vector<FaultSuggestion>& out) {
  const int p = port.requireChannel(kIndirect + ".R"), r = ref.requireChannel(kIndirect + ".R");
  const auto lit = [&](int x, int y) { return sum3(ref, x, y, r) > 0; };
  const double brighter =
      shareOf(port, ref, lit, [&](int x, int y) { return sum3(port, x, y, p) > 1.02f * sum3(ref, x, y, r); });
  if (brighter > 0.8)
    out.push_back(suggestion("blur-unnormalized", brighter,
                             "the port is brighter than rsmref's blur of its own indirect_raw in " + percent(brighter) +
                                 " of the pixels (Σ w > 1)"));
  else
    out.push_back(suggestion("upsample-weights-swapped", 1 - brighter,
                             "indirect differs from rsmref's upsampling of the port's own indirect_raw without a "
                             "common gain (" +
                                 percent(brighter) + " of the pixels brighter)"));
}

void finalFaults(const Image& port, const Image& ref, std::vector<FaultSuggestion>& out) {
  const int p = port.requireChannel(kFinal + ".R"), r = ref.requireChannel(kFinal + ".R");
  const int d = ref.requireChannel(kRadianceDirect + ".R");
  const auto lit = [&](int x, int y) { return sum3(ref, x, y, d) > 0; };
  const double twice = shareOf(port, ref, lit, [&](int x, int y) {
    const float extra = sum3(port, x, y, p) - sum3(ref, x, y, r), direct = sum3(ref, x, y, d);
    return std::fabs(extra - direct) <= 1e-3f * std::max(direct, 1e-6f);
  });
  if (twice > 0.5)
    out.push_back(
        suggestion("direct-twice", twice,
                   "final exceeds the golden by exactly L_dir in " + percent(twice) + " of the directly lit pixels"));
}

}  // namespace

std::vector<FaultSuggestion> suggestFaults(const FaultEvidence& e) {
  std::vector<FaultSuggestion> out;
  if (e.firstFailingStage.empty() || !e.stages) return out;
  const StageResult* s = stage(e, e.firstFailingStage);
  const auto ids = {StageId::Rsm, StageId::GBuffer, StageId::IndirectRaw, StageId::Indirect, StageId::Final};
  for (StageId id : ids) {
    if (contractStage(id).name != e.firstFailingStage) continue;
    const Image* port = find(e.port, id);
    // An estimator stage is compared with its replay where it fails against it: that isolates the stage's own
    // error; where it matches its replay, what failed came from upstream and the golden shows it.
    bool ownError = false;
    if (s)
      for (const analysis::MetricResult& m : s->metrics)
        ownError |= m.against == "replay" && m.verdict == Verdict::Fail;
    const Image* ref = ownError && find(e.replay, id) ? find(e.replay, id) : find(e.golden, id);
    if (!port || !ref || !s) return out;
    try {
      if (id == StageId::Rsm && failed(*s, "position")) rsmFaults(*port, *ref, out);
      if (id == StageId::GBuffer && failed(*s, "shadow")) gbufferFaults(*port, *ref, out);
      if (id == StageId::IndirectRaw) indirectRawFaults(e, *port, *ref, out);
      if (id == StageId::Indirect) indirectFaults(*port, *ref, out);
      if (id == StageId::Final) finalFaults(*port, *ref, out);
    } catch (const Error&) {
      return {};  // a channel a test needs is absent: no suggestion rather than a guess
    }
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const FaultSuggestion& a, const FaultSuggestion& b) { return a.match > b.match; });
  if (out.size() > 2) out.resize(2);
  return out;
}

std::string suggestionLine(const FaultSuggestion& s) {
  return "looks like: " + s.fault + " (" + s.section + "): " + s.what + " — " + s.evidence;
}

}  // namespace rsmref
