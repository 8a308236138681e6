#pragma once
// Stage-by-stage validation of a GPU port's dumps against the golden stages (docs/port-contract.md,
// "Validation"). Each stage (rsm, gbuffer, indirect_raw, indirect, final, in pipeline order) has metrics; each
// metric turns a pair of images into a per-pixel error e(p) over the pixels valid in both (mask = 1), judged the
// way OpenImageIO's idiff judges an image:
//   a pixel warns when e > warn and fails when e > fail;
//   the metric FAILS when max e > hardfail, or when more than allowFailures pixels fail AND they are more than
//   failPercent % of the compared pixels; it WARNS when it does not fail and some pixel fails or more than
//   warnPercent % of the pixels warn; else it PASSES.
// Per-pixel errors (one definition each):
//   Euclid     |a − b| of a 3-vector (positions, world units)
//   Abs        max over the channels of |a_c − b_c| (depth in world units, albedo, shadow density)
//   Angle      angle between the two normals, atan2(|a × b|, a·b), degrees (independent of their lengths)
//   Length     | |a| − |b| | of a 3-vector (catches normals that are not normalised)
//   Relative   max over the channels of |a_c − b_c| / max(|b_c|, f · max_q |b_c(q)|), f = kRelativeFloorFraction
//              (flux, area, solid angle, irradiance, radiance: relative, but without exploding where b ≈ 0)
//   Flip       HDR-FLIP of the RGB triplet (analysis/flip.h, exposures from the golden image)
//   Coverage   |mask_a − mask_b| over every pixel (1 where one has a surface and the other not)
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/image.h"

namespace rsmref::analysis {

inline constexpr double kRelativeFloorFraction = 1e-3;
// Decision-level judgement of indirect_raw (Judgement::Decisions, docs/port-contract.md §17): a pixel's sum
// "differs" when its relative error exceeds kDecisionRounding (float rounding of ~150 summed kernel values is
// ~1e-6; one half-float ulp, for ports and goldens stored as fp16, is 4.9e-4…9.8e-4); only pixels that gathered
// light on either side count; the stage fails when more than kDecisionAllowFailures of them and more than
// kDecisionFailPercent % of them differ.
inline constexpr double kDecisionRounding = 1e-3;
inline constexpr double kDecisionFailPercent = 0.5;
inline constexpr int64_t kDecisionAllowFailures = 1;

enum class Verdict { Pass = 0, Warn = 1, Fail = 2, Absent = 3 };
const char* verdictName(Verdict v);

enum class MetricKind { Euclid, Abs, Angle, Length, Relative, Flip, Coverage };

struct Thresholds {
  double warn = 0, fail = 0;
  double failPercent = 0;  // % of the compared pixels allowed to fail
  double warnPercent = 0;  // % allowed to warn before the metric warns
  double hardFail = std::numeric_limits<double>::infinity();
  int64_t allowFailures = 0;  // failing pixels allowed whatever the percentage
};

// Which judgement a metric belongs to (docs/port-contract.md §17). A deterministic stage of a port that claims the
// contract's random numbers and stores at the golden's precision is judged by its decisions: indirect_raw's sums
// must match beyond float rounding in all but a few pixels (a sample on a texel edge or slot boundary within
// rounding). Otherwise (an fp16 port against an fp32 golden) the stage is judged with the allowances meant for
// noisy differences. --statistical replaces both with the mean tests of statistical.h.
enum class Judgement { Always, Allowance, Decisions };
const char* judgementName(Judgement j);

struct MetricSpec {
  std::string name;  // "position", "normal", "flux", ...
  MetricKind kind;
  std::vector<std::string> channels;  // e.g. {"P.X","P.Y","P.Z"} or {"depth"}
  std::string unit;                   // for the table ("m", "deg", "rel", "FLIP")
  Thresholds defaults;                // docs/port-contract.md, "Tolerances"
  Judgement judgement = Judgement::Always;
};

struct StageSpec {
  std::string name;  // "rsm" (file rsm.exr)
  std::vector<MetricSpec> metrics;
};

// Per-stage, per-metric thresholds, keyed by stage and metric name. The contract's stages, their metrics and
// default thresholds are contract/stages.h's; the overrides are read by contract/thresholds.h.
using ThresholdTable = std::map<std::string, std::map<std::string, Thresholds>>;

struct MetricResult {
  std::string name, unit;
  // What the port was compared with: "golden", or "replay" (rsmref's stage recomputed from the port's own
  // earlier stages, contract/replay.h).
  std::string against = "golden";
  // Of warnPixels and failPixels, those where the port matches its replay (error ≤ warn there): the difference
  // came from the port's earlier stages, within their tolerances (attributeUpstream). They count toward the
  // failure allowance, not toward a warning.
  int64_t upstreamWarnPixels = 0, upstreamFailPixels = 0;
  // Of warnPixels and failPixels of a rasterization stage, those on a geometric edge of the golden
  // (rasterEdgePixels), where which surface covers the pixel centre is up to the rasterizer (excuseEdgePixels).
  // Like upstream pixels they count toward the failure allowance, not toward a warning.
  int64_t edgeWarnPixels = 0, edgeFailPixels = 0;
  Thresholds thresholds;
  int64_t pixels = 0;  // compared
  int64_t warnPixels = 0, failPixels = 0;
  double worst = 0, mean = 0;
  int worstX = -1, worstY = -1;
  Verdict verdict = Verdict::Pass;
  std::vector<double> error;  // per pixel (0 where not compared)
  std::vector<uint8_t> compared;
};

struct StageResult {
  std::string name;
  Verdict verdict = Verdict::Absent;
  std::string downstreamOf;  // the first failing stage before this one, if any
  std::string note;
  Judgement judgement = Judgement::Allowance;  // which metrics were compared (Decisions for a decision-level stage)
  int width = 0, height = 0;
  std::vector<MetricResult> metrics;
};

// Reads one stage dump (a port's or a golden's EXR): readExr's header checks, then every value must be finite
// (requireFinitePixels). Throws InputError naming the file and the problem.
Image readStageDump(const std::string& path, int64_t maxPixels = int64_t(1) << 28);
// Throws InputError(file, "pixel (x, y) channel 'c' is NaN|+Inf|-Inf (and n more non-finite values)") at the
// first non-finite value in row-major order: a dump must not carry them, masked-out pixels included, since no
// stage of the contract produces one.
void requireFinitePixels(const Image& image, const std::string& file);

// Throws MismatchError (compare.h) when the sizes differ or either image lacks a channel the stage compares.
void checkStageComparable(const Image& port, const std::string& portFile, const Image& golden,
                          const std::string& goldenFile, const StageSpec& spec);

// Per-pixel error of one metric (the definitions above), and its verdict under th. halfStorage (either side
// stores fp16): each channel's difference is first reduced by one half ulp of the larger magnitude (halfUlp),
// the rounding two correct fp16 stores of nearly equal floats may differ by; Angle, Length, Flip and Coverage
// are not reduced.
MetricResult evaluateMetric(const Image& port, const Image& golden, const MetricSpec& spec, const Thresholds& th,
                            bool halfStorage = false);
// FAIL when the worst error is over hardfail or the failing pixels (upstream ones included) exceed the
// allowance; WARN when a pixel that is not upstream fails or too many warn; else PASS.
Verdict judge(MetricResult& m);
// Marks the pixels of vsGolden that warn but where the port matches its replay (vsReplay's error ≤ its warn
// threshold) as upstream, and judges again.
void attributeUpstream(MetricResult& vsGolden, const MetricResult& vsReplay);

// The pixels of a rasterization stage's golden (rsm, gbuffer) that lie on a geometric edge: the pixel or one of
// its 8 neighbours shows no surface while another does, or two of them (the pixel and a neighbour) differ in
// normal by more than kEdgeNormalDegrees, in linear depth by more than kEdgeDepthRelative of the pixel's, or in
// shadow density at all. Which triangle covers a pixel centre within the rasterizer's subpixel precision of an
// edge is implementation-defined (OpenGL 4.6 §14.6.1: a GPU snaps vertices to 4–8 subpixel bits, rsmref's
// rasterizer evaluates its edge functions in float), and a PCF tap on the shadow's edge flips with the
// position's rounding; a correct port shows the other surface, or the other tap, at some of these pixels.
inline constexpr double kEdgeNormalDegrees = 1.0;
inline constexpr double kEdgeDepthRelative = 0.01;
std::vector<uint8_t> rasterEdgePixels(const Image& golden);
// Marks the warning and failing pixels of every metric of s that lie on an edge as edge pixels, and judges again.
void excuseEdgePixels(StageResult& s, const std::vector<uint8_t>& edge);

// Compares the metrics of spec that apply under `judgement` (Always metrics and those of that judgement);
// judgement is Allowance or Decisions.
StageResult compareStage(const Image& port, const Image& golden, const StageSpec& spec, const ThresholdTable& table,
                         Judgement judgement = Judgement::Allowance, bool halfStorage = false);
// The same with the replay (docs/port-contract.md §17): the metrics of `judgement` against the golden, with
// upstream pixels attributed, then the metrics of `replayJudgement` against the replay (against = "replay"),
// which only a bug in this stage makes differ.
StageResult compareStageWithReplay(const Image& port, const Image& golden, const Image& replay, const StageSpec& spec,
                                   const ThresholdTable& table, Judgement judgement, Judgement replayJudgement,
                                   bool halfStorage = false);
// Whether a stage has metrics of the decision judgement (indirect_raw).
bool hasDecisionMetrics(const StageSpec& spec);

// Marks every stage after the first failing one as downstream of it; returns that stage's name ("" if none).
std::string assignBlame(std::vector<StageResult>& stages);
// 0 pass, 1 warn, 2 fail (the worst verdict of the present stages).
int exitCodeFor(const std::vector<StageResult>& stages);

nlohmann::json stageJson(const StageResult& s);
// The table printed by `rsmref validate` (stage, metric, worst pixel, counts, verdict).
std::string validateTable(const std::vector<StageResult>& stages);

}  // namespace rsmref::analysis
