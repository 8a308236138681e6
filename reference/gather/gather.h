#pragma once
// The ground truth (thesis 5.2, the reference image every approximation is measured against): the one-bounce
// indirect irradiance of every G-buffer pixel x (normal n) from every valid RSM texel p (pixel light, VPL),
//
//   E_ind(x)       = Σ_p Φ_p · G(x, n; x_p, n_p, A_p) · V(x, x_p)
//   E_ind_novis(x) = Σ_p Φ_p · G(x, n; x_p, n_p, A_p)
//
// with G = vplGeometryTerm (common/core/vpl_kernel.h, the one definition of the kernel) and V from an Embree
// occlusion ray. Both sums come from one pass: the no-visibility sum costs no rays.
//
// Rays. A pair whose cosine terms are not both positive (G = 0) is culled before any ray is cast. The segment
// runs between the ray ends of ray_ends.h: each end lifted by ε along its normal and moved off any other
// surface it lies on (a crease, a contact) to the side its viewer sees it from; ε = rayEpsilon, by default
// kAutoRayEpsilonScale × the scene bounds' diagonal. Rays are cast in coherent packets of 8 (rtcOccluded8):
// for each VPL in turn, every pixel of a tile, pixels in Morton order (../shared/NOTES.md: per-VPL grouping
// of Morton-ordered pixels is Embree's fastest case).
//
// Near field. Within nearFieldTexels texel sizes of a shading point a VPL (physical kernel) is the patch its
// texel covers, with the exact polygon irradiance (texelPatchGeometryTerm) instead of the point form.
//
// Determinism. Each pixel accumulates its terms in double precision in one fixed order (VPLs in RSM
// row-major order), whatever tile size, thread count or packet boundaries, so the result is bit-identical
// for any number of threads and for any split of the tile list (checkpoint/resume, --tile i/N + merge).
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"
#include "reference/gather/certain_visibility.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/light_tree.h"
#include "reference/gather/ray_ends.h"
#include "reference/gather/texel_refinement.h"

namespace rsmref {

// Default ray offset ε as a fraction of the scene bounds' diagonal (1e-4: 0.3 mm in a 3 m Cornell box, 3 mm
// in a 30 m hall). Large enough to clear float error in G-buffer and RSM positions, small enough not to let
// rays slip under occluders that touch the receiving surface (a wall standing on a floor).
constexpr float kAutoRayEpsilonScale = 1e-4f;
// The largest ε accepted, as a fraction of the same diagonal.
constexpr float kMaxRayEpsilonScale = 1e-2f;
// The ε a gather uses: the requested one where given (≥ 0), else kAutoRayEpsilonScale × the scene's diagonal.
inline float resolvedRayEpsilon(float requested, float sceneScale) {
  return requested >= 0.0f ? requested : kAutoRayEpsilonScale * sceneScale;
}

// At 4 texel sizes the point form (with its disc term) and the patch differ by 2.8 % of that pair's term on
// average (10 % at worst, grazing); the few pairs on that ring make a seam of about 0.1 % of E, and against
// Mitsuba 3 the image is as close as with 8 (docs/results.md) at a quarter of the patches' cost.
constexpr float kDefaultNearFieldTexels = 4.0f;

// The certified mode's tolerance ε: 0, or in [kMinTolerance, kMaxTolerance]. Below 1e-4 the float rounding of the
// outputs (which the bound also covers) would be a tenth of ε; above 1/2 a value within ε of itself is no reference.
constexpr float kMinTolerance = 1e-4f;
constexpr float kMaxTolerance = 0.5f;

struct GatherOptions {
  VplKernel kernel;
  bool visibility = true;    // false: V = 1 (the original RSM's assumption), E_ind = E_ind_novis, no rays
  float rayEpsilon = -1.0f;  // world units; < 0: kAutoRayEpsilonScale × scene diagonal
  int tileSize = 16;         // pixels; the unit of scheduling, checkpointing and --tile slicing
  // Physical kernel: a pixel light closer to a shading point than this many texel sizes (√A_p) is the patch its
  // texel covers (texelPatchGeometryTerm), not a point; 0 = the point form everywhere. Not for the thesis kernel.
  float nearFieldTexels = kDefaultNearFieldTexels;
  // The near field's polygon term in float with a polynomial atan (texelPatchGeometryTermOf<float>) instead of
  // double: faster, within 3.6e-4 of the double term (tests/test_core_patch_term.cpp), not the default's bits.
  bool nearFieldFloat = false;
  // > 0: only the pixel lights inside the estimator's window of r_max = windowRmax RSM widths around each
  // shading point's projection (common/estimate/estimator_window.h; `rsmref reference --window-of`). 0: all.
  float windowRmax = 0.0f;
  // Skip the rays of pairs whose visibility is certain (certain_visibility.h): the same sums, bit for bit, fewer
  // rays. Off: every pair with G > 0 casts its ray (for tests and benchmarks of the rule itself).
  bool certainVisibility = true;
  // The certified mode (certified_gather.h): > 0: each pixel's E_ind within tolerance × its value, proven, and the
  // bound written per pixel (E_ind_bound); 0: the exact sum with a bound of 0; < 0 (default): the exact sum alone.
  float tolerance = -1.0f;
  // The certified mode: a tile whose cut is on course to cost more than the exact sum is summed exactly
  // (certified_gather.h). false (tests only): every tile is cut.
  bool exactWhenCheaper = true;
};

// Pixel lights are grouped for the proofs of certain visibility in blocks of this many RSM texels squared, and where
// a block's proof fails, in its sub-blocks of kCertainSubBlockTexels squared (within it).
constexpr int kCertainBlockTexels = 8;
constexpr int kCertainSubBlockTexels = 4;

// Integer counters, summed exactly (they do not depend on the thread count either).
struct GatherCounters {
  uint64_t pairs = 0;         // (pixel, VPL) pairs considered
  uint64_t culled = 0;        // pairs with G = 0 (a cosine ≤ 0): no ray
  uint64_t raysCast = 0;      // occlusion rays cast (= pairs − culled − raysCertain with visibility on, else 0)
  uint64_t raysOccluded = 0;  // pairs whose segment is occluded: rays that hit something, and proven occlusions
  // Pairs with G > 0 whose ray was not cast: visibility was certain (certain_visibility.h), of them
  // raysCertainOccluded proven occluded, and of those raysCertainSplit by the two halves of a split quad. Not in
  // checkpoints: they count the tiles rendered in this run.
  uint64_t raysCertain = 0, raysCertainOccluded = 0, raysCertainSplit = 0;
  // The certified mode: pixel-light terms summed exactly, and clusters whose bound was taken. Not in checkpoints.
  uint64_t termsEvaluated = 0, clustersBounded = 0;
  // The certified mode: tiles summed exactly because their cut would have cost more (certified_gather.h).
  uint64_t tilesSummedExactly = 0;
  void add(const GatherCounters& o) {
    tilesSummedExactly += o.tilesSummedExactly;
    termsEvaluated += o.termsEvaluated;
    clustersBounded += o.clustersBounded;
    raysCertain += o.raysCertain;
    raysCertainOccluded += o.raysCertainOccluded;
    raysCertainSplit += o.raysCertainSplit;
    pairs += o.pairs;
    culled += o.culled;
    raysCast += o.raysCast;
    raysOccluded += o.raysOccluded;
  }
};

// One finished tile: values for the tile's pixels, row-major within the tile ((x1 − x0) × (y1 − y0)); zero
// for invalid pixels.
struct TileResult {
  int index = -1;
  std::vector<glm::vec3> eInd, eIndNoVis;
  GatherCounters counters;
  // Several lights (gather_set.h): each light's values, light-major (light l, local pixel i at l · pixels + i);
  // empty for one light.
  std::vector<glm::vec3> lightInd, lightIndNoVis;
  // The certified mode: per pixel the bound of |E_ind − exact| (and of E_ind_novis's error); empty otherwise.
  std::vector<glm::vec3> eIndBound;
};

struct GatherProgress {
  int tilesDone = 0, tilesTotal = 0;       // of this run's tile list (tiles loaded from a checkpoint count as done)
  uint64_t pairsDone = 0, pairsTotal = 0;  // pairs rendered / to render in this run (excludes loaded tiles)
  uint64_t raysCast = 0;                   // rays cast in this run so far
  double seconds = 0.0;                    // since the run started
};

// What to render and whom to tell. Default: every tile, nobody told.
struct GatherRun {
  std::vector<int> tiles;                                 // tile indices to render (empty: all)
  const std::map<int, TileResult>* completed = nullptr;   // tiles already done (a checkpoint): copied, not rendered
  std::function<void(const TileResult&)> onTileDone;      // called once per rendered tile, never concurrently
  std::function<void(const GatherProgress&)> onProgress;  // called after each tile, never concurrently
  int stopAfterTiles = -1;  // test hook (a simulated interrupt): render at most this many tiles, then stop
  const std::atomic<bool>* cancel = nullptr;  // when it turns true (Ctrl-C), tiles in flight finish, no new ones start
};

struct GatherResult {
  int width = 0, height = 0, tileSize = 0;
  std::vector<glm::vec3> eInd, eIndNoVis;  // per G-buffer pixel, row-major
  // Several lights: per light the same images (empty for one light).
  std::vector<std::vector<glm::vec3>> lightInd, lightIndNoVis;
  std::vector<glm::vec3> eIndBound;  // options.tolerance >= 0: per pixel the bound of E_ind's error; else empty
  std::vector<uint8_t> tileDone;     // per tile: 1 when its values are present
  bool complete = false;             // every requested tile is done
  GatherCounters counters;           // of every done tile (tiles loaded from a checkpoint included)
  GatherCounters renderedCounters;   // of the tiles rendered in this run only (what seconds measured)
  int tilesLoaded = 0;               // tiles taken from GatherRun::completed
  double seconds = 0.0;              // wall time of this run
  double cpuSeconds = 0.0;           // process CPU time of this run (all threads): steadier on a shared machine
  int threads = 0;                   // TBB concurrency of this run
  size_t vplCount = 0;               // valid RSM texels
  float rayEpsilon = 0.0f;           // the ε used
  int splitTexels = 0, subsampledTexels = 0;  // near field: texels on a discontinuity (texel_refinement.h)
};

// The gather over one (scene, RSM, G-buffer) triple; thread-safe, keeps references to its inputs.
class Gather {
 public:
  Gather(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer, const GatherOptions& options);

  int tileCount() const { return rsmref::tileCount(gbuffer_.width, gbuffer_.height, options_.tileSize); }
  Tile tile(int index) const { return tileAt(gbuffer_.width, gbuffer_.height, options_.tileSize, index); }
  size_t vplCount() const { return vplP_.size(); }
  const GBuffer& gbuffer() const { return gbuffer_; }
  const TexelRefinement& refinement() const { return refinement_; }
  float rayEpsilon() const { return rayEpsilon_; }
  const GatherOptions& options() const { return options_; }
  // Number of (pixel, VPL) pairs in a tile: its valid pixels × vplCount().
  uint64_t tilePairs(int index) const;

  TileResult renderTile(int index) const;

  // A tile's valid pixels in the order renderTile sums them (Morton): their local indices (row-major in the tile),
  // shading points, normals and ray ends.
  void tilePoints(int index, std::vector<uint32_t>& local, std::vector<glm::vec3>& pShade,
                  std::vector<glm::vec3>& nShade, std::vector<glm::vec3>& rayEnd) const;

  // The certified mode (certified_gather.h). The light tree over this gather's pixel lights (built when
  // options().tolerance > 0), and the exact term of one pixel light v at one point as gatherSet sums it: its
  // refined texel's sub-texels, its near-field patch or the point form, each ray cast on its own.
  const LightTree& lightTree() const { return lightTree_; }
  // The lights the tree is over (positions, normals, fluxes, areas; no near-field boxes), for clusterMoments.
  LightTreeInput lightTreeInput() const {
    return {vplP_.data(), vplN_.data(), vplFlux_.data(), vplArea_.data(), nullptr, nullptr, vplP_.size()};
  }
  void addLightTerm(size_t v, const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& rayEnd,
                    glm::dvec3& acc, glm::dvec3& accNoVis, GatherCounters& counters) const;
  // The same for the refined texels that have no pixel light of their own (near field only).
  void addUnclusteredTerms(const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& rayEnd, glm::dvec3& acc,
                           glm::dvec3& accNoVis, GatherCounters& counters) const;

  // The same sums at arbitrary points (an irradiance meter): pShade[i] with unit normal nShade[i]. Points
  // are evaluated in parallel chunks; each point's sum has the same fixed order as a pixel's.
  void gatherPoints(const std::vector<glm::vec3>& pShade, const std::vector<glm::vec3>& nShade,
                    std::vector<glm::dvec3>& eInd, std::vector<glm::dvec3>& eIndNoVis, GatherCounters& counters) const;

 private:
  // Accumulates the sums for count points (positions, normals, ray end points) into acc / accNoVis. windowUv:
  // with a window (options().windowRmax > 0), each point's RSM texel coordinates (NaN behind the light).
  void gatherSet(const glm::vec3* pShade, const glm::vec3* nShade, const glm::vec3* rayEnd, size_t count,
                 glm::dvec3* acc, glm::dvec3* accNoVis, GatherCounters& counters,
                 const glm::vec2* windowUv = nullptr) const;
  // The RSM texel coordinates of each point for the window (estimator_window.h), NaN where it has none.
  std::vector<glm::vec2> windowCoordinates(const glm::vec3* pWorld, size_t count) const;

  // Certain visibility: the VPLs' blocks and sub-blocks and their boxes, from their texels and ray origins.
  void groupVplBlocks();
  // Appends texel's near-field patch (or none) for the VPL just added.
  void addNearField(const Rsm& rsm, size_t texel);
  // The term of VPL v at a survivor: the patch's where it is within the near field, else pointTerm.
  float nearFieldTerm(size_t v, const glm::vec3& pShade, const glm::vec3& nShade, float pointTerm) const;
  // The certified mode: the light tree, each VPL's near field a box outside which it is a point.
  void buildLightTree();
  // One term c from a light whose ray leaves from origin: with visibility when its ray passes.
  void addSingleTerm(const glm::vec3& origin, const glm::vec3& rayEnd, const glm::vec3& c, glm::dvec3& acc,
                     glm::dvec3& accNoVis, GatherCounters& counters) const;
  // A refined texel's sub-texel lights at one point within its near field.
  void addRefinedTerms(const RefinedTexel& rt, const glm::vec3& pShade, const glm::vec3& nShade,
                       const glm::vec3& rayEnd, glm::dvec3& acc, glm::dvec3& accNoVis, GatherCounters& counters) const;

  const EmbreeScene& scene_;
  const GBuffer& gbuffer_;
  GatherOptions options_;
  float rayEpsilon_ = 0.0f;
  // Valid RSM texels, compacted, in RSM row-major order (the fixed summation order).
  std::vector<glm::vec3> vplP_, vplN_, vplFlux_, vplRayOrigin_;
  std::vector<float> vplArea_;
  // Near field: per VPL the squared distance within which it is a patch (0: never), and the patch's corners.
  std::vector<float> vplNearD2_;
  std::vector<std::array<glm::vec3, 4>> vplPatch_;
  std::vector<float> vplPatchArea_;
  glm::dmat4 worldFromClip_{0.0};  // of the RSM's light, for the patches
  // Texels on a discontinuity of the RSM, resolved into sub-texels for the near field (texel_refinement.h):
  // per VPL the index of its refined texel or -1, and the refined texels that have no VPL of their own.
  TexelRefinement refinement_;
  std::vector<int> refinedOfVpl_;
  std::vector<int> refinedWithoutVpl_;
  ViewerSide cameraSide_;  // which side of a surface the G-buffer's pixels are seen from
  // The estimator's window (options_.windowRmax > 0): the RSM's projection, R in texels, each VPL's texel.
  glm::mat4 lightClipFromWorld_{1.0f};
  int rsmWidth_ = 0, rsmHeight_ = 0;
  float windowTexels_ = 0.0f;
  std::vector<glm::ivec2> vplTexel_;
  // Certain visibility: per VPL its block of kCertainBlockTexels² texels and its sub-block, per block and per
  // sub-block the box of its ray origins (a sub-block's within its block's).
  std::vector<uint32_t> vplBlock_, vplSubBlock_;
  std::vector<OrientedBox> blockBox_, subBlockBox_;
  // Each sub-block's ray origins, [subBlockFirst_[sb], subBlockFirst_[sb + 1]) of subBlockOrigins_.
  std::vector<glm::vec3> subBlockOrigins_;
  std::vector<uint32_t> subBlockFirst_;
  LightTree lightTree_;
};

// A 1×1 G-buffer without a surface: what a gather that only evaluates points (gatherPoints) is built over.
inline GBuffer pointsOnlyGBuffer() {
  GBuffer g;
  g.width = g.height = 1;
  g.pWorld.assign(1, glm::vec3(0));
  g.nWorld.assign(1, glm::vec3(0, 1, 0));
  g.valid.assign(1, 0);
  return g;
}

// The tiles of slice i of n (0 ≤ i < n): tiles t with t mod n = i, so every slice gets a fair share of
// every region of the image.
std::vector<int> sliceTiles(int tileCount, int slice, int sliceCount);

// The tiles in an order each of whose prefixes is spread over the whole list (positions in bit-reversed order), so
// that the time per pair of the tiles done so far estimates that of the rest (an honest ETA: in image order a
// cheap top half made it read 10 s at 50 % when 25 s remained). The order changes no value: tiles are independent.
std::vector<int> spreadOrder(const std::vector<int>& tiles);

// Renders the tiles of run (all by default) and assembles the per-pixel images.
GatherResult gatherReference(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer,
                             const GatherOptions& options, const GatherRun& run = {});

// Copies a finished tile's values into full-image arrays (result.eInd, or light's values of result.lightInd where
// light >= 0).
void storeTile(const Tile& tile, const TileResult& result, int imageWidth, std::vector<glm::vec3>& eInd,
               std::vector<glm::vec3>& eIndNoVis, int light = -1);
// The same for a tile's E_ind_bound (TileResult::eIndBound).
void storeTileBound(const Tile& tile, const std::vector<glm::vec3>& bound, int imageWidth,
                    std::vector<glm::vec3>& image);

}  // namespace rsmref
