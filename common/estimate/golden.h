#pragma once
// Golden files (docs/port-contract.md, "Dump layout"): every stage of the CPU pipeline for one scene, setup and
// parameter set, as the named-channel images a GPU port dumps for `rsmref validate`:
//   rsm.exr           the RSM (thesis Fig. 4.2), rsmToImage's layout
//   gbuffer.exr       the G-buffer (thesis Fig. 4.3), gbufferToImage's layout
//   indirect_raw.exr  the indirect illumination buffer at the indirect resolution, before upsampling and blur
//                     (thesis Fig. 4.4: RGB irradiance + linear depth): E_ind.RGB E_ind_novis.RGB depth mask
//   indirect.exr      after upsampling and the edge-aware blur, G-buffer resolution: E_ind.RGB E_ind_novis.RGB mask
//   final.exr         final.RGB L_dir.RGB L_ind.RGB E_dir.RGB mask (from composeEstimateImage)
//   manifest.json     scene hash, setup, every parameter, versions, per-file pixel checksums
// Every image carries rsmref:params (the parameter JSON) and rsmref:command = "golden" in its header.
// The pipeline is the library's: renderRsm → renderGBuffer → Estimator::estimate → postProcess →
// directIrradiance → composeEstimateImage; nothing here recomputes a formula.
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "common/core/hash.h"
#include "common/core/image.h"
#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"
#include "common/scene/scene_hash.h"

namespace rsmref {

// The stage files in pipeline order (validate compares them in this order).
inline constexpr const char* kGoldenStageNames[] = {"rsm", "gbuffer", "indirect_raw", "indirect", "final"};
inline constexpr int kGoldenStageCount = 5;
inline constexpr const char* kGoldenManifestName = "manifest.json";
inline constexpr const char* kGoldenFormat = "rsmref-golden 1";

// Every parameter that changes a golden bit. The G-buffer size is the camera's resolution (setup).
struct GoldenParams {
  int rsmSize = 64;
  bool fp16 = false;  // --precision fp16: RSM, G-buffer and indirect buffer in half floats (RGBA16F targets)
  int shadowKernel = 4;
  float shadowBias = -1.0f;  // < 0: the scene default (resolveShadowBias); the manifest records the resolved value
  EstimateOptions estimate;
  BlurOptions blur;
};

// JSON of the parameters (manifest "params", header rsmref:params). Keys are docs/port-contract.md's.
nlohmann::json goldenParamsToJson(const GoldenParams& p);
// The inverse; keys absent from the JSON keep their defaults; unknown keys and bad values throw
// InputError(file, ...).
GoldenParams goldenParamsFromJson(const nlohmann::json& j, const std::string& file);
// A port's or golden's stated parameters with every key it leaves out set to the contract's default
// (docs/port-contract.md §16), in goldenParamsToJson's form; the keys that were defaulted are appended to
// `defaulted`. shadowBias's default is the scene's (resolveShadowBias), which only the pipeline resolves: an
// absent shadowBias stays absent here (and is listed). Unknown keys and bad values throw InputError(file, ...).
nlohmann::json completeGoldenParams(const nlohmann::json& params, const std::string& file,
                                    std::vector<std::string>& defaulted);
// Values that differ between two JSON objects (parameters or setups; keys of either, nested keys as "a.b",
// top-level keys in `ignore` skipped; numbers compared at float precision), as "name (a vs b)", in key order.
std::vector<std::string> differingParams(const nlohmann::json& a, const nlohmann::json& b,
                                         const std::vector<std::string>& ignore = {});

// The camera and light as JSON (manifest "setup"), and back (every key required; throws InputError(file, ...)).
nlohmann::json setupToJson(const Camera& camera, const Light& light);
void setupFromJson(const nlohmann::json& setup, const std::string& file, Camera& camera, Light& light);

// Fault injection, for the validator's tests and for a port author who wants to see what a given bug looks like
// downstream: each hook, when set, runs where the named stage is produced, and everything after it uses the
// edited buffer, as a port with that bug would.
struct GoldenHooks {
  std::function<void(Rsm&)> editRsm;          // after renderRsm
  std::function<void(GBuffer&)> editGBuffer;  // after renderGBuffer
  // A different elevation-angle → slot mapping for the micro linear buffer (method mlb only), taking the
  // light-eye-space displacement Δ = pLightView_p − pLightView_x and returning a slot in [0, M). The estimate
  // then runs the plain gather (radial_sampling.h) of the configured variant with this mapping (clamped to
  // [0, M)); with the contract's mapping it reproduces the estimator bit for bit.
  std::function<int(float dx, float dy, float dz)> slotMapping;
};

struct GoldenStages {
  Image rsm, gbuffer, indirectRaw, indirect, final;
  float shadowBias = 0.0f;  // resolved
  Image& stage(int i);
  const Image& stage(int i) const;
};

// The stage images of §15 from the pipeline's buffers (renderGoldenStages uses them; a port that reads its
// buffers back into these structs gets the contract's layout from them too).
Image indirectRawImage(const IndirectBuffer& ind);
Image indirectImage(const GBuffer& g, const EstimateFrame& frame);
// final.exr's channels (final, L_dir, L_ind, E_dir, mask) taken from composeEstimateImage's output.
Image finalImage(const Image& composed);
// The inverses, for replaying a port's later stages from its earlier ones (estimate/replay.h): the indirect
// buffer of an indirect_raw image (gbufferIndex by the contract's rule, §2) and the frame of an indirect image
// (indirectRaw left zero: no later stage reads it). Missing channels or sizes that do not fit the G-buffer
// throw InputError(file, ...).
IndirectBuffer imageToIndirectBuffer(const Image& image, const GBuffer& g, const std::string& file);
EstimateFrame imageToEstimateFrame(const Image& image, const GBuffer& g, const std::string& file);

// The three estimator stages, one definition each (renderGoldenStages and the replay of a port's stages,
// estimate/replay.h, both run them). buffer/frame, when given, receive the stage's buffers for the next stage.
Image indirectRawStage(const Rsm& rsm, const GBuffer& g, const GoldenParams& params, const GoldenHooks& hooks = {},
                       IndirectBuffer* buffer = nullptr);
Image indirectStage(const IndirectBuffer& ind, const GBuffer& g, const GoldenParams& params,
                    EstimateFrame* frame = nullptr);
Image finalStage(const EstimateFrame& frame, const GBuffer& g, const Light& light);

// Runs the pipeline. camera.width/height give the G-buffer size.
GoldenStages renderGoldenStages(const Scene& scene, const Camera& camera, const Light& light, const GoldenParams& params,
                                const GoldenHooks& hooks = {});

// FNV-1a 64 over the pixel data as little-endian float32 bits, channels in name order, pixels row-major:
// independent of the channel order in the file and of half/float storage (a half widens exactly to float).
std::string pixelChecksum(const Image& image);
// FNV-1a 64 of bytes, as 16 hex digits.
std::string fnv1a64Hex(const void* data, size_t size, uint64_t seed = kFnv1a64Offset);

// "" when image matches the checksum manifest.json lists for fileName (e.g. "rsm.exr"), else the problem, for a
// one-line error naming the file: not listed, or listed with another checksum (a golden file edited, replaced
// or damaged after `rsmref golden` wrote it).
std::string goldenChecksumProblem(const nlohmann::json& manifest, const std::string& fileName, const Image& image);

// Writes the five stage files and manifest.json into dir (created). Files whose every value is a half are stored
// as half (exactly), the others as float. Returns the manifest.
nlohmann::json writeGoldenSet(const std::string& dir, const GoldenStages& stages, const GoldenParams& params,
                              const std::string& scenePath, const Camera& camera, const Light& light);

// The manifest writeGoldenSet writes (without writing).
nlohmann::json goldenManifest(const GoldenStages& stages, const GoldenParams& params, const std::string& scenePath,
                              const Camera& camera, const Light& light);

}  // namespace rsmref
