#pragma once
// The reference's pipeline, once (thesis 5.2; docs/reference.md, docs/algorithms.md "The pipeline"): the RSMs of
// every light → the Embree scene → per frame (one, or pixelSamples = s² jittered frames): the G-buffer → E_dir per
// light (Algorithm 4's shadow map, as the estimator's) → the gather over every pixel light (gather_set.h; sliced,
// checkpointed) → E_dir with traced visibility → the reference image's channels and header; the frames averaged
// in double precision. `rsmref reference` calls runReference (and so does the Python module, through the
// command); nothing else writes this order. The estimator's order is runPipeline's (common/contract/pipeline.h).
//
// This is the API (issue 33): ReferenceParams, ReferenceHooks, runReference, planReference, runReferencePoints,
// referenceParamsJson, ReferenceInterrupted.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/scene/scene.h"
#include "reference/gather/checkpoint.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"

namespace rsmref {

struct ReferenceParams {
  GoldenParams raster;             // the schema's rsmSize, precision, shadowKernel, shadowBias (nothing else is read)
  GatherOptions gather;            // kernel, visibility, ray ε, near field, tile size, window (windowRmax), tolerance
  int pixelSamples = 1;            // s² stratified, jittered frames averaged (a square; 1: the pixel centres)
  int slice = -1, sliceCount = 0;  // ≥ 0: only the tiles of slice i of N (a partial image for mergeReferenceParts)
  std::string checkpoint;          // a checkpoint file resumed and appended to ("": none); one frame only
  bool perLightLayers = false;     // several lights: also each light's channels (channels::perLight)
  std::vector<size_t> lightIndices;  // each light's index as --light and `rsmref info` give it (empty: 0, 1, ...)
  std::string windowOf;              // the header's window.of: the estimate the window's r_max came from, or ""
  std::string scenePath;             // rsmref:scene
};

// One frame's gather about to start: what a caller reports before it (the checkpoint resumed, the pairs).
struct ReferenceFrame {
  int index = 0, count = 1;  // frame index of count (pixelSamples)
  const GatherSet* gather = nullptr;
  uint64_t pairs = 0;                      // pairs of this run's tiles before culling (every frame has as many)
  const Checkpoint* checkpoint = nullptr;  // the checkpoint opened for this frame, or null
};

// What a caller adds: reports and a stop. Every hook is optional; none changes a value.
struct ReferenceHooks {
  std::function<void(const ReferenceFrame&)> frameStarted;  // before each frame's gather
  std::function<bool(const GatherProgress&)> progress;      // after each tile, never concurrently; true: stop
  std::function<void()> frameEnded;                         // after each frame's gather, finished or stopped
  // The stop flag the gather polls (a signal handler's): when it turns true the tiles in flight finish (and reach
  // the checkpoint), no new one starts, and runReference throws ReferenceInterrupted; it is also polled between
  // stages. A progress hook returning true sets it. Null: a flag of the call's own.
  std::atomic<bool>* cancel = nullptr;
};

// Thrown where the run was stopped (ReferenceHooks::cancel or progress): how many tiles of the run were done and
// where they are kept (checkpoint, or "" when nothing was saved); tilesTotal 0: stopped before any gather began.
struct ReferenceInterrupted : Interrupted {
  ReferenceInterrupted(size_t done, size_t total, std::string checkpoint);
  size_t tilesDone, tilesTotal;
  std::string checkpoint;
};

struct ReferenceResult {
  Image image;          // the reference EXR's channels and header (with a window: E_ind_window, ... and mask)
  GatherResult gather;  // the last frame's gather (times, counters, rays), for a summary
  uint64_t inputsHash = 0;
};

// The reference image of the lights (at least one, in order) seen by camera. Throws Error for a non-finite
// value (nothing is returned) and ReferenceInterrupted when stopped.
ReferenceResult runReference(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                             const ReferenceParams& params, const ReferenceHooks& hooks = {});

// What runReference would gather, without gathering (`rsmref reference --dry-run`): {vpls, tiles, renderedTiles,
// pairs (every frame's, before culling), frames (only where > 1)}.
nlohmann::json planReference(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                             const ReferenceParams& params);

// The same sums at (position, unit normal) pairs (an irradiance meter, `rsmref reference --points`): the points
// JSON text (points_json.h) with the run's version, params and stats. Throws Error for a non-finite value.
std::string runReferencePoints(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                               const ReferenceParams& params, const std::vector<glm::vec3>& positions,
                               const std::vector<glm::vec3>& normals);

// rsmref:params of a reference: the scene's hash, camera, lights, raster, gather (with the resolved ray ε), and
// only where asked perLightLayers, window and pixelSamples (so a plain reference's params stay as they were).
// It is also what the checkpoint's inputs hash covers.
nlohmann::json referenceParamsJson(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                                   const ReferenceParams& params, float rayEpsilon);

// The G-buffer offsets of pixelSamples' frames, in frame order (pixels from the centres).
std::vector<glm::vec2> pixelSampleOffsets(int samples);

}  // namespace rsmref
