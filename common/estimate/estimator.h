#pragma once
// The RSM sampling pass (thesis 4.4): per indirect-buffer pixel, gather pixel lights from the RSM around the
// shading point's projection, with one of three estimators (EstimateMethod): the original RSM (rsm_gather.h),
// the thesis's radial pattern without visibility (Algorithm 1) or with the micro linear buffer (Algorithms 1 + 2
// / 3, or 5 + 6: radial_sampling.h). Every contribution is w · Φ_p · vplGeometryTerm(kernel, …): the one kernel
// the reference gather uses (common/core/vpl_kernel.h). The Estimator holds the prepared inputs and runs the
// gathers over the indirect buffer, the plain definitions or their accelerators (Schedule).
#include <cstdint>
#include <functional>
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/estimate/estimate_method.h"
#include "common/estimate/indirect_buffer.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/prepared_rsm.h"
#include "common/estimate/radial_pattern.h"
#include "common/estimate/radial_sampling.h"
#include "common/estimate/rsm_pattern.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"

namespace rsmref {

// The sampling parameters' upper bounds (the parameter schema, common/contract/params.h, states them as ranges).
inline constexpr int kMaxPaths = 4096;
inline constexpr int kMaxSamplesPerPath = 4096;
inline constexpr int kMaxSlots = 1 << 22;
inline constexpr float kMaxRmax = 4.0f;  // a fraction of the RSM width

struct EstimateOptions {
  EstimateMethod method = EstimateMethod::Mlb;
  VplKernel kernel;
  // radial / mlb (thesis 4.4: 15 paths × 10 samples, 5 slots)
  int paths = 15;
  int samplesPerPath = 10;
  int slots = 5;
  MlbVariant variant = MlbVariant::Improved;
  float angleJitter = 0.5f;
  float scaleJitter = 0.2f;
  // rsm (Dachsbacher & Stamminger: about 400 samples)
  int rsmSamples = 400;
  RsmWeights weights = RsmWeights::Paper;
  // r_max as a fraction of the RSM width (texels = rmax · width).
  float rmax = 0.25f;
  uint32_t seed = 0;
  // Indirect buffer resolution relative to the G-buffer, per axis (thesis 4.4: 256² for 512²).
  float indirectScale = 0.5f;
  // Quantize the RSM inputs and the indirect buffer to half floats (thesis Figs. 4.2, 4.4: RGBA16F targets).
  bool fp16 = false;
};

// Indirect-buffer size for a G-buffer dimension: max(1, round(size · scale)).
int indirectDimension(int gbufferDimension, float scale);
// The G-buffer column/row an indirect pixel shades: floor(i · gbufferDim / indirectDim) — for scale 1/2 the
// top-left pixel of its 2×2 block (a port uses texelFetch at exactly this pixel).
inline int gbufferCoordinate(int i, int gbufferDim, int indirectDim) {
  return static_cast<int>((static_cast<int64_t>(i) * gbufferDim) / indirectDim);
}

// r_max in texels of an RSM of this width: options.rmax · width (each cube face of a point light: its own width).
inline float rmaxTexelsOf(const EstimateOptions& options, int rsmWidth) {
  return options.rmax * static_cast<float>(rsmWidth);
}

class Estimator {
 public:
  Estimator(const Rsm& rsm, const EstimateOptions& options);

  const EstimateOptions& options() const { return options_; }
  const PreparedRsm& preparedRsm() const { return rsm_; }
  const RadialPatternParams& radialParams() const { return radial_; }
  const RsmPattern& rsmPattern() const { return pattern_; }
  const MlbSlotMap& slotMap() const { return slotMap_; }
  float rmaxTexels() const { return rmaxTexels_; }

  // Shading point x (world) with normal n, hashed as indirect pixel (px, py), by the plain definition of the
  // method (mlb: with the variant and scratch buffer mlb; without one, radial). trace, when given, receives every
  // retrieved sample. Returns false when x is behind the light (no projection).
  using Result = RadialSums;
  bool estimatePixel(uint32_t px, uint32_t py, const glm::vec3& pWorld, const glm::vec3& nWorld, Result& out,
                     EstimatorStats& stats, MicroLinearBuffer* mlb, std::vector<SampleRecord>* trace) const;

  // Every indirect pixel of the G-buffer at options().indirectScale, in parallel (deterministic tiles), by one of
  // four schedules that give the same bits (test EstimateLanes.*):
  // - Plain: estimatePixel for every pixel, the plain definitions (radial_sampling.h, rsm_gather.h); the
  //   baseline of tests and benchmarks.
  // - PerPixel: the per-pixel accelerator (radial_sampling_fast.h) for radial and mlb, plain rsm.
  // - Lanes: eight pixels of a row at once (radial_lanes.h; up to 256 samples per path and 32 slots, else
  //   PerPixel) where the CPU has AVX2, else PerPixel (faster there).
  // - LanesBaseline: the lanes' SSE2 build (for tests).
  // withNoVis = false: E_ind only (irradianceNoVis left empty, the mlb lanes skip its sums), for a frame that
  // post-processes E_ind alone (postProcess with withNoVis = false, the thesis's pass); the same bits of E_ind.
  enum class Schedule { Lanes, LanesBaseline, PerPixel, Plain };
  IndirectBuffer estimate(const GBuffer& gbuffer, Schedule schedule = Schedule::Lanes, bool withNoVis = true) const;
  // Schedule::Plain with another slot mapping than the contract's (GoldenHooks::slotMapping: a planted fault);
  // the same as estimate(gbuffer) for rsm and radial.
  IndirectBuffer estimate(const GBuffer& gbuffer, const SlotMapping& slotMapping) const;

 private:
  // The gather of one shading point that projects into the RSM.
  using PixelGather = std::function<Result(const ShadingPoint& x, EstimatorStats& stats, MicroLinearBuffer& mlb)>;
  using TileGather = std::function<void(const Tile& tile, IndirectBuffer& out, EstimatorStats& stats)>;
  IndirectBuffer estimateTiles(const GBuffer& g, bool withNoVis, const TileGather& gatherTile) const;
  void estimateTilePixels(const GBuffer& g, const Tile& tile, const PixelGather& gather, IndirectBuffer& out,
                          EstimatorStats& stats) const;
  void estimateTileLanes(const GBuffer& g, const Tile& tile, bool avx2, IndirectBuffer& out,
                         EstimatorStats& stats) const;
  Result gatherPlain(const ShadingPoint& x, EstimatorStats& stats, MicroLinearBuffer* mlb,
                     const SlotMapping* slotMapping, std::vector<SampleRecord>* trace) const;
  RadialSampling radialSetup() const { return RadialSampling{&rsm_, radial_, options_.kernel}; }

  EstimateOptions options_;
  PreparedRsm rsm_;
  RadialPatternParams radial_;
  RsmPattern pattern_;
  MlbSlotMap slotMap_;
  float rmaxTexels_ = 0.0f;
};

}  // namespace rsmref
