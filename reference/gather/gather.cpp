#include "reference/gather/gather.h"

#include "reference/gather/gather_set.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <string>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "common/core/error.h"
#include "common/estimate/estimator_window.h"
#include "common/raster/texel_footprint.h"
#include "reference/gather/patch_terms.h"
#include "reference/gather/ray_ends.h"
#include "reference/gather/term_rows.h"

#include <glm/common.hpp>

namespace rsmref {

namespace {

// Interleaves the bits of x and y (x in the even bits): the Morton index of a pixel within a tile.
uint32_t mortonIndex(uint32_t x, uint32_t y) {
  auto spread = [](uint32_t v) {
    v &= 0xFFFF;
    v = (v | (v << 8)) & 0x00FF00FF;
    v = (v | (v << 4)) & 0x0F0F0F0F;
    v = (v | (v << 2)) & 0x33333333;
    v = (v | (v << 1)) & 0x55555555;
    return v;
  };
  return spread(x) | (spread(y) << 1);
}

// The most sub-texel lights of one refined texel (texel_refinement.h): every sub-texel a light of its own.
constexpr int kMaxRefinedLights = kRefinementSubdivisions * kRefinementSubdivisions;
// The most points gathered as one set.
constexpr size_t kMaxSetPoints = 1024;

// texelPatchGeometryTerm for a patch stored in floats (the VPLs' and the refined texels' lights): in double (the
// default), or in float where options.nearFieldFloat.
float patchTerm(bool inFloat, const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& nLight,
                const glm::vec3* corners, int count, float area) {
  if (inFloat) return texelPatchGeometryTermOf<float>(pShade, nShade, nLight, corners, count, area);
  glm::dvec3 c[kMaxPatchVertices];
  for (int k = 0; k < count; ++k) c[k] = glm::dvec3(corners[k]);
  return static_cast<float>(
      texelPatchGeometryTerm(glm::dvec3(pShade), glm::dvec3(nShade), glm::dvec3(nLight), c, count, area));
}

std::string shortNumber(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", double(v));
  return buf;
}

}  // namespace

Gather::Gather(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer, const GatherOptions& options)
    : scene_(scene), gbuffer_(gbuffer), options_(options) {
  const size_t texels = rsm.texelCount();
  if (rsm.width <= 0 || rsm.height <= 0 || rsm.pWorld.size() != texels || rsm.nWorld.size() != texels ||
      rsm.flux.size() != texels || rsm.area.size() != texels || rsm.valid.size() != texels)
    throw Error("gather: the RSM's arrays do not match its " + std::to_string(rsm.width) + "x" +
                std::to_string(rsm.height) + " size");
  const size_t pixels = gbuffer.pixelCount();
  if (gbuffer.width <= 0 || gbuffer.height <= 0 || gbuffer.pWorld.size() != pixels || gbuffer.nWorld.size() != pixels ||
      gbuffer.valid.size() != pixels)
    throw Error("gather: the G-buffer's arrays do not match its " + std::to_string(gbuffer.width) + "x" +
                std::to_string(gbuffer.height) + " size");
  if (options_.tileSize < 1 || options_.tileSize > 4096) throw Error("gather: tile size must be in [1, 4096]");
  if (std::isnan(options_.rayEpsilon) || std::isinf(options_.rayEpsilon))
    throw Error("gather: the ray epsilon " + shortNumber(options_.rayEpsilon) + " is not a finite number");
  rayEpsilon_ = resolvedRayEpsilon(options_.rayEpsilon, scene.sceneScale());
  if (!std::isfinite(rayEpsilon_)) throw Error("gather: the ray epsilon is not finite");
  // An offset of more than a hundredth of the scene lifts ray ends off what they should see, and would make every
  // triangle an adjacent surface of every point (ray_ends.h).
  if (rayEpsilon_ > kMaxRayEpsilonScale * scene.sceneScale())
    throw Error("gather: the ray epsilon " + shortNumber(rayEpsilon_) + " exceeds 1/100 of the scene's diagonal (" +
                shortNumber(scene.sceneScale()) + ")");
  if (!(options_.nearFieldTexels >= 0.0f && options_.nearFieldTexels <= 1000.0f))
    throw Error("gather: the near field must be 0 to 1000 texel sizes");
  if (!(options_.windowRmax >= 0.0f && std::isfinite(options_.windowRmax)))
    throw Error("gather: the window's r_max must be a finite number >= 0");
  if (!(options_.tolerance < 0.0f || options_.tolerance == 0.0f ||
        (options_.tolerance >= kMinTolerance && options_.tolerance <= kMaxTolerance)))
    throw Error("gather: the tolerance " + shortNumber(options_.tolerance) + " is not 0 or in [" +
                shortNumber(kMinTolerance) + ", " + shortNumber(kMaxTolerance) + "]");
  if (options_.tolerance > 0.0f && options_.windowRmax > 0.0f)
    throw Error("gather: a tolerance and the estimator's window do not combine (the window's sum is exact)");
  lightClipFromWorld_ = rsm.view.clipFromLight * rsm.view.lightFromWorld;  // as the estimator's (prepareRsm)
  rsmWidth_ = rsm.width;
  rsmHeight_ = rsm.height;
  windowTexels_ = options_.windowRmax * static_cast<float>(rsm.width);  // rmaxTexelsOf (estimator.h)

  std::vector<int> vplOfTexel(texels, -1);
  for (size_t i = 0; i < texels; ++i) {
    if (!rsm.valid[i]) continue;
    const glm::vec3 flux = rsm.flux[i];
    // A texel reflecting nothing adds nothing (and needs no rays).
    if (!(flux.x > 0.0f || flux.y > 0.0f || flux.z > 0.0f)) continue;
    vplOfTexel[i] = static_cast<int>(vplP_.size());
    vplP_.push_back(rsm.pWorld[i]);
    vplN_.push_back(rsm.nWorld[i]);
    vplFlux_.push_back(flux);
    vplArea_.push_back(rsm.area[i]);
    vplTexel_.push_back(glm::ivec2(static_cast<int>(i % rsm.width), static_cast<int>(i / rsm.width)));
    addNearField(rsm, i);
  }
  // Texels are seen from the light, pixels from the camera: each end leaves its surfaces to that side.
  vplRayOrigin_.resize(vplP_.size());
  liftRayEnds(scene, vplP_.data(), vplN_.data(), vplP_.size(), rayEpsilon_,
              ViewerSide::ofView(rsm.view.lightFromWorld, rsm.view.clipFromLight), vplRayOrigin_.data());
  cameraSide_ = ViewerSide::ofView(gbuffer.cameraFromWorld, gbuffer.clipFromCamera);
  if (options_.visibility && options_.certainVisibility) groupVplBlocks();
  refinedOfVpl_.assign(vplP_.size(), -1);
  if (options_.kernel.kind == KernelKind::Physical)
    refinement_ = refineDiscontinuities(scene, rsm, vplOfTexel, options_.nearFieldTexels, rayEpsilon_);
  for (size_t r = 0; r < refinement_.texels.size(); ++r) {
    const int v = refinement_.texels[r].vpl;
    if (v >= 0)
      refinedOfVpl_[static_cast<size_t>(v)] = static_cast<int>(r);
    else
      refinedWithoutVpl_.push_back(static_cast<int>(r));
  }
  if (options_.tolerance > 0.0f) buildLightTree();
}

void Gather::groupVplBlocks() {
  const int blocksX = (rsmWidth_ + kCertainBlockTexels - 1) / kCertainBlockTexels;
  const int blocksY = (rsmHeight_ + kCertainBlockTexels - 1) / kCertainBlockTexels;
  constexpr int kSubs = kCertainBlockTexels / kCertainSubBlockTexels;
  const int subsX = blocksX * kSubs;
  std::vector<std::vector<glm::vec3>> origins(static_cast<size_t>(blocksX) * blocksY),
      subOrigins(origins.size() * kSubs * kSubs);
  std::vector<glm::vec3> normal(origins.size(), glm::vec3(0.0f));
  vplBlock_.resize(vplP_.size());
  vplSubBlock_.resize(vplP_.size());
  for (size_t v = 0; v < vplP_.size(); ++v) {
    const size_t b = static_cast<size_t>(vplTexel_[v].y / kCertainBlockTexels) * blocksX +
                     static_cast<size_t>(vplTexel_[v].x / kCertainBlockTexels);
    const size_t sb = static_cast<size_t>(vplTexel_[v].y / kCertainSubBlockTexels) * subsX +
                      static_cast<size_t>(vplTexel_[v].x / kCertainSubBlockTexels);
    vplBlock_[v] = static_cast<uint32_t>(b);
    vplSubBlock_[v] = static_cast<uint32_t>(sb);
    if (origins[b].empty()) normal[b] = vplN_[v];  // a block on one plane gets a flat box in that plane's frame
    origins[b].push_back(vplRayOrigin_[v]);
    subOrigins[sb].push_back(vplRayOrigin_[v]);
  }
  blockBox_.resize(origins.size());
  for (size_t b = 0; b < origins.size(); ++b)
    blockBox_[b] = orientedBoxOf(origins[b].data(), origins[b].size(), normal[b]);
  subBlockBox_.resize(subOrigins.size());
  subBlockFirst_.assign(1, 0u);
  for (size_t sb = 0; sb < subOrigins.size(); ++sb) {
    subBlockOrigins_.insert(subBlockOrigins_.end(), subOrigins[sb].begin(), subOrigins[sb].end());
    subBlockFirst_.push_back(static_cast<uint32_t>(subBlockOrigins_.size()));
    const size_t b = (sb / subsX / kSubs) * blocksX + (sb % subsX) / kSubs;
    subBlockBox_[sb] = orientedBoxWithin(blockBox_[b], subOrigins[sb].data(), subOrigins[sb].size());
  }
}

void Gather::addNearField(const Rsm& rsm, size_t texel) {
  TexelPatch patch;
  float nearD2 = 0.0f;
  const bool wanted = options_.kernel.kind == KernelKind::Physical && options_.nearFieldTexels > 0.0f;
  if (wanted && rsm.view.width == rsm.width && rsm.view.height == rsm.height) {
    if (worldFromClip_ == glm::dmat4(0.0))
      worldFromClip_ = glm::inverse(glm::dmat4(rsm.view.clipFromLight) * glm::dmat4(rsm.view.lightFromWorld));
    const int x = static_cast<int>(texel % rsm.width), y = static_cast<int>(texel / rsm.width);
    // A footprint that disagrees with the texel's A_p (grazing texels, whose A_p is clamped) stays a point.
    if (texelFootprint(worldFromClip_, x, y, rsm.width, rsm.height, glm::dvec3(rsm.pWorld[texel]),
                       glm::dvec3(rsm.nWorld[texel]), patch) &&
        std::abs(patch.area / rsm.area[texel] - 1.0) < 0.25)
      nearD2 = options_.nearFieldTexels * options_.nearFieldTexels * rsm.area[texel];
  }
  vplNearD2_.push_back(nearD2);
  vplPatch_.push_back(
      {glm::vec3(patch.corner[0]), glm::vec3(patch.corner[1]), glm::vec3(patch.corner[2]), glm::vec3(patch.corner[3])});
  vplPatchArea_.push_back(static_cast<float>(patch.area));
}

uint64_t Gather::tilePairs(int index) const {
  const Tile t = tile(index);
  uint64_t validPixels = 0;
  for (int y = t.y0; y < t.y1; ++y)
    for (int x = t.x0; x < t.x1; ++x) validPixels += gbuffer_.valid[gbuffer_.index(x, y)] ? 1 : 0;
  return validPixels * vplP_.size();
}

std::vector<glm::vec2> Gather::windowCoordinates(const glm::vec3* pWorld, size_t count) const {
  std::vector<glm::vec2> uv(count, glm::vec2(std::numeric_limits<float>::quiet_NaN()));
  for (size_t i = 0; i < count; ++i)
    rsmTexelCoordinates(lightClipFromWorld_, rsmWidth_, rsmHeight_, pWorld[i], uv[i].x, uv[i].y);
  return uv;
}

void Gather::gatherSet(const glm::vec3* pShade, const glm::vec3* nShade, const glm::vec3* rayEnd, size_t count,
                       glm::dvec3* acc, glm::dvec3* accNoVis, GatherCounters& counters,
                       const glm::vec2* windowUv) const {
  // Outside the window (NaN coordinates: behind the light) a pair adds nothing, like a culled one.
  auto outsideWindow = [&](size_t i, int tx, int ty) {
    return windowUv && !estimatorWindowContains(windowUv[i].x, windowUv[i].y, tx, ty, windowTexels_);
  };
  const VplKernel kernel = options_.kernel;
  const bool visibility = options_.visibility;
  // Each pixel light's terms are a row over the set's points (term_rows.h), added to both sums in pixel-light order
  // once its rays are answered.
  TermRows rows(scene_.handle(), rayEnd, count, kMaxRefinedLights + 1);
  SetSums& sums = rows.withVisibility();
  SetSums& noVis = rows.withoutVisibility();
  for (size_t i = 0; i < count; ++i) {
    sums.x[i] = acc[i].x, sums.y[i] = acc[i].y, sums.z[i] = acc[i].z;
    noVis.x[i] = accNoVis[i].x, noVis.y[i] = accNoVis[i].y, noVis.z[i] = accNoVis[i].z;
  }
  uint64_t culled = 0, certain = 0, certainOccluded = 0, certainSplit = 0;

  // The set's bounding box, for culling whole sets behind a VPL's plane at once.
  glm::vec3 lower(std::numeric_limits<float>::max()), upper(-std::numeric_limits<float>::max());
  for (size_t i = 0; i < count; ++i) {
    lower = glm::min(lower, pShade[i]);
    upper = glm::max(upper, pShade[i]);
  }
  const glm::vec3 centre = 0.5f * (lower + upper), halfExtent = 0.5f * (upper - lower);
  const SetPointsSoa soa(pShade, nShade, count);
  // A set on one axis-aligned plane: pixel lights at or behind it add nothing (term_rows.h).
  const AxisPlane setPlane = axisPlaneOf(pShade, nShade, count);
  std::vector<uint32_t> survivorIndex(count + 8);  // positiveEntries' room
  // Per block of kEntryBlock points, the survivors before it (positiveEntries): the runs of kChunk and kSubChunk
  // points below are whole blocks, so a run's end is a look-up.
  std::vector<uint32_t> survivorBlock(count / kEntryBlock + 2);
  std::vector<uint32_t> nearIndex(count);
  std::vector<float> value(count);
  std::vector<uint32_t> termIndex(count + 8);
  // The near-field term of a patch light (its corners, or a point where it has none) at the points nearIndex[0, n)
  // (in nearPoints too where in float) into out: the same values as patchTerm (vplGeometryTerm) point by point.
  NearPoints nearPoints;
  auto nearTerms = [&](const glm::vec3* corners, int vertices, float patchArea, const glm::vec3& pLight,
                       const glm::vec3& nLight, float pointArea, size_t n, float* out) {
    const uint32_t* index = nearIndex.data();
    if (!corners) {
      for (size_t k = 0; k < n; ++k)
        out[k] = vplGeometryTerm(kernel, pShade[index[k]], nShade[index[k]], pLight, nLight, pointArea);
    } else if (options_.nearFieldFloat) {
      patchTermsFloat(nearPoints, PatchLight{corners, vertices, nLight, patchArea}, out);
    } else {
      for (size_t k = 0; k < n; ++k)
        out[k] = patchTerm(false, pShade[index[k]], nShade[index[k]], nLight, corners, vertices, patchArea);
    }
  };

  auto boxWithin = [&](const glm::vec3& p, float d2) {
    const glm::vec3 gap = glm::max(glm::abs(p - centre) - halfExtent, glm::vec3(0.0f));
    return glm::dot(gap, gap) < d2;
  };
  // The near field of a refined texel: its sub-texel pixel lights, a row each, for the points within its radius;
  // every term casts its ray (light by light, point by point: each light's rays share their origin, as a VPL's do).
  auto gatherRefined = [&](const RefinedTexel& rt) {
    if (rt.count == 0) return;
    const int n = static_cast<int>(rt.count);
    // Reserved before anything else, as the pair-by-pair order had it (a full queue casts its packet here).
    const size_t first = rows.reserve(n);
    size_t near = 0;
    for (size_t i = 0; i < count; ++i) {
      const glm::vec3 toCentre = pShade[i] - rt.centre;
      if (glm::dot(toCentre, toCentre) < rt.nearD2 && !outsideWindow(i, rt.texelX, rt.texelY))
        nearIndex[near++] = static_cast<uint32_t>(i);
    }
    if (near == 0) {
      rows.unreserve(n);
      return;
    }
    const size_t lo = nearIndex[0], hi = nearIndex[near - 1] + size_t(1);
    if (options_.nearFieldFloat) nearPoints.assign(pShade, nShade, nearIndex.data(), near);
    for (int s = 0; s < n; ++s) {
      const SubTexelLight& l = refinement_.lights[rt.first + s];
      float* row = rows.row(first + s);
      std::fill(row + lo, row + hi, 0.0f);
      nearTerms(l.patchArea > 0.0f ? l.patch.data() : nullptr, l.patchVertices, l.patchArea, l.p, l.n, l.pointArea,
                near, value.data());
      // The row's near entries (the others stay 0) and the points of its terms, in order, whose rays it queues.
      size_t terms = 0;
      for (size_t k = 0; k < near; ++k) {
        const float g = value[k];
        row[nearIndex[k]] = g > 0.0f ? g : 0.0f;
        termIndex[terms] = nearIndex[k];
        terms += g > 0.0f ? 1 : 0;
      }
      if (visibility) rows.rays(first + s, termIndex.data(), terms, l.rayOrigin);
    }
    for (int s = 0; s < n; ++s) rows.commit(first + s, refinement_.lights[rt.first + s].flux, lo, hi);
  };

  // Certain visibility per block of VPLs against this set's ray ends; where that fails, against each run of kChunk
  // consecutive points (an eighth of a tile's Morton order: a smaller, flatter box); where that fails with few
  // blockers, per sub-block against each run of kSubChunk points within the run, against those blockers alone
  // (certain_visibility.h: both boxes within the failed ones). -1: not yet tested, 0: not shown, 1: certain.
  constexpr size_t kChunk = 32, kSubChunk = 8;
  static_assert(kChunk % kEntryBlock == 0 && kSubChunk % kEntryBlock == 0, "runs of whole blocks");
  constexpr size_t kChunkBlocks = kChunk / kEntryBlock, kSubChunkBlocks = kSubChunk / kEntryBlock;
  const size_t blocks = (count + kEntryBlock - 1) / kEntryBlock;
  constexpr int kMaxBlockers = 24;
  const bool proveVisibility = visibility && !blockBox_.empty() && count > 0;
  const size_t chunks = (count + kChunk - 1) / kChunk, subChunks = (count + kSubChunk - 1) / kSubChunk;
  std::vector<OrientedBox> chunkBox, subChunkBox;
  const OrientedBox endBox = proveVisibility ? orientedBoxOf(rayEnd, count, nShade[0]) : OrientedBox();
  std::vector<int8_t> blockVisible(proveVisibility ? blockBox_.size() : 0, -1), chunkVisible;
  std::vector<int32_t> subVisible;
  // Per (block, chunk) whose proof failed: its blockers, [first, first + count) of blockerPool (count < 0: too many
  // to list).
  std::vector<std::pair<uint32_t, int32_t>> chunkBlockers;
  std::vector<uint32_t> blockerPool;
  // A set whose runs' hulls meet more than kMaxBlockers triangles kMaxOverflows times before any run is proven is
  // in a scene too cluttered for the proofs to pay (dabrovic-sponza: columns and arches everywhere): its remaining
  // runs cast their rays untried.
  constexpr size_t kMaxOverflows = 16;
  size_t overflows = 0, chunkProofs = 0;
  // Per block whose set-level proof failed: its blockers, [first, first + count) of setPool (count < 0: more than
  // kMaxSetBlockers). A run whose box is within the set's (the same frame) is tested against them alone.
  constexpr int kMaxSetBlockers = 64;
  std::vector<std::pair<uint32_t, int32_t>> setBlockers;
  std::vector<uint32_t> setPool;
  auto certainForSet = [&](size_t v) {
    if (!proveVisibility) return false;
    int8_t& state = blockVisible[vplBlock_[v]];
    if (state < 0) {
      if (setBlockers.empty()) setBlockers.assign(blockBox_.size(), {0u, -1});
      const uint32_t first = static_cast<uint32_t>(setPool.size());
      const int found = scene_.triangleTree().hullBlockers(endBox, blockBox_[vplBlock_[v]], kMaxSetBlockers, setPool);
      state = found == 0 ? 1 : 0;
      if (found < 0) setPool.resize(first);
      setBlockers[vplBlock_[v]] = {first, found};
    }
    return state == 1;
  };
  std::vector<bool> chunkInSet;
  auto certainForChunk = [&](size_t v, size_t c) {
    if (chunks < 2) return false;
    if (chunkBox.empty()) {
      for (size_t c = 0; c < chunks; ++c) {
        const size_t first = c * kChunk, n = std::min(kChunk, count - first);
        // On the set's first plane (the same frame): within the set's box, so within its hull.
        chunkInSet.push_back(nShade[first] == nShade[0]);
        chunkBox.push_back(chunkInSet.back() ? orientedBoxWithin(endBox, rayEnd + first, n)
                                             : orientedBoxOf(rayEnd + first, n, nShade[first]));
      }
      chunkVisible.assign(blockBox_.size() * chunks, -1);
      chunkBlockers.assign(blockBox_.size() * chunks, {0u, -1});
    }
    const size_t key = vplBlock_[v] * chunks + c;
    int8_t& state = chunkVisible[key];
    if (state < 0 && chunkProofs == 0 && overflows >= kMaxOverflows) return false;
    if (state < 0) {
      const uint32_t first = static_cast<uint32_t>(blockerPool.size());
      const TriangleTree& tree = scene_.triangleTree();
      const std::pair<uint32_t, int32_t> listed = setBlockers[vplBlock_[v]];
      const int found = chunkInSet[c] && listed.second >= 0
                            ? tree.blockersAmong(chunkBox[c], blockBox_[vplBlock_[v]], setPool.data() + listed.first,
                                                 size_t(listed.second), kMaxBlockers, blockerPool)
                            : tree.hullBlockers(chunkBox[c], blockBox_[vplBlock_[v]], kMaxBlockers, blockerPool);
      state = found == 0 ? 1 : 0;
      chunkProofs += state;
      if (found < 0) blockerPool.resize(first);
      overflows += found < 0 ? 1 : 0;
      chunkBlockers[key] = {first, found};
    }
    return state == 1;
  };
  // A run of kSubChunk points against a sub-block: 1 certain visibility, 2 certain occlusion (every segment crosses
  // the blocker that failed the hull or its other half, TriangleTree::occlusion), 3 + i: every segment crosses one
  // half of the quad splitOccluders[i] (each segment is then proven or cast), 0 none.
  const bool proveOcclusion = scene_.hitsBackFaces();
  std::vector<SplitOccluder> splitOccluders;
  // Per split occluder, the ends (SplitOccluder::endOf) of its run's kSubChunk points: every pixel light of the
  // sub-block reads them.
  std::vector<SplitOccluder::End> splitEnds;
  auto subRunCertainty = [&](size_t v, size_t c, size_t sc) -> int32_t {
    const std::pair<uint32_t, int32_t> blockers = chunkBlockers[vplBlock_[v] * chunks + c];
    if (blockers.second < 0) return 0;
    if (subChunkBox.empty()) {
      for (size_t s = 0; s < subChunks; ++s) {
        const size_t first = s * kSubChunk, n = std::min(kSubChunk, count - first);
        subChunkBox.push_back(orientedBoxWithin(chunkBox[first / kChunk], rayEnd + first, n));
      }
      subVisible.assign(subBlockBox_.size() * subChunks, -1);
    }
    int32_t& state = subVisible[vplSubBlock_[v] * subChunks + sc];
    if (state < 0) {
      const TriangleTree& tree = scene_.triangleTree();
      const OrientedBox &a = subChunkBox[sc], &b = subBlockBox_[vplSubBlock_[v]];
      uint32_t* list = blockerPool.data() + blockers.first;
      state = 0;
      // list[0] after a failed hull is the blocker that failed it: the likeliest to cover the whole run (trying
      // every blocker proved 5 % more occlusions on several-lights at a cost higher than their rays').
      SplitOccluder split;
      const size_t sb = vplSubBlock_[v], firstEnd = sc * kSubChunk;
      const PointSpan ends{rayEnd + firstEnd, std::min(kSubChunk, count - firstEnd)};
      const PointSpan origins{subBlockOrigins_.data() + subBlockFirst_[sb],
                              subBlockFirst_[sb + 1] - subBlockFirst_[sb]};
      if (tree.hullClearOf(a, b, list, size_t(blockers.second), ends, origins))
        state = 1;
      else if (proveOcclusion)
        switch (tree.occlusion(a, b, list[0], &split)) {
          case Occlusion::Whole:
            state = 2;
            break;
          case Occlusion::Split:
            state = 3 + static_cast<int32_t>(splitOccluders.size());
            splitOccluders.push_back(split);
            for (size_t k = 0; k < kSubChunk; ++k)
              splitEnds.push_back(k < ends.count ? split.endOf(ends.points[k]) : SplitOccluder::End{});
            break;
          case Occlusion::None:
            break;
        }
    }
    return state;
  };

  const size_t vpls = vplP_.size();
  for (size_t v = 0; v < vpls; ++v) {
    const glm::vec3 pVpl = vplP_[v], nVpl = vplN_[v], flux = vplFlux_[v], origin = vplRayOrigin_[v];
    // A refined texel's near field is its sub-texels (before any culling by the texel's own plane).
    const int refined = refinedOfVpl_[v];
    const RefinedTexel* rt = refined >= 0 ? &refinement_.texels[static_cast<size_t>(refined)] : nullptr;
    if (rt && !boxWithin(rt->centre, rt->nearD2)) rt = nullptr;
    if (rt) gatherRefined(*rt);
    if (count > 1) {
      // The largest n_p·(x − x_p) over the box. When it is negative by more than any rounding of the per-pair
      // dot product could reach, every pair of the set fails vplGeometryTerm's cos θ_p test: skipping them
      // all at once changes no bit (culled pairs add nothing) and only saves time.
      const glm::vec3 toCentre = centre - pVpl, absN = glm::abs(nVpl);
      const float reach = glm::dot(absN, halfExtent);
      const float maxCos = glm::dot(nVpl, toCentre) + reach;
      const float margin = 1e-4f * (glm::dot(absN, glm::abs(toCentre)) + reach) + 1e-30f;
      if (maxCos < -margin) {
        culled += count;
        continue;
      }
    }
    // The kernel for the whole set (vectorized, term_rows.h); then only the pairs with G > 0 are terms.
    const size_t r = rows.reserve(1);
    float* g = rows.row(r);
    // Every term +0 (a light behind the set's axis-aligned plane, or the set behind the light's): reserved and given
    // back, as a row without terms is.
    if (behindAxisPlane(setPlane, pVpl) || boxBehindAxisLight(pVpl, nVpl, lower, upper)) {
      culled += count;
      rows.unreserve(1);
      continue;
    }
    const bool anyTerm = kernelRow(kernel, soa, count, pVpl, nVpl, vplArea_[v], g);
    if (windowUv)
      for (size_t i = 0; i < count; ++i)
        if (outsideWindow(i, vplTexel_[v].x, vplTexel_[v].y)) g[i] = 0.0f;
    size_t survivors = anyTerm ? positiveEntries(g, count, survivorIndex.data(), true, survivorBlock.data()) : 0;
    culled += count - survivors;
    if (survivors == 0) {
      rows.unreserve(1);
      continue;
    }
    const bool visibleAll = certainForSet(v);
    const bool proveEach = proveVisibility && !visibleAll;
    // The near field: only for sets whose box comes within the VPL's near-field distance.
    const float nearD2 = vplNearD2_[v];
    const bool nearSet = nearD2 > 0.0f && boxWithin(pVpl, nearD2);
    if (rt || nearSet) {
      size_t kept = 0, near = 0;
      for (size_t s = 0; s < survivors; ++s) {
        const size_t i = survivorIndex[s];
        if (rt) {
          const glm::vec3 toCentre = pShade[i] - rt->centre;
          if (glm::dot(toCentre, toCentre) < rt->nearD2) {  // gathered from the sub-texels
            g[i] = 0.0f;
            continue;
          }
        }
        if (nearSet) {
          const glm::vec3 toShade = pShade[i] - pVpl;
          if (glm::dot(toShade, toShade) < nearD2) nearIndex[near++] = static_cast<uint32_t>(i);
        }
        survivorIndex[kept++] = static_cast<uint32_t>(i);
      }
      // Within the near field the texel is its patch (the point term's survivors keep their rays).
      if (options_.nearFieldFloat) nearPoints.assign(pShade, nShade, nearIndex.data(), near);
      nearTerms(vplPatch_[v].data(), 4, vplPatchArea_[v], pVpl, nVpl, 0.0f, near, value.data());
      for (size_t k = 0; k < near; ++k) g[nearIndex[k]] = value[k];
      if (kept == 0) {
        rows.unreserve(1);
        continue;
      }
      if (kept != survivors) entryBlockStarts(survivorIndex.data(), kept, count, survivorBlock.data());
      survivors = kept;
    }
    const size_t lo = survivorIndex[0], hi = survivorIndex[survivors - 1] + size_t(1);
    if (visibility) {
      if (visibleAll) {
        certain += survivors;
      } else if (!proveEach) {
        rows.rays(r, survivorIndex.data(), survivors, origin);
      } else {
        // Run by run of kChunk points (the survivors are in order), then of kSubChunk: a run proven certain casts
        // no ray. Adjacent runs that cast all their rays are queued as one (rays: the same rays in the same order
        // and packets, with one call's overhead): survivors [castFrom, castTo) wait for castRuns.
        size_t castFrom = 0, castTo = 0;
        auto castRuns = [&]() {
          if (castTo > castFrom) rows.rays(r, survivorIndex.data() + castFrom, castTo - castFrom, origin);
          castFrom = castTo;
        };
        // The runs, in order, from the block counts: chunk c's survivors are [survivorBlock[c · kChunkBlocks], that of
        // c + 1), empty runs skipped.
        const size_t lastChunk = survivorIndex[survivors - 1] / kChunk;
        for (size_t c = survivorIndex[0] / kChunk; c <= lastChunk; ++c) {
          const size_t e = survivorBlock[std::min((c + 1) * kChunkBlocks, blocks)];
          if (survivorBlock[c * kChunkBlocks] == e) continue;
          if (certainForChunk(v, c)) {
            certain += e - survivorBlock[c * kChunkBlocks];
            continue;
          }
          const size_t lastSub = std::min((c + 1) * kChunk / kSubChunk, subChunks);
          for (size_t sc = c * kChunk / kSubChunk; sc < lastSub; ++sc) {
            const size_t s = survivorBlock[sc * kSubChunkBlocks];
            const size_t f = survivorBlock[std::min((sc + 1) * kSubChunkBlocks, blocks)];
            if (s == f) continue;
            const int32_t known = chunks > 1 ? subRunCertainty(v, c, sc) : 0;
            if (known >= 3) {  // each segment proven occluded by a half of the quad, or its ray cast
              const SplitOccluder& split = splitOccluders[static_cast<size_t>(known - 3)];
              const SplitOccluder::End from = split.endOf(origin);
              const SplitOccluder::End* to = &splitEnds[static_cast<size_t>(known - 3) * kSubChunk];
              castRuns();
              for (size_t k = s; k < f; ++k) {
                const size_t i = survivorIndex[k];
                if (split.coversEnds(from, to[i - sc * kSubChunk])) {
                  g[i] = -g[i];  // the sign bit, as an answered ray sets it
                  ++certainSplit;
                } else {
                  rows.ray(r, i, origin);
                }
              }
            } else {
              if (known == 0) {
                if (castTo != s) castRuns(), castFrom = s;
                castTo = f;
              }
              certain += known != 0 ? f - s : 0;
              if (known == 2) {  // occluded: the sign bit, as an answered ray sets it
                for (size_t k = s; k < f; ++k) g[survivorIndex[k]] = -g[survivorIndex[k]];
                certainOccluded += f - s;
              }
            }
          }
        }
        castRuns();
      }
    }
    rows.commit(r, flux, lo, hi);
  }
  // Refined texels whose centre missed every surface: pixel lights only in the near field.
  for (int rIndex : refinedWithoutVpl_) {
    const RefinedTexel& t = refinement_.texels[static_cast<size_t>(rIndex)];
    if (boxWithin(t.centre, t.nearD2)) gatherRefined(t);
  }
  rows.finish();
  for (size_t i = 0; i < count; ++i) {
    acc[i] = glm::dvec3(sums.x[i], sums.y[i], sums.z[i]);
    accNoVis[i] = glm::dvec3(noVis.x[i], noVis.y[i], noVis.z[i]);
  }
  counters.raysCertain += certain + certainSplit;
  counters.raysCertainOccluded += certainOccluded + certainSplit;
  counters.raysCertainSplit += certainSplit;
  counters.pairs += static_cast<uint64_t>(count) * vpls;
  counters.culled += culled;
  counters.raysCast += rows.raysCast();
  counters.raysOccluded += rows.raysOccluded() + certainOccluded + certainSplit;
}

float Gather::nearFieldTerm(size_t v, const glm::vec3& pShade, const glm::vec3& nShade, float pointTerm) const {
  const glm::vec3 toShade = pShade - vplP_[v];
  if (!(glm::dot(toShade, toShade) < vplNearD2_[v])) return pointTerm;
  return patchTerm(options_.nearFieldFloat, pShade, nShade, vplN_[v], vplPatch_[v].data(), 4, vplPatchArea_[v]);
}

void Gather::tilePoints(int index, std::vector<uint32_t>& local, std::vector<glm::vec3>& p, std::vector<glm::vec3>& nrm,
                        std::vector<glm::vec3>& end) const {
  if (index < 0 || index >= tileCount()) throw Error("gather: tile index " + std::to_string(index) + " out of range");
  const Tile t = tile(index);
  const int tw = t.x1 - t.x0;
  // Valid pixels of the tile in Morton order, so that consecutive rays of a packet end close together.
  std::vector<std::pair<uint32_t, uint32_t>> order;  // (morton, local index)
  for (int y = t.y0; y < t.y1; ++y)
    for (int x = t.x0; x < t.x1; ++x)
      if (gbuffer_.valid[gbuffer_.index(x, y)])
        order.emplace_back(mortonIndex(static_cast<uint32_t>(x - t.x0), static_cast<uint32_t>(y - t.y0)),
                           static_cast<uint32_t>((y - t.y0) * tw + (x - t.x0)));
  std::sort(order.begin(), order.end());
  const size_t n = order.size();
  local.resize(n);
  p.resize(n);
  nrm.resize(n);
  end.resize(n);
  for (size_t i = 0; i < n; ++i) {
    local[i] = order[i].second;
    const size_t pix = gbuffer_.index(t.x0 + static_cast<int>(local[i] % tw), t.y0 + static_cast<int>(local[i] / tw));
    nrm[i] = gbuffer_.nWorld[pix];
    const RayEnd e = liftedRayEndAndShadingPoint(scene_, gbuffer_.pWorld[pix], nrm[i], rayEpsilon_, cameraSide_);
    p[i] = e.shading;
    end[i] = e.end;
  }
}

TileResult Gather::renderTile(int index) const {
  std::vector<uint32_t> local;
  std::vector<glm::vec3> p, nrm, end;
  tilePoints(index, local, p, nrm, end);
  const Tile t = tile(index);
  const int tw = t.x1 - t.x0, th = t.y1 - t.y0;
  const size_t n = local.size();
  std::vector<glm::dvec3> acc(n, glm::dvec3(0.0)), accNoVis(n, glm::dvec3(0.0));
  TileResult result;
  result.index = index;
  // The window is around the projection of the G-buffer's point, as the estimator's (not the lifted one).
  std::vector<glm::vec2> uv;
  if (options_.windowRmax > 0.0f) {
    std::vector<glm::vec3> surface(n);
    for (size_t i = 0; i < n; ++i)
      surface[i] =
          gbuffer_
              .pWorld[gbuffer_.index(t.x0 + static_cast<int>(local[i] % tw), t.y0 + static_cast<int>(local[i] / tw))];
    uv = windowCoordinates(surface.data(), n);
  }
  // Sets of at most kMaxSetPoints consecutive points (32 × 32 blocks of a larger tile's Morton order), so that a
  // set's term rows stay small; a point's sum is the same whatever set it is in.
  for (size_t first = 0; first < n; first += kMaxSetPoints)
    gatherSet(p.data() + first, nrm.data() + first, end.data() + first, std::min(kMaxSetPoints, n - first),
              acc.data() + first, accNoVis.data() + first, result.counters, uv.empty() ? nullptr : uv.data() + first);
  result.eInd.assign(static_cast<size_t>(tw) * th, glm::vec3(0.0f));
  result.eIndNoVis.assign(static_cast<size_t>(tw) * th, glm::vec3(0.0f));
  for (size_t i = 0; i < n; ++i) {
    result.eInd[local[i]] = glm::vec3(acc[i]);
    result.eIndNoVis[local[i]] = glm::vec3(accNoVis[i]);
  }
  return result;
}

void Gather::buildLightTree() {
  const size_t n = vplP_.size();
  const glm::vec3 none(std::numeric_limits<float>::max()), noneUpper(-std::numeric_limits<float>::max());
  std::vector<glm::vec3> nearLower(n, none), nearUpper(n, noneUpper);
  // Boxes a little wider than the radii the gather tests (d² < r² in float): outside them a light is a point.
  auto include = [&](size_t v, const glm::vec3& centre, float r2) {
    if (!(r2 > 0.0f)) return;
    const glm::vec3 r(std::sqrt(r2) * 1.001f + 1e-6f * glm::length(centre));
    nearLower[v] = glm::min(nearLower[v], centre - r);
    nearUpper[v] = glm::max(nearUpper[v], centre + r);
  };
  for (size_t v = 0; v < n; ++v) {
    include(v, vplP_[v], vplNearD2_[v]);
    if (refinedOfVpl_[v] >= 0) {
      const RefinedTexel& rt = refinement_.texels[static_cast<size_t>(refinedOfVpl_[v])];
      include(v, rt.centre, rt.nearD2);
    }
  }
  LightTreeInput in;
  in.position = vplP_.data();
  in.normal = vplN_.data();
  in.flux = vplFlux_.data();
  in.area = vplArea_.data();
  in.nearLower = nearLower.data();
  in.nearUpper = nearUpper.data();
  in.count = n;
  lightTree_ = rsmref::buildLightTree(in);
}

void Gather::addSingleTerm(const glm::vec3& origin, const glm::vec3& rayEnd, const glm::vec3& c, glm::dvec3& acc,
                           glm::dvec3& accNoVis, GatherCounters& counters) const {
  accNoVis += glm::dvec3(c);
  if (!options_.visibility) {
    acc += glm::dvec3(c);
    return;
  }
  ++counters.raysCast;
  if (scene_.occluded(origin, rayEnd - origin, 1.0f))  // the segment of gatherSet's packets
    ++counters.raysOccluded;
  else
    acc += glm::dvec3(c);
}

void Gather::addRefinedTerms(const RefinedTexel& rt, const glm::vec3& pShade, const glm::vec3& nShade,
                             const glm::vec3& rayEnd, glm::dvec3& acc, glm::dvec3& accNoVis,
                             GatherCounters& counters) const {
  for (uint32_t s = rt.first; s < rt.first + rt.count; ++s) {
    const SubTexelLight& l = refinement_.lights[s];
    const float g = l.patchArea > 0.0f ? patchTerm(options_.nearFieldFloat, pShade, nShade, l.n, l.patch.data(),
                                                   l.patchVertices, l.patchArea)
                                       : vplGeometryTerm(options_.kernel, pShade, nShade, l.p, l.n, l.pointArea);
    if (g > 0.0f) addSingleTerm(l.rayOrigin, rayEnd, l.flux * g, acc, accNoVis, counters);
  }
}

void Gather::addLightTerm(size_t v, const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& rayEnd,
                          glm::dvec3& acc, glm::dvec3& accNoVis, GatherCounters& counters) const {
  ++counters.termsEvaluated;
  const int refined = refinedOfVpl_[v];
  if (refined >= 0) {
    const RefinedTexel& rt = refinement_.texels[static_cast<size_t>(refined)];
    const glm::vec3 toCentre = pShade - rt.centre;
    if (glm::dot(toCentre, toCentre) < rt.nearD2)
      return addRefinedTerms(rt, pShade, nShade, rayEnd, acc, accNoVis, counters);
  }
  float g = vplGeometryTerm(options_.kernel, pShade, nShade, vplP_[v], vplN_[v], vplArea_[v]);
  if (!(g > 0.0f)) return;
  if (vplNearD2_[v] > 0.0f) g = nearFieldTerm(v, pShade, nShade, g);
  if (g > 0.0f) addSingleTerm(vplRayOrigin_[v], rayEnd, vplFlux_[v] * g, acc, accNoVis, counters);
}

void Gather::addUnclusteredTerms(const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& rayEnd,
                                 glm::dvec3& acc, glm::dvec3& accNoVis, GatherCounters& counters) const {
  for (int r : refinedWithoutVpl_) {
    const RefinedTexel& rt = refinement_.texels[static_cast<size_t>(r)];
    const glm::vec3 toCentre = pShade - rt.centre;
    if (glm::dot(toCentre, toCentre) < rt.nearD2) addRefinedTerms(rt, pShade, nShade, rayEnd, acc, accNoVis, counters);
  }
}

void Gather::gatherPoints(const std::vector<glm::vec3>& pShade, const std::vector<glm::vec3>& nShade,
                          std::vector<glm::dvec3>& eInd, std::vector<glm::dvec3>& eIndNoVis,
                          GatherCounters& counters) const {
  if (pShade.size() != nShade.size()) throw Error("gather: positions and normals differ in count");
  const size_t n = pShade.size();
  // The meter's points have no viewer: they leave adjacent surfaces to their front (winding) side.
  std::vector<glm::vec3> end(n), shading(n);
  parallelForChunks(static_cast<int64_t>(n), 256, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      const RayEnd r = liftedRayEndAndShadingPoint(scene_, pShade[i], nShade[i], rayEpsilon_, ViewerSide::winding());
      end[i] = r.end;
      shading[i] = r.shading;
    }
  });
  eInd.assign(n, glm::dvec3(0.0));
  eIndNoVis.assign(n, glm::dvec3(0.0));
  const int64_t grain = 64;
  const int64_t chunks = (static_cast<int64_t>(n) + grain - 1) / grain;
  std::vector<GatherCounters> perChunk(static_cast<size_t>(chunks));
  parallelForChunks(chunks, 1, [&](int64_t begin, int64_t endChunk) {
    for (int64_t c = begin; c < endChunk; ++c) {
      const size_t i0 = static_cast<size_t>(c * grain), i1 = std::min(n, i0 + static_cast<size_t>(grain));
      const std::vector<glm::vec2> uv =
          options_.windowRmax > 0.0f ? windowCoordinates(&pShade[i0], i1 - i0) : std::vector<glm::vec2>();
      gatherSet(&shading[i0], &nShade[i0], &end[i0], i1 - i0, &eInd[i0], &eIndNoVis[i0], perChunk[c],
                uv.empty() ? nullptr : uv.data());
    }
  });
  for (const auto& c : perChunk) counters.add(c);
}

std::vector<int> spreadOrder(const std::vector<int>& tiles) {
  int bits = 0;
  while ((size_t(1) << bits) < tiles.size()) ++bits;
  std::vector<int> order;
  order.reserve(tiles.size());
  for (size_t k = 0; k < (size_t(1) << bits); ++k) {
    size_t r = 0;
    for (int b = 0; b < bits; ++b) r |= ((k >> b) & 1) << (bits - 1 - b);
    if (r < tiles.size()) order.push_back(tiles[r]);
  }
  return order;
}

std::vector<int> sliceTiles(int tileCount, int slice, int sliceCount) {
  if (sliceCount < 1 || slice < 0 || slice >= sliceCount)
    throw Error("tile slice " + std::to_string(slice) + "/" + std::to_string(sliceCount) +
                " is not one of 0/N .. (N-1)/N");
  std::vector<int> tiles;
  for (int t = slice; t < tileCount; t += sliceCount) tiles.push_back(t);
  return tiles;
}

void storeTile(const Tile& tile, const TileResult& result, int imageWidth, std::vector<glm::vec3>& eInd,
               std::vector<glm::vec3>& eIndNoVis, int light) {
  const int tw = tile.x1 - tile.x0;
  const size_t offset = light < 0 ? 0 : static_cast<size_t>(light) * tw * (tile.y1 - tile.y0);
  const std::vector<glm::vec3>& srcInd = light < 0 ? result.eInd : result.lightInd;
  const std::vector<glm::vec3>& srcNoVis = light < 0 ? result.eIndNoVis : result.lightIndNoVis;
  for (int y = tile.y0; y < tile.y1; ++y)
    for (int x = tile.x0; x < tile.x1; ++x) {
      const size_t local = static_cast<size_t>(y - tile.y0) * tw + (x - tile.x0);
      const size_t pix = static_cast<size_t>(y) * imageWidth + x;
      eInd[pix] = srcInd[offset + local];
      eIndNoVis[pix] = srcNoVis[offset + local];
    }
}

void storeTileBound(const Tile& tile, const std::vector<glm::vec3>& bound, int imageWidth,
                    std::vector<glm::vec3>& image) {
  const int tw = tile.x1 - tile.x0;
  for (int y = tile.y0; y < tile.y1; ++y)
    for (int x = tile.x0; x < tile.x1; ++x)
      image[static_cast<size_t>(y) * imageWidth + x] = bound[static_cast<size_t>(y - tile.y0) * tw + (x - tile.x0)];
}

GatherResult gatherReference(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer,
                             const GatherOptions& options, const GatherRun& run) {
  enableFlushDenormals();
  return gatherReference(GatherSet(scene, rsm, gbuffer, options), run);
}

}  // namespace rsmref
