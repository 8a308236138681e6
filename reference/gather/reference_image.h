#pragma once
// The reference EXR: the gather's sums turned into the named channels every rsmref tool reads
// (common/core/channels.h), and the joining of --tile i/N partial renders into one image.
//
// Channels (RGB triplets): E_ind (with visibility), E_ind_novis, V_ind = E_ind / E_ind_novis per channel (1
// where E_ind_novis = 0), E_dir, L_ind = ρ/π · E_ind, L_dir = ρ/π · E_dir, final = L_dir + L_ind, albedo ρ;
// and mask (1 on surfaces); the exact frame E_dir_traced, L_dir_traced, final_traced. Header: rsmref:params (JSON of
// every parameter), rsmref:stats (JSON: rays, time, rate, threads), rsmref:version, rsmref:command, rsmref:scene,
// rsmref:inputsHash, the light and camera matrices (one RSM only); a partial render also has rsmref:tile = "i/N".
// Several lights: the same summed channels, and with --per-light-layers each light's under light<i>.
// (channels::perLight).
#include <map>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"
#include "reference/gather/gather.h"

namespace rsmref {

inline const std::string kAttrInputsHash = "rsmref:inputsHash";
inline const std::string kAttrTile = "rsmref:tile";
// A partial render's checksum of the pixels it owns (sliceChecksum), verified by merge.
inline const std::string kAttrSliceChecksum = "rsmref:sliceChecksum";

// The gather's parameters as they go into rsmref:params (and so into the checkpoint hash).
nlohmann::json gatherParamsJson(const GatherOptions& options, float resolvedRayEpsilon);
// The statistics of a run as they go into rsmref:stats.
nlohmann::json gatherStatsJson(const GatherResult& result);

struct ReferenceHeader {
  std::string paramsJson;  // rsmref:params
  std::string scenePath;
  uint64_t inputsHash = 0;
  int slice = -1, sliceCount = 0;  // a partial render (--tile slice/sliceCount), or -1
  int tileSize = 0;                // the gather's tile edge (a partial render's slice checksum)
};

// Assembles the reference image. eDir: direct irradiance per G-buffer pixel (W/m²), empty for none (E_dir,
// L_dir = 0). Pixels of tiles not done stay 0 (a partial render).
Image makeReferenceImage(const GatherResult& result, const GBuffer& gbuffer, const Rsm& rsm,
                         const std::vector<glm::vec3>& eDir, const ReferenceHeader& header);

// --per-light-layers: per light of the gather (GatherResult::lightInd) its index as --light takes it and its
// direct irradiance; the image gets channels::perLight(index, ·) for E_ind, E_ind_novis, V_ind, E_dir, L_ind,
// L_dir and final.
struct ReferenceLightLayers {
  std::vector<size_t> lightIndex;
  std::vector<std::vector<glm::vec3>> eDir;
};
// The same for several RSMs: singleRsm (the light matrices in the header) only where there is one RSM, else null
// (no rsmref:lightFromWorld / clipFromLight: a light set has no one light view); layers where asked.
// eDirTraced: the direct irradiance with ray-traced visibility (traced_direct.h) for E_dir_traced, L_dir_traced
// and final_traced = L_dir_traced + L_ind (zero where empty).
Image makeReferenceImage(const GatherResult& result, const GBuffer& gbuffer, const Rsm* singleRsm,
                         const std::vector<glm::vec3>& eDir, const ReferenceHeader& header,
                         const ReferenceLightLayers* layers = nullptr, const std::vector<glm::vec3>& eDirTraced = {});

// Parses a slice label "i/N": decimal digits only, read as 64-bit integers (so 0/4294967297 is not 0/1),
// 0 <= i < N <= 2^31 - 1. False when malformed.
bool parseSliceLabel(const std::string& label, int& slice, int& count);

// FNV-1a 64 (common/core/hash.h) over the tiles slice i of N owns (tile t with t mod N = i, in order): for each,
// its index, then its pixels row-major, each pixel's channels in name order as little-endian float32 bits.
// Preceded by i, N, the tile size and the image size, so a relabelled, edited, re-typed (half, uint) or
// re-tiled part does not match. "fnv1a64:<16 hex digits>".
std::string sliceChecksum(const Image& image, int tileSize, int slice, int count);

// Joins partial reference images (each with rsmref:tile = "i/N") into the full one, bit-identical to an
// unsliced render's pixels. Refuses (InputError naming the part) parts of different parameters or inputs,
// duplicate or missing slices, and parts whose owned pixels fail their rsmref:sliceChecksum or are not finite. names:
// the parts' file names, for messages.
Image mergeReferenceParts(const std::vector<Image>& parts, const std::vector<std::string>& names);

// The same, one part at a time (`rsmref merge --parts-from`): memory is the merged image and the part being
// added, whatever the number of slices. add() refuses a part at once (InputError naming it); finish() refuses
// missing slices and returns the image.
class ReferenceMerger {
 public:
  void add(const Image& part, const std::string& name);
  Image finish();

 private:
  void first(const Image& part, const std::string& name, int sliceCount, const nlohmann::json& params);
  void addStats(const Image& part);

  std::map<int, std::string> owner_;  // slice -> the part's name
  int sliceCount_ = 0, tileSize_ = 0;
  nlohmann::json params_, stats_ = nlohmann::json::object();
  std::string firstName_, inputsHash_;
  Image merged_;
};

}  // namespace rsmref
