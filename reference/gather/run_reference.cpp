#include "reference/gather/run_reference.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/json_text.h"
#include "common/core/version.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/scene_json.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/points_json.h"
#include "reference/gather/reference_image.h"
#include "reference/gather/traced_direct.h"

namespace rsmref {

ReferenceInterrupted::ReferenceInterrupted(size_t done, size_t total, std::string checkpointPath)
    : Interrupted(total == 0
                      ? "the reference was interrupted before its gather started"
                      : "the reference was interrupted with " + std::to_string(done) + " of " + std::to_string(total) +
                            " tiles done" + (checkpointPath.empty() ? "" : "; they are saved in " + checkpointPath)),
      tilesDone(done),
      tilesTotal(total),
      checkpoint(std::move(checkpointPath)) {}

namespace {

// --pixel-samples N (N = s², issue 30): the frame averaged over s × s strata of the pixel, one jittered sample in
// each, so that a pixel is an area average as a path tracer's (box filter) is. Each stratum is one whole frame whose
// G-buffer is sampled at the same offset in every pixel; the jitter is a fixed hash of the stratum, and the means
// are taken in double precision in stratum order, so the result has the same bits for any thread count. Every
// channel is the mean of its frames' values (L and final: the mean of ρ/π · E, not ρ̄/π · Ē), but V_ind, which is
// the ratio of the means, and mask, which is the pixel's covered fraction.
Image averageFrames(int samples, const std::function<Image(const glm::vec2&)>& renderFrame) {
  const int side = static_cast<int>(std::lround(std::sqrt(double(samples))));
  Image mean;
  std::vector<double> sum;
  for (const glm::vec2& offset : pixelSampleOffsets(samples)) {
    Image frame = renderFrame(offset);
    if (sum.empty()) {
      mean = frame;
      sum.assign(frame.pixels.size(), 0.0);
    }
    for (size_t k = 0; k < sum.size(); ++k) sum[k] += frame.pixels[k];
  }
  const int nc = mean.channelCount();
  for (size_t k = 0; k < sum.size(); ++k) mean.pixels[k] = static_cast<float>(sum[k] / (double(side) * side));
  const std::string bases[2] = {channels::kIndirect, channels::kIndirectNoVis};
  for (int c = 0; c < 3; ++c) {
    const int e = mean.requireChannel(channels::rgb(bases[0])[c]), en = mean.requireChannel(channels::rgb(bases[1])[c]);
    const int v = mean.requireChannel(channels::rgb(channels::kVisibility)[c]);
    for (size_t px = 0; px < mean.pixels.size() / nc; ++px) {
      const double ind = sum[px * nc + e], noVis = sum[px * nc + en];
      mean.pixels[px * nc + v] = noVis > 0.0 ? static_cast<float>(ind / noVis) : 1.0f;
    }
  }
  return mean;
}

// The reference over the estimator's window under the window's names (E_ind → E_ind_window, E_ind_novis →
// E_ind_window_novis, a light's layers likewise) with the mask: nothing in it may pass for the full reference.
Image windowImage(const Image& full) {
  std::vector<std::string> names;
  std::vector<int> from;
  for (size_t c = 0; c < full.channels.size(); ++c) {
    const std::string& n = full.channels[c];
    const size_t dot = n.rfind('.');
    const std::string base = dot == std::string::npos ? n : n.substr(0, dot);
    const std::string leaf = base.substr(base.rfind('.') == std::string::npos ? 0 : base.rfind('.') + 1);
    std::string renamed;
    if (n == channels::kMask)
      renamed = n;
    else if (leaf == channels::kIndirect)
      renamed = base + "_window" + n.substr(dot);
    else if (leaf == channels::kIndirectNoVis)
      renamed = base.substr(0, base.size() - channels::kIndirectNoVis.size()) + channels::kIndirect + "_window_novis" +
                n.substr(dot);
    if (renamed.empty()) continue;
    names.push_back(renamed);
    from.push_back(static_cast<int>(c));
  }
  Image out(full.width, full.height, names);
  out.strings = full.strings;
  out.matrices = full.matrices;
  const size_t pixels = static_cast<size_t>(full.width) * full.height;
  for (size_t p = 0; p < pixels; ++p)
    for (size_t c = 0; c < from.size(); ++c)
      out.pixels[p * names.size() + c] = full.pixels[p * full.channels.size() + from[c]];
  return out;
}

// A non-finite value is a bug or an input out of range, never an output: nothing is returned (as estimate).
void requireFinite(const Image& image) {
  if (const std::string problem = nonFiniteProblem(image); !problem.empty())
    throw Error("reference: the reference's " + problem + "; nothing written");
}
void requireFinite(const std::vector<glm::dvec3>& e, const std::vector<glm::dvec3>& eNoVis) {
  for (size_t i = 0; i < e.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(float(e[i][c])) || !std::isfinite(float(eNoVis[i][c])))
        throw Error("reference: point " + std::to_string(i) + "'s irradiance is not finite; nothing written");
}

// The tiles this run renders: the slice's, or all.
std::vector<int> runTiles(const GatherSet& gather, const ReferenceParams& p) {
  return sliceTiles(gather.tileCount(), std::max(p.slice, 0), p.slice >= 0 ? p.sliceCount : 1);
}

// Pairs (G-buffer pixels on a surface × pixel lights, before the cosine culling) of the run's tiles: the gather's
// cost in kernel evaluations and an upper bound on its rays.
uint64_t runPairs(const GatherSet& gather, const ReferenceParams& p) {
  uint64_t pairs = 0;
  for (int t : runTiles(gather, p)) pairs += gather.tilePairs(t);
  return pairs;
}

std::vector<size_t> lightIndicesOf(const std::vector<Light>& lights, const ReferenceParams& p) {
  if (!p.lightIndices.empty()) return p.lightIndices;
  std::vector<size_t> index(lights.size());
  for (size_t i = 0; i < index.size(); ++i) index[i] = i;
  return index;
}

std::vector<glm::vec2> frameOffsets(const ReferenceParams& p) {
  return p.pixelSamples > 1 ? pixelSampleOffsets(p.pixelSamples) : std::vector<glm::vec2>{glm::vec2(0.0f)};
}

GBuffer frameGBuffer(const Scene& scene, const Camera& camera, const LightRsms& first, const ReferenceParams& p,
                     const glm::vec2& offset) {
  GBufferOptions o = gbufferOptionsOf(p.raster);
  o.pixelOffset = offset;
  return renderGBuffer(scene, camera, first, o);
}

// The stages every mode shares: the lights' RSMs and the Embree scene, with the stop polled before each.
struct SharedStages {
  std::vector<LightRsms> lights;
  std::vector<const Rsm*> rsms;
  std::unique_ptr<EmbreeScene> embree;
  float rayEpsilon = 0.0f;
};

void poll(const std::atomic<bool>* cancel) {
  if (cancel && cancel->load()) throw ReferenceInterrupted(0, 0, "");
}

SharedStages sharedStages(const Scene& scene, const std::vector<Light>& lights, const ReferenceParams& p,
                          const std::atomic<bool>* cancel = nullptr) {
  if (lights.empty()) throw Error("the reference needs at least one light");
  SharedStages s;
  poll(cancel);
  s.lights = renderLightRsms(scene, lights, rsmOptionsOf(p.raster));
  for (const LightRsms& l : s.lights)
    for (const Rsm& r : l.rsms) s.rsms.push_back(&r);
  poll(cancel);
  s.embree = std::make_unique<EmbreeScene>(scene);
  s.rayEpsilon = resolvedRayEpsilon(p.gather.rayEpsilon, s.embree->sceneScale());
  return s;
}

}  // namespace

std::vector<glm::vec2> pixelSampleOffsets(int samples) {
  const int side = static_cast<int>(std::lround(std::sqrt(double(samples))));
  std::vector<glm::vec2> offsets;
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      // A fixed jitter per stratum (splitmix64 of its index): deterministic, and unrelated between strata.
      uint64_t z = static_cast<uint64_t>(j * side + i) * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
      auto next = [&z] {
        z += 0x9E3779B97F4A7C15ull;
        uint64_t r = z;
        r = (r ^ (r >> 30)) * 0xBF58476D1CE4E5B9ull;
        r = (r ^ (r >> 27)) * 0x94D049BB133111EBull;
        return double((r ^ (r >> 31)) >> 11) * 0x1p-53;
      };
      const double ju = next(), jv = next();
      offsets.emplace_back(static_cast<float>((i + ju) / side - 0.5), static_cast<float>((j + jv) / side - 0.5));
    }
  return offsets;
}

nlohmann::json referenceParamsJson(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                                   const ReferenceParams& p, float rayEpsilon) {
  nlohmann::json params;
  params["scene"] = {{"hash", scene.contentHash}};  // identity by content, not by the path's spelling
  params["camera"] = cameraToJson(camera);
  addLightParams(params, lights, lightIndicesOf(lights, p));
  if (p.perLightLayers) params["perLightLayers"] = true;
  params["raster"] = rasterParamsJson(p.raster, scene);
  params["gather"] = gatherParamsJson(p.gather, rayEpsilon);
  if (p.gather.windowRmax > 0.0f)
    params["window"] = {{"rmax", p.gather.windowRmax},
                        {"rule",
                         "texels whose centre is within rmax * RSM width of the shading point's RSM "
                         "projection (common/estimate/estimator_window.h)"},
                        {"of", p.windowOf}};
  if (p.pixelSamples > 1) params["pixelSamples"] = p.pixelSamples;
  return params;
}

nlohmann::json planReference(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                             const ReferenceParams& p) {
  const SharedStages s = sharedStages(scene, lights, p);
  uint64_t pairs = 0;
  const std::vector<glm::vec2> offsets = frameOffsets(p);
  for (const glm::vec2& offset : offsets) {
    const GBuffer gbuffer = frameGBuffer(scene, camera, s.lights[0], p, offset);
    pairs += runPairs(GatherSet(*s.embree, s.lights, gbuffer, p.gather), p);
  }
  // The pixel lights and the tile grid do not depend on the frame's offset.
  const GBuffer gbuffer = frameGBuffer(scene, camera, s.lights[0], p, glm::vec2(0.0f));
  const GatherSet gather(*s.embree, s.lights, gbuffer, p.gather);
  nlohmann::json j = {{"vpls", gather.vplCount()},
                      {"tiles", gather.tileCount()},
                      {"renderedTiles", runTiles(gather, p).size()},
                      {"pairs", pairs}};
  if (offsets.size() > 1) j["frames"] = offsets.size();
  return j;
}

std::string runReferencePoints(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                               const ReferenceParams& p, const std::vector<glm::vec3>& positions,
                               const std::vector<glm::vec3>& normals) {
  const SharedStages s = sharedStages(scene, lights, p);
  const GBuffer none = pointsOnlyGBuffer();
  const GatherSet gather(*s.embree, s.lights, none, p.gather);
  std::vector<glm::dvec3> e, eNoVis;
  GatherCounters counters;
  gather.gatherPoints(positions, normals, e, eNoVis, counters);
  requireFinite(e, eNoVis);
  nlohmann::json head;
  head["version"] = versionString();
  head["params"] = referenceParamsJson(scene, camera, lights, p, s.rayEpsilon);
  head["stats"] = {{"vpls", gather.vplCount()},
                   {"pairs", counters.pairs},
                   {"culled", counters.culled},
                   {"raysCast", counters.raysCast},
                   {"raysOccluded", counters.raysOccluded}};
  return pointsJsonText(head, positions, normals, e, eNoVis);
}

ReferenceResult runReference(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                             const ReferenceParams& p, const ReferenceHooks& hooks) {
  std::atomic<bool> ownStop{false};
  std::atomic<bool>* stop = hooks.cancel ? hooks.cancel : &ownStop;
  const SharedStages s = sharedStages(scene, lights, p, stop);
  const GBufferOptions gbufferOptions = gbufferOptionsOf(p.raster);
  const float shadowBias = resolveShadowBias(scene, gbufferOptions);
  const std::string paramsJson = jsonText(referenceParamsJson(scene, camera, lights, p, s.rayEpsilon));
  ReferenceResult out;
  int frameIndex = 0;
  // One frame: the G-buffer sampled at offset (pixels from the centres; pixelSamples), its gather and image.
  auto renderFrame = [&](const glm::vec2& offset) {
    poll(stop);
    const GBuffer gbuffer = frameGBuffer(scene, camera, s.lights[0], p, offset);
    const std::vector<std::vector<glm::vec3>> eDirPerLight =
        directIrradiancePerLight(gbuffer, s.lights, gbufferOptions.shadowKernel, shadowBias, gbufferOptions.fp16);
    out.inputsHash = hashGatherInputs(paramsJson, scene, s.rsms, gbuffer);

    const GatherSet gather(*s.embree, s.lights, gbuffer, p.gather);
    GatherRun run;
    if (p.slice >= 0) run.tiles = runTiles(gather, p);
    std::unique_ptr<Checkpoint> checkpoint;
    if (!p.checkpoint.empty()) {
      checkpoint = std::make_unique<Checkpoint>(p.checkpoint, out.inputsHash, gather);
      run.completed = &checkpoint->completed();
      run.onTileDone = [&](const TileResult& t) { checkpoint->append(t); };
    }
    if (hooks.frameStarted)
      hooks.frameStarted({frameIndex, p.pixelSamples, &gather, runPairs(gather, p), checkpoint.get()});
    ++frameIndex;
    run.onProgress = [&](const GatherProgress& progress) {
      if (hooks.progress && hooks.progress(progress)) stop->store(true);
    };
    run.cancel = stop;
    out.gather = gatherReference(gather, run);
    if (hooks.frameEnded) hooks.frameEnded();
    if (!out.gather.complete) {
      size_t done = 0;
      for (uint8_t d : out.gather.tileDone) done += d;
      throw ReferenceInterrupted(done, out.gather.tileDone.size(), p.checkpoint);
    }

    ReferenceHeader header;
    header.paramsJson = paramsJson;
    header.scenePath = p.scenePath;
    header.inputsHash = out.inputsHash;
    header.slice = p.slice;
    header.sliceCount = p.sliceCount;
    header.tileSize = p.gather.tileSize;
    ReferenceLightLayers layers;
    if (p.perLightLayers && s.lights.size() > 1) {
      layers.lightIndex = lightIndicesOf(lights, p);
      layers.eDir = eDirPerLight;
    }
    std::vector<std::vector<glm::vec3>> eDirTracedPerLight;
    for (const LightRsms& l : s.lights)
      eDirTracedPerLight.push_back(tracedDirectIrradiance(*s.embree, gbuffer, l.light, s.rayEpsilon));
    return makeReferenceImage(out.gather, gbuffer, s.rsms.size() == 1 ? s.rsms[0] : nullptr, sumLayers(eDirPerLight),
                              header, layers.lightIndex.empty() ? nullptr : &layers, sumLayers(eDirTracedPerLight));
  };
  Image image = p.pixelSamples > 1 ? averageFrames(p.pixelSamples, renderFrame) : renderFrame(glm::vec2(0.0f));
  requireFinite(image);
  out.image = p.gather.windowRmax > 0.0f ? windowImage(image) : std::move(image);
  return out;
}

}  // namespace rsmref
