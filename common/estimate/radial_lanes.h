#pragma once
// An accelerator of the plain gathers: Algorithm 1 (the radial pattern) with the micro linear buffer of
// Algorithms 2, 3 or 5 + 6 (radial_sampling.h), and the original RSM (rsm_gather.h), for eight shading points at
// once, one per SIMD lane, as a GPU runs them: lane l follows exactly the plain gather's sequence for its own
// pixel, near to far along each path, with a sample that is not retrieved
// (r > r_max, outside the RSM, texel without a surface) masked out instead of skipped. Every lane performs the
// scalar sampler's IEEE operations in its order (the kernel and the slot through the same lane templates,
// vplGeometryTermLanes and mlbSlotLanes), and a masked sample adds +0 to sums that are never −0, so each
// lane's sums are bit-identical to the scalar sampler's (test EstimateLanes.*). The micro linear buffer is held
// as a bit mask of used slots, which is what its values encode: every variant's ν is 1 exactly while the slot's
// value is still the initial 1 (Improved, Branchless: the slots of the earlier runs of one slot, since a
// propagated lookup keeps the run's first ν). The RSM reads are issued for a
// whole group of paths before any is used, so the cache misses of the eight pixels overlap.
#include <cstddef>
#include <cstdint>

#include "common/core/vpl_kernel.h"
#include "common/estimate/estimate_method.h"
#include "common/estimate/indirect_buffer.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/prepared_rsm.h"
#include "common/estimate/radial_pattern.h"
#include "common/estimate/rsm_pattern.h"

namespace rsmref {

constexpr int kRadialLanes = 8;
constexpr int kMaxRadialLaneSlots = 32;  // the micro linear buffer is a 32-bit mask per lane

struct RadialLanesSetup {
  EstimateMethod method = EstimateMethod::Mlb;
  MlbVariant variant = MlbVariant::Improved;  // mlb
  const RadialPatternParams* pattern = nullptr;
  VplKernel kernel;
  const MlbSlotMap* slotMap = nullptr;     // mlb
  const RsmPattern* rsmPattern = nullptr;  // rsm: the original RSM's pattern instead of the radial one
  const PackedTexel* texels = nullptr;
  int width = 0, height = 0;  // RSM texels
  float rmaxTexels = 0.0f;    // R
  bool withNoVis = true;      // mlb: also the sums without visibility (out.Enovis); false leaves Enovis as it is
};

// Eight shading points; a lane with active = false (no surface, behind the light, past the row's end) gives 0.
struct RadialLanesInput {
  uint32_t px[kRadialLanes] = {}, py[kRadialLanes] = {};  // indirect-buffer pixel (the hash's input)
  float s[kRadialLanes] = {}, t[kRadialLanes] = {};       // the projection, continuous RSM texel coordinates
  float pWorld[3][kRadialLanes] = {}, nWorld[3][kRadialLanes] = {}, pLightView[3][kRadialLanes] = {};
  bool active[kRadialLanes] = {};
};

struct RadialLanesOutput {
  float E[3][kRadialLanes] = {};       // with visibility (= Enovis without)
  float Enovis[3][kRadialLanes] = {};  // the same samples without visibility
};

// Whether radialPixelsLanes handles this radial / mlb configuration (paths up to 256 samples, at most 32 slots;
// the rsm pattern always);
// otherwise the caller samples pixel by pixel.
bool radialLanesSupported(const RadialPatternParams& pattern, int slots);

// Whether the lanes can address every record of an RSM of this many texels (byte offsets in 32 bits: up to 2^26
// texels, 8192²); larger RSMs are sampled pixel by pixel.
constexpr bool radialLanesAddressable(size_t texels) { return texels <= (size_t{1} << 26); }

// Best: the AVX2 build where the CPU has AVX2 (cpuHasAvx2), else the baseline (SSE2) build of the same code.
enum class LanesIsa { Best, Baseline };

// Adds the lanes' sample counts to stats (samples only; the caller counts pixels).
void radialPixelsLanes(const RadialLanesSetup& setup, const RadialLanesInput& in, RadialLanesOutput& out,
                       EstimatorStats& stats, LanesIsa isa = LanesIsa::Best);

}  // namespace rsmref
