#pragma once
// RSM sampling (thesis 4.4): per indirect-buffer pixel, gather pixel lights from the RSM around the shading
// point's projection. Algorithm 1 (radial pattern, optional visibility), Algorithm 5 (the same with minimal
// branches: every contribution evaluated and multiplied by clamp(ν, 0, 1)), and the original RSM (Dachsbacher
// & Stamminger 2005). Every contribution is w · Φ_p · vplGeometryTerm(kernel, …): the one kernel the reference
// gather uses (common/core/vpl_kernel.h).
//
// Algorithm 5 (its body was lost in the thesis's text extraction; reconstructed from thesis 4.4, which says: the
// slots start at 1, the slot value is looked up, decremented after the lookup, clamped to [0, 1] and multiplied
// with the contribution, which is always evaluated):
//    1: irradiance ⇐ 0
//    2: for each sampling direction θ do
//    3:   buffers[0..M−1] ⇐ 1; idx₋₁ ⇐ none                 (one micro linear buffer per path)
//    4:   for each sampling radius r along the path, near to far, do
//    5:     jitter θ and scale/jitter r; (u, v) ⇐ Cartesian(θ, r); samplePosition ⇐ proj_p + (u, v)
//    6:     if samplePosition is inside the RSM (and the texel holds a surface) then
//    7:       retrieve pixel light p at samplePosition
//    8:       ν ⇐ Algorithm 6 (lookup, then decrement; propagate ν₋₁ when idx = idx₋₁)
//    9:       w ⇐ weight of the sample;  E_p ⇐ Eq. 3.2 (the kernel)
//   10:       irradiance ⇐ irradiance + clamp(ν, 0, 1) · (w · E_p)
//   11:     end if
//   12:   end for
//   13: end for
//   14: return irradiance
// The bounds test at line 6 stays a branch, as in Algorithm 1 line 9: a texel outside the RSM has no data.
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/radial_pattern.h"
#include "common/estimate/rsm_pattern.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"

namespace rsmref {

enum class EstimateMethod { Rsm, Radial, Mlb };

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

struct EstimatorStats {
  uint64_t pixels = 0;            // indirect-buffer pixels showing a surface
  uint64_t pixelsBehindLight = 0; // shading points with light-clip w ≤ 0 (no projection: E = 0)
  uint64_t samplesRetrieved = 0;  // pixel lights retrieved (inside the RSM, valid texel, r ≤ r_max)
  uint64_t samplesOutside = 0;    // positions outside the RSM
  uint64_t samplesInvalid = 0;    // texels without a surface
  uint64_t samplesBeyondRmax = 0; // radial: r_k > r_max after the scale jitter
  uint64_t samplesOccluded = 0;   // mlb: visibility 0
};

// The indirect illumination buffer (thesis Fig. 4.4), at the indirect resolution.
struct IndirectBuffer {
  int width = 0, height = 0;
  std::vector<glm::vec3> irradiance;       // E_ind estimate (with the micro linear buffer for mlb), W/m²
  std::vector<glm::vec3> irradianceNoVis;  // the same samples without visibility
  std::vector<float> depth;                // the G-buffer's linear depth (thesis Fig. 4.4 packs it here)
  std::vector<uint8_t> valid;
  std::vector<int32_t> gbufferIndex;       // the G-buffer pixel each indirect pixel shades
  EstimatorStats stats;
};

// Indirect-buffer size for a G-buffer dimension: max(1, round(size · scale)).
int indirectDimension(int gbufferDimension, float scale);
// The G-buffer column/row an indirect pixel shades: floor(i · gbufferDim / indirectDim) — for scale 1/2 the
// top-left pixel of its 2×2 block (a port uses texelFetch at exactly this pixel).
inline int gbufferCoordinate(int i, int gbufferDim, int indirectDim) {
  return static_cast<int>((static_cast<int64_t>(i) * gbufferDim) / indirectDim);
}

// The RSM as the sampler reads it: one 64-byte record per texel (position, area, normal, flux, light-view
// position), so a retrieval touches one cache line (the records are 64-byte aligned). fp16 quantizes as an
// RGBA16F RSM would.
struct alignas(64) PackedTexel {
  float px, py, pz, area;
  float nx, ny, nz, valid;
  float fr, fg, fb, pad0;
  float lx, ly, lz, pad1;  // position in the light's eye space (for the elevation angle)
};

struct PreparedRsm {
  int width = 0, height = 0;
  glm::mat4 lightFromWorld{1.0f};
  glm::mat4 lightClipFromWorld{1.0f};
  std::vector<PackedTexel> texels;
};
PreparedRsm prepareRsm(const Rsm& rsm, bool fp16);

// The shading point x projected into the RSM: continuous texel coordinates (s, t) (texel (i, j) covers
// [i, i+1) × [j, j+1)) and x in the light's eye space. False when x is behind the light (clip w ≤ 0).
struct RsmProjection {
  float s = 0.0f, t = 0.0f;
  glm::vec3 pLightView{0.0f};
};
bool projectToRsm(const PreparedRsm& rsm, const glm::vec3& pWorld, RsmProjection& out);

// One retrieved sample, for tests and port debugging.
struct SampleRecord {
  int path = 0, k = 0;     // path j and index along it (rsm: path 0, k = pattern index)
  int texelX = 0, texelY = 0;
  float weight = 0.0f;     // texel²
  float geometry = 0.0f;   // vplGeometryTerm
  int slot = -1;           // mlb only
  float visibility = 1.0f;
};

class Estimator {
 public:
  Estimator(const Rsm& rsm, const EstimateOptions& options);

  const EstimateOptions& options() const { return options_; }
  const PreparedRsm& preparedRsm() const { return rsm_; }
  const RadialPatternParams& radialParams() const { return radial_; }
  const RsmPattern& rsmPattern() const { return pattern_; }
  const MlbSlotMap& slotMap() const { return slotMap_; }
  float rmaxTexels() const { return rmaxTexels_; }

  // Shading point x (world) with normal n, hashed as indirect pixel (px, py). trace, when given, receives every
  // retrieved sample. Returns false when x is behind the light (no projection).
  struct Result {
    glm::vec3 irradiance{0.0f}, irradianceNoVis{0.0f};
  };
  bool estimatePixel(uint32_t px, uint32_t py, const glm::vec3& pWorld, const glm::vec3& nWorld, Result& out,
                     EstimatorStats& stats, MicroLinearBuffer* mlb, std::vector<SampleRecord>* trace) const;

  // Every indirect pixel of the G-buffer at options().indirectScale, in parallel (deterministic tiles).
  // Schedule::Lanes samples eight pixels of a row at once (radial_lanes.h; radial and mlb, up to 256 samples
  // per path and 32 slots, else pixel by pixel) where the CPU has AVX2, and pixel by pixel where it has not
  // (faster there); LanesBaseline is the lanes' SSE2 build (for tests); PerPixel calls estimatePixel for every
  // pixel. All give the same bits (test
  // EstimateLanes.*); PerPixel is the baseline for tests and benchmarks.
  enum class Schedule { Lanes, LanesBaseline, PerPixel };
  IndirectBuffer estimate(const GBuffer& gbuffer, Schedule schedule = Schedule::Lanes) const;

 private:
  enum class Visibility { None, Basic, Improved, Branchless };
  struct RadialContext {
    float s, t;  // the projection, continuous texel coordinates
    glm::vec3 pLightView, pWorld, nWorld;
    const PackedTexel* texels;
    int W, H;
  };
  struct PixelSums {
    glm::vec3 E{0.0f}, Enovis{0.0f};
  };
  void estimateTileLanes(const GBuffer& g, const Tile& tile, bool avx2, IndirectBuffer& out,
                         EstimatorStats& stats) const;
  template <Visibility V>
  void radialPixel(const RadialContext& ctx, uint32_t px, uint32_t py, PixelSums& sums, EstimatorStats& stats,
                   MicroLinearBuffer* mlb, std::vector<SampleRecord>* trace) const;

  EstimateOptions options_;
  PreparedRsm rsm_;
  RadialPatternParams radial_;
  RsmPattern pattern_;
  MlbSlotMap slotMap_;
  float rmaxTexels_ = 0.0f;
};

}  // namespace rsmref
