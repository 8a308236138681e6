#include "reference/gather/reference_image.h"
#include "common/core/json_text.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <set>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/hash.h"
#include "common/core/json_reader.h"
#include "common/core/lighting_channels.h"
#include "common/core/parallel.h"
#include "common/core/version.h"
#include "common/contract/names.h"
#include "reference/gather/checkpoint.h"

namespace rsmref {

namespace ch = channels;

nlohmann::json gatherParamsJson(const GatherOptions& options, float resolvedRayEpsilon) {
  nlohmann::json j;
  // Same keys as every other command's params (common/cli/param_options.h, common/contract/params.h).
  j["kernel"] = enumName(kKernelKindNames, options.kernel.kind);
  j["kernelDiscTerm"] = options.kernel.discTerm;
  j["kernelMinDistance"] = options.kernel.minDistance;
  j["visibility"] = options.visibility;
  j["rayEpsilon"] = resolvedRayEpsilon;
  j["rayEpsilonAuto"] = options.rayEpsilon < 0.0f;
  j["tileSize"] = options.tileSize;
  j["nearFieldTexels"] = options.kernel.kind == KernelKind::Physical ? options.nearFieldTexels : 0.0f;
  // How segment ends leave their surfaces (reference/gather/ray_ends.h): "viewer-side-concave" since issue 30 (ends
  // no longer cross convex edges), "viewer-side" before, older renders lifted along n only.
  j["rayEnds"] = "viewer-side-concave";
  // The certified mode (certified_gather.h): absent for the exact sum alone, so that its params stay as they were.
  if (options.tolerance >= 0.0f) j["tolerance"] = options.tolerance;
  if (options.tolerance > 0.0f && !options.exactWhenCheaper) j["cutEveryTile"] = true;  // other bits than the default
  if (options.nearFieldFloat) j["nearFieldPrecision"] = "float";  // absent for the default, double
  return j;
}

nlohmann::json gatherStatsJson(const GatherResult& r) {
  nlohmann::json j;
  j["vpls"] = r.vplCount;
  j["splitTexels"] = r.splitTexels;
  j["subsampledTexels"] = r.subsampledTexels;
  j["pairs"] = r.counters.pairs;
  j["culled"] = r.counters.culled;
  j["raysCast"] = r.counters.raysCast;
  j["raysOccluded"] = r.counters.raysOccluded;
  j["raysCertain"] = r.renderedCounters.raysCertain;  // not in checkpoints: this run's tiles only
  j["raysCertainOccluded"] = r.renderedCounters.raysCertainOccluded;
  j["raysCertainSplit"] = r.renderedCounters.raysCertainSplit;
  j["seconds"] = r.seconds;
  j["cpuSeconds"] = r.cpuSeconds;
  // The rate of this run's own work (a resumed run's loaded tiles took no time here).
  j["raysPerSecond"] = r.seconds > 0.0 ? double(r.renderedCounters.raysCast) / r.seconds : 0.0;
  j["tilesResumed"] = r.tilesLoaded;
  j["threads"] = r.threads;
  if (r.renderedCounters.clustersBounded > 0) {  // the certified mode's work
    j["termsEvaluated"] = r.renderedCounters.termsEvaluated;
    j["clustersBounded"] = r.renderedCounters.clustersBounded;
    j["tilesSummedExactly"] = r.renderedCounters.tilesSummedExactly;
  }
  return j;
}

namespace {

const std::vector<std::string> kRgbBases = {ch::kIndirect,         ch::kIndirectNoVis,  ch::kVisibility, ch::kDirect,
                                            ch::kRadianceIndirect, ch::kRadianceDirect, ch::kFinal,      ch::kAlbedo};

std::vector<std::string> referenceChannels() {
  std::vector<std::string> names;
  for (const auto& base : kRgbBases)
    for (const auto& c : ch::rgb(base)) names.push_back(c);
  names.push_back(ch::kMask);
  for (const auto& base : {ch::kDirectTraced, ch::kRadianceDirectTraced, ch::kFinalTraced})
    for (const auto& c : ch::rgb(base)) names.push_back(c);
  return names;
}

}  // namespace

bool parseSliceLabel(const std::string& label, int& slice, int& count) {
  if (label.empty() || label.find_first_not_of("0123456789/") != std::string::npos) return false;
  long long i = -1, n = 0;
  char extra = 0;
  if (std::sscanf(label.c_str(), "%lld/%lld%c", &i, &n, &extra) != 2) return false;
  if (n < 1 || i < 0 || i >= n || n > std::numeric_limits<int>::max()) return false;
  slice = static_cast<int>(i);
  count = static_cast<int>(n);
  return true;
}

std::string sliceChecksum(const Image& image, int tileSize, int slice, int count) {
  std::vector<int> order(image.channels.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return image.channels[a] < image.channels[b]; });
  Hasher h;
  const int32_t header[5] = {slice, count, tileSize, image.width, image.height};
  h.bytes(header, sizeof header);
  for (const int c : order) h.string(image.channels[c]);
  const int tiles = tileCount(image.width, image.height, tileSize);
  for (int t = slice; t < tiles; t += count) {
    const int32_t index = t;
    h.bytes(&index, sizeof index);
    const Tile tile = tileAt(image.width, image.height, tileSize, t);
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x)
        for (const int c : order) {
          uint32_t bits;
          const float v = image.at(x, y, c);
          std::memcpy(&bits, &v, 4);
          const unsigned char le[4] = {static_cast<unsigned char>(bits), static_cast<unsigned char>(bits >> 8),
                                       static_cast<unsigned char>(bits >> 16), static_cast<unsigned char>(bits >> 24)};
          h.bytes(le, 4);
        }
  }
  return "fnv1a64:" + hex64(h.value());
}

namespace {

// A per-light layer's lighting channels: those of the summed image but albedo and mask.
const std::vector<std::string> kLayerRgbBases = {ch::kIndirect, ch::kIndirectNoVis,    ch::kVisibility,
                                                 ch::kDirect,   ch::kRadianceIndirect, ch::kRadianceDirect,
                                                 ch::kFinal};

// Writes light layer's channels (E_ind, E_ind_novis, V_ind, E_dir, L_ind, L_dir, final under light<index>.).
void fillLightLayer(Image& image, const GBuffer& g, size_t index, const std::vector<glm::vec3>& eInd,
                    const std::vector<glm::vec3>& eIndNoVis, const std::vector<glm::vec3>& eDir) {
  std::vector<int> at;
  for (const auto& base : kLayerRgbBases) at.push_back(image.requireChannel(ch::perLight(index, base) + ".R"));
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    const int x = static_cast<int>(i % g.width), y = static_cast<int>(i / g.width);
    const bool surface = g.valid[i] != 0;
    const glm::vec3 albedo = surface && !g.albedo.empty() ? g.albedo[i] : glm::vec3(0.0f);
    const glm::vec3 e = surface ? eInd[i] : glm::vec3(0.0f), eNoVis = surface ? eIndNoVis[i] : glm::vec3(0.0f);
    const glm::vec3 ed = surface && !eDir.empty() ? eDir[i] : glm::vec3(0.0f);
    const LightingChannels l = lightingChannels(albedo, e, eNoVis, ed);
    const glm::vec3 values[7] = {e, eNoVis, l.visibility, ed, l.radianceIndirect, l.radianceDirect, l.final};
    for (int k = 0; k < 7; ++k)
      for (int c = 0; c < 3; ++c) image.at(x, y, at[k] + c) = values[k][c];
  }
}

}  // namespace

Image makeReferenceImage(const GatherResult& result, const GBuffer& gbuffer, const Rsm& rsm,
                         const std::vector<glm::vec3>& eDir, const ReferenceHeader& header) {
  return makeReferenceImage(result, gbuffer, &rsm, eDir, header);
}

Image makeReferenceImage(const GatherResult& result, const GBuffer& gbuffer, const Rsm* singleRsm,
                         const std::vector<glm::vec3>& eDir, const ReferenceHeader& header,
                         const ReferenceLightLayers* layers, const std::vector<glm::vec3>& eDirTraced) {
  if (!eDirTraced.empty() && eDirTraced.size() != gbuffer.pixelCount())
    throw Error("reference image: traced direct irradiance does not match the G-buffer");
  if (result.width != gbuffer.width || result.height != gbuffer.height)
    throw Error("reference image: the gather result does not match the G-buffer");
  if (!eDir.empty() && eDir.size() != gbuffer.pixelCount())
    throw Error("reference image: direct irradiance does not match the G-buffer");
  std::vector<std::string> channelNames = referenceChannels();
  if (layers) {
    if (layers->lightIndex.size() != result.lightInd.size() || layers->eDir.size() != result.lightInd.size())
      throw Error("reference image: the per-light layers do not match the gather's lights");
    for (size_t index : layers->lightIndex)
      for (const auto& base : kLayerRgbBases)
        for (const auto& c : ch::rgb(ch::perLight(index, base))) channelNames.push_back(c);
  }
  if (!result.eIndBound.empty()) {
    if (result.eIndBound.size() != gbuffer.pixelCount())
      throw Error("reference image: the error bound does not match the G-buffer");
    for (const auto& c : ch::rgb(ch::kIndirectBound)) channelNames.push_back(c);
  }
  Image image(gbuffer.width, gbuffer.height, channelNames);
  const int nc = image.channelCount();
  for (int y = 0; y < gbuffer.height; ++y)
    for (int x = 0; x < gbuffer.width; ++x) {
      const size_t i = gbuffer.index(x, y);
      float* px = &image.pixels[i * nc];
      if (!gbuffer.valid[i]) {
        for (int c = 0; c < 3; ++c) px[6 + c] = 1.0f;  // V_ind: no light to lose
        continue;
      }
      const glm::vec3 albedo = gbuffer.albedo.empty() ? glm::vec3(0.0f) : gbuffer.albedo[i];
      const glm::vec3 e = result.eInd[i], eNoVis = result.eIndNoVis[i];
      const glm::vec3 ed = eDir.empty() ? glm::vec3(0.0f) : eDir[i];
      const LightingChannels l = lightingChannels(albedo, e, eNoVis, ed);
      const glm::vec3 values[8] = {e, eNoVis, l.visibility, ed, l.radianceIndirect, l.radianceDirect, l.final, albedo};
      for (int k = 0; k < 8; ++k)
        for (int c = 0; c < 3; ++c) px[3 * k + c] = values[k][c];
      px[24] = 1.0f;
      // The exact frame: the same E_ind with the ray-traced direct light (lightingChannels, E_dir_traced for E_dir).
      const glm::vec3 edt = eDirTraced.empty() ? glm::vec3(0.0f) : eDirTraced[i];
      const LightingChannels t = lightingChannels(albedo, e, eNoVis, edt);
      const glm::vec3 traced[3] = {edt, t.radianceDirect, t.final};
      for (int k = 0; k < 3; ++k)
        for (int c = 0; c < 3; ++c) px[25 + 3 * k + c] = traced[k][c];
    }
  if (!result.eIndBound.empty()) {
    const auto names = ch::rgb(ch::kIndirectBound);
    for (int c = 0; c < 3; ++c) {
      const int bound = image.requireChannel(names[c]);
      for (size_t i = 0; i < gbuffer.pixelCount(); ++i)
        image.pixels[i * nc + bound] = gbuffer.valid[i] ? result.eIndBound[i][c] : 0.0f;
    }
  }
  if (layers)
    for (size_t l = 0; l < layers->lightIndex.size(); ++l)
      fillLightLayer(image, gbuffer, layers->lightIndex[l], result.lightInd[l], result.lightIndNoVis[l],
                     layers->eDir[l]);
  image.strings[ch::kAttrVersion] = versionString();
  image.strings[ch::kAttrCommand] = "reference";
  image.strings[ch::kAttrScene] = header.scenePath;
  image.strings[ch::kAttrParams] = header.paramsJson;
  image.strings[ch::kAttrStats] = jsonText(gatherStatsJson(result));
  image.strings[kAttrInputsHash] = hashHex(header.inputsHash);
  if (header.slice >= 0) {
    image.strings[kAttrTile] = std::to_string(header.slice) + "/" + std::to_string(header.sliceCount);
    image.strings[kAttrSliceChecksum] = sliceChecksum(image, header.tileSize, header.slice, header.sliceCount);
  }
  if (singleRsm) {
    image.matrices[ch::kAttrLightFromWorld] = singleRsm->view.lightFromWorld;
    image.matrices[ch::kAttrClipFromLight] = singleRsm->view.clipFromLight;
  }
  image.matrices[ch::kAttrCameraFromWorld] = gbuffer.cameraFromWorld;
  image.matrices[ch::kAttrClipFromCamera] = gbuffer.clipFromCamera;
  return image;
}

namespace {

// A part's owned pixels are what its renderer wrote: they match the checksum it stored and are finite.
void verifyOwnedPixels(const Image& part, const std::string& name, int tileSize) {
  int slice = 0, count = 0;
  parseSliceLabel(part.strings.at(kAttrTile), slice, count);
  auto stored = part.strings.find(kAttrSliceChecksum);
  if (stored == part.strings.end())
    throw InputError(name, "has no rsmref:sliceChecksum (written by an older rsmref? render the slice again)");
  if (stored->second != sliceChecksum(part, tileSize, slice, count))
    throw InputError(name,
                     "its pixels do not match its rsmref:sliceChecksum (edited, converted to half or "
                     "integers, or relabelled?)");
  const int tiles = tileCount(part.width, part.height, tileSize);
  for (int t = slice; t < tiles; t += count) {
    const Tile tile = tileAt(part.width, part.height, tileSize, t);
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x)
        for (int c = 0; c < part.channelCount(); ++c)
          if (!std::isfinite(part.at(x, y, c)))
            throw InputError(name, "holds a non-finite value at pixel (" + std::to_string(x) + ", " +
                                       std::to_string(y) + ") of channel " + part.channels[c]);
  }
}

}  // namespace

namespace {

std::string stringAttribute(const Image& im, const std::string& key) {
  auto it = im.strings.find(key);
  return it == im.strings.end() ? std::string() : it->second;
}

}  // namespace

void ReferenceMerger::add(const Image& p, const std::string& name) {
  const std::string tile = stringAttribute(p, kAttrTile);
  int s = -1, n = -1;
  if (tile.empty()) throw InputError(name, "is not a partial reference (no rsmref:tile = \"i/N\" in its header)");
  if (!parseSliceLabel(tile, s, n)) throw InputError(name, "has a malformed rsmref:tile \"" + tile + "\"");
  nlohmann::json params = nlohmann::json::parse(stringAttribute(p, ch::kAttrParams), nullptr, false);
  if (params.is_discarded() || !params.is_object()) throw InputError(name, "has no readable rsmref:params header");
  if (owner_.empty()) {
    first(p, name, n, params);
  } else {
    if (n != sliceCount_)
      throw InputError(name, "is slice " + tile + " but " + firstName_ + " is of " + std::to_string(sliceCount_));
    if (params != params_) throw InputError(name, "was rendered with other parameters than " + firstName_);
    if (stringAttribute(p, kAttrInputsHash) != inputsHash_)
      throw InputError(name, "was rendered from other inputs (scene, RSM or G-buffer) than " + firstName_);
    if (p.width != merged_.width || p.height != merged_.height || p.channels.size() != merged_.channels.size())
      throw InputError(name, "differs in size or channels from " + firstName_);
  }
  if (const auto seen = owner_.find(s); seen != owner_.end())
    throw InputError(name, "repeats slice " + tile + " (also in " + seen->second + ")");
  verifyOwnedPixels(p, name, tileSize_);
  owner_.emplace(s, name);
  // Channels are looked up by name in every part (a reader may reorder them).
  std::vector<int> map;
  for (const auto& c : merged_.channels) map.push_back(p.requireChannel(c));
  const int tiles = tileCount(merged_.width, merged_.height, tileSize_);
  const int nc = merged_.channelCount();
  for (int t = s; t < tiles; t += sliceCount_) {
    const Tile tt = tileAt(merged_.width, merged_.height, tileSize_, t);
    for (int y = tt.y0; y < tt.y1; ++y)
      for (int x = tt.x0; x < tt.x1; ++x)
        for (int c = 0; c < nc; ++c) merged_.at(x, y, c) = p.at(x, y, map[c]);
  }
  addStats(p);
}

void ReferenceMerger::first(const Image& p, const std::string& name, int sliceCount, const nlohmann::json& params) {
  // The gather's parameters sit under "gather" in a full command's params (or at the top level).
  const nlohmann::json& gatherParams = params.contains("gather") ? params["gather"] : params;
  if (!gatherParams.is_object() || !gatherParams.contains("tileSize"))
    throw InputError(name, "has no tileSize in rsmref:params");
  tileSize_ = JsonReader(name, JsonReader::Wording::Parameter).integer(gatherParams["tileSize"], "tileSize");
  if (tileSize_ < 1) throw InputError(name, "has an invalid tileSize");
  sliceCount_ = sliceCount;
  params_ = params;
  firstName_ = name;
  inputsHash_ = stringAttribute(p, kAttrInputsHash);
  merged_ = Image(p.width, p.height, p.channels);
  merged_.strings = p.strings;
  merged_.matrices = p.matrices;
  merged_.strings.erase(kAttrTile);
  merged_.strings.erase(kAttrSliceChecksum);
}

// Statistics: counts add up; seconds add up to the total machine time spent.
void ReferenceMerger::addStats(const Image& p) {
  nlohmann::json s = nlohmann::json::parse(stringAttribute(p, ch::kAttrStats), nullptr, false);
  if (!s.is_object()) return;
  for (const char* key :
       {"pairs", "culled", "raysCast", "raysOccluded", "raysCertain", "raysCertainOccluded", "raysCertainSplit"})
    if (s.contains(key) && s[key].is_number()) stats_[key] = stats_.value(key, uint64_t(0)) + s[key].get<uint64_t>();
  if (s.contains("seconds") && s["seconds"].is_number())
    stats_["secondsSum"] = stats_.value("secondsSum", 0.0) + s["seconds"].get<double>();
  if (s.contains("cpuSeconds") && s["cpuSeconds"].is_number())
    stats_["cpuSecondsSum"] = stats_.value("cpuSecondsSum", 0.0) + s["cpuSeconds"].get<double>();
  if (s.contains("vpls")) stats_["vpls"] = s["vpls"];
}

Image ReferenceMerger::finish() {
  if (owner_.empty()) throw Error("merge: no parts given");
  // owner_ is ordered by slice: the first gap is the first missing slice (no table of N entries for a part that
  // claims to be of 2^31 - 1).
  int expected = 0;
  for (const auto& entry : owner_) {
    if (entry.first != expected) break;
    ++expected;
  }
  if (expected < sliceCount_)
    throw Error("merge: slice " + std::to_string(expected) + "/" + std::to_string(sliceCount_) + " is missing");
  stats_["mergedParts"] = owner_.size();
  merged_.strings[ch::kAttrStats] = jsonText(stats_);
  return std::move(merged_);
}

Image mergeReferenceParts(const std::vector<Image>& parts, const std::vector<std::string>& names) {
  ReferenceMerger merger;
  for (size_t i = 0; i < parts.size(); ++i)
    merger.add(parts[i], i < names.size() ? names[i] : "part " + std::to_string(i));
  return merger.finish();
}

}  // namespace rsmref
