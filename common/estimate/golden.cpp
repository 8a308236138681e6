#include "common/estimate/golden.h"
#include "common/core/json_text.h"
#include "common/scene/scene_json.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include <glm/vec4.hpp>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/hash.h"
#include "common/core/parallel.h"
#include "common/core/version.h"
#include "common/raster/buffers_io.h"
#include "common/raster/direct.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const char* methodName(EstimateMethod m) {
  switch (m) {
    case EstimateMethod::Rsm: return "rsm";
    case EstimateMethod::Radial: return "radial";
    default: return "mlb";
  }
}
const char* variantName(MlbVariant v) {
  switch (v) {
    case MlbVariant::Basic: return "basic";
    case MlbVariant::Branchless: return "branchless";
    default: return "improved";
  }
}

template <class T>
T enumFrom(const json& v, const std::string& key, const std::vector<std::pair<std::string, T>>& names,
           const std::string& file) {
  if (!v.is_string()) throw InputError(file, "parameter '" + key + "' must be a string");
  for (const auto& [n, e] : names)
    if (v.get<std::string>() == n) return e;
  std::string list;
  for (const auto& [n, e] : names) list += (list.empty() ? "" : "|") + n;
  throw InputError(file, "parameter '" + key + "' must be " + list + ", not '" + v.get<std::string>() + "'");
}

double numberFrom(const json& v, const std::string& key, const std::string& file) {
  if (!v.is_number()) throw InputError(file, "parameter '" + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InputError(file, "parameter '" + key + "' must be finite");
  return d;
}

int intFrom(const json& v, const std::string& key, const std::string& file) {
  const double d = numberFrom(v, key, file);
  if (d != std::floor(d) || std::fabs(d) > 2147483647.0)
    throw InputError(file, "parameter '" + key + "' must be an integer");
  return static_cast<int>(d);
}

bool boolFrom(const json& v, const std::string& key, const std::string& file) {
  if (!v.is_boolean()) throw InputError(file, "parameter '" + key + "' must be true or false");
  return v.get<bool>();
}


bool allHalf(const Image& image) {
  for (float v : image.pixels)
    if (!(quantizeHalf(v) == v)) return false;
  return true;
}

void stamp(Image& image, const std::string& paramsText) {
  image.strings[channels::kAttrVersion] = versionString();
  image.strings[channels::kAttrCommand] = "golden";
  image.strings[channels::kAttrParams] = paramsText;
}

}  // namespace

Image indirectRawImage(const IndirectBuffer& ind) {
  const auto e = channels::rgb(channels::kIndirect), en = channels::rgb(channels::kIndirectNoVis);
  Image img(ind.width, ind.height,
            {e[0], e[1], e[2], en[0], en[1], en[2], channels::kDepth, channels::kMask});
  for (int y = 0; y < ind.height; ++y)
    for (int x = 0; x < ind.width; ++x) {
      const size_t i = static_cast<size_t>(y) * ind.width + x;
      for (int c = 0; c < 3; ++c) {
        img.at(x, y, c) = ind.irradiance[i][c];
        img.at(x, y, 3 + c) = ind.irradianceNoVis[i][c];
      }
      img.at(x, y, 6) = ind.depth[i];
      img.at(x, y, 7) = ind.valid[i] ? 1.0f : 0.0f;
    }
  return img;
}

Image indirectImage(const GBuffer& g, const EstimateFrame& frame) {
  const auto e = channels::rgb(channels::kIndirect), en = channels::rgb(channels::kIndirectNoVis);
  Image img(g.width, g.height, {e[0], e[1], e[2], en[0], en[1], en[2], channels::kMask});
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.index(x, y);
      for (int c = 0; c < 3; ++c) {
        img.at(x, y, c) = frame.indirect[i][c];
        img.at(x, y, 3 + c) = frame.indirectNoVis[i][c];
      }
      img.at(x, y, 6) = g.valid[i] ? 1.0f : 0.0f;
    }
  img.matrices[channels::kAttrCameraFromWorld] = g.cameraFromWorld;
  img.matrices[channels::kAttrClipFromCamera] = g.clipFromCamera;
  return img;
}

// final.exr keeps what a port's last pass writes: the composed radiance, its two parts, E_dir and the mask.
Image finalImage(const Image& composed) {
  std::vector<std::string> names;
  for (const std::string& base : {channels::kFinal, channels::kRadianceDirect, channels::kRadianceIndirect, channels::kDirect})
    for (const std::string& c : channels::rgb(base)) names.push_back(c);
  names.push_back(channels::kMask);
  Image img(composed.width, composed.height, names);
  for (size_t k = 0; k < names.size(); ++k) img.setPlane(names[k], composed.plane(names[k]));
  img.strings = composed.strings;
  img.matrices = composed.matrices;
  return img;
}

namespace {
std::vector<float> requiredPlane(const Image& image, const std::string& channel, const std::string& file) {
  if (!image.hasChannel(channel)) throw InputError(file, "has no channel '" + channel + "'");
  return image.plane(channel);
}
std::vector<glm::vec3> requiredRgb(const Image& image, const std::string& base, const std::string& file) {
  const auto names = channels::rgb(base);
  const std::vector<float> r = requiredPlane(image, names[0], file), g = requiredPlane(image, names[1], file),
                           b = requiredPlane(image, names[2], file);
  std::vector<glm::vec3> out(r.size());
  for (size_t i = 0; i < r.size(); ++i) out[i] = glm::vec3(r[i], g[i], b[i]);
  return out;
}
}  // namespace

IndirectBuffer imageToIndirectBuffer(const Image& image, const GBuffer& g, const std::string& file) {
  IndirectBuffer ind;
  ind.width = image.width;
  ind.height = image.height;
  if (ind.width < 1 || ind.height < 1 || ind.width > 4 * g.width || ind.height > 4 * g.height)
    throw InputError(file, "is " + std::to_string(ind.width) + "x" + std::to_string(ind.height) +
                               ", not an indirect buffer of the " + std::to_string(g.width) + "x" +
                               std::to_string(g.height) + " G-buffer");
  ind.irradiance = requiredRgb(image, channels::kIndirect, file);
  ind.irradianceNoVis = requiredRgb(image, channels::kIndirectNoVis, file);
  ind.depth = requiredPlane(image, channels::kDepth, file);
  const std::vector<float> mask = requiredPlane(image, channels::kMask, file);
  ind.valid.resize(mask.size());
  ind.gbufferIndex.resize(mask.size());
  for (int y = 0; y < ind.height; ++y)
    for (int x = 0; x < ind.width; ++x) {
      const size_t i = static_cast<size_t>(y) * ind.width + x;
      ind.valid[i] = mask[i] >= 0.5f ? 1 : 0;
      ind.gbufferIndex[i] = static_cast<int32_t>(
          g.index(gbufferCoordinate(x, g.width, ind.width), gbufferCoordinate(y, g.height, ind.height)));
    }
  return ind;
}

EstimateFrame imageToEstimateFrame(const Image& image, const GBuffer& g, const std::string& file) {
  if (image.width != g.width || image.height != g.height)
    throw InputError(file, "is " + std::to_string(image.width) + "x" + std::to_string(image.height) + ", the G-buffer " +
                               std::to_string(g.width) + "x" + std::to_string(g.height));
  EstimateFrame f;
  f.indirect = requiredRgb(image, channels::kIndirect, file);
  f.indirectNoVis = requiredRgb(image, channels::kIndirectNoVis, file);
  f.indirectRaw.assign(f.indirect.size(), glm::vec3(0.0f));
  return f;
}

json goldenParamsToJson(const GoldenParams& p) {
  const EstimateOptions& e = p.estimate;
  json j;
  j["rsmSize"] = p.rsmSize;
  j["precision"] = p.fp16 ? "fp16" : "fp32";
  j["shadowKernel"] = p.shadowKernel;
  j["shadowBias"] = p.shadowBias;
  j["method"] = methodName(e.method);
  j["kernel"] = e.kernel.kind == KernelKind::Thesis ? "thesis" : "physical";
  j["kernelDiscTerm"] = e.kernel.discTerm;
  j["kernelMinDistance"] = e.kernel.minDistance;
  j["paths"] = e.paths;
  j["samplesPerPath"] = e.samplesPerPath;
  j["slots"] = e.slots;
  j["mlbVariant"] = variantName(e.variant);
  j["angleJitter"] = e.angleJitter;
  j["scaleJitter"] = e.scaleJitter;
  j["rsmSamples"] = e.rsmSamples;
  j["rsmWeights"] = e.weights == RsmWeights::Unbiased ? "unbiased" : "paper";
  j["rmax"] = e.rmax;
  j["seed"] = e.seed;
  j["indirectScale"] = e.indirectScale;
  j["blur"] = p.blur.enabled;
  j["blurSize"] = p.blur.size;
  j["blurDepthTolerance"] = p.blur.depthTolerance;
  j["blurNormalExponent"] = p.blur.normalExponent;
  j["blurSeparable"] = p.blur.separable;
  return j;
}

GoldenParams goldenParamsFromJson(const json& j, const std::string& file) {
  if (!j.is_object()) throw InputError(file, "parameters must be a JSON object");
  GoldenParams p;
  EstimateOptions& e = p.estimate;
  for (const auto& [key, v] : j.items()) {
    if (key == "rsmSize") p.rsmSize = intFrom(v, key, file);
    else if (key == "precision") p.fp16 = enumFrom<bool>(v, key, {{"fp32", false}, {"fp16", true}}, file);
    else if (key == "shadowKernel") p.shadowKernel = intFrom(v, key, file);
    else if (key == "shadowBias") p.shadowBias = static_cast<float>(numberFrom(v, key, file));
    else if (key == "method")
      e.method = enumFrom<EstimateMethod>(
          v, key, {{"rsm", EstimateMethod::Rsm}, {"radial", EstimateMethod::Radial}, {"mlb", EstimateMethod::Mlb}},
          file);
    else if (key == "kernel")
      e.kernel.kind =
          enumFrom<KernelKind>(v, key, {{"physical", KernelKind::Physical}, {"thesis", KernelKind::Thesis}}, file);
    else if (key == "kernelDiscTerm") e.kernel.discTerm = boolFrom(v, key, file);
    else if (key == "kernelMinDistance") e.kernel.minDistance = static_cast<float>(numberFrom(v, key, file));
    else if (key == "paths") e.paths = intFrom(v, key, file);
    else if (key == "samplesPerPath") e.samplesPerPath = intFrom(v, key, file);
    else if (key == "slots") e.slots = intFrom(v, key, file);
    else if (key == "mlbVariant")
      e.variant = enumFrom<MlbVariant>(
          v, key,
          {{"basic", MlbVariant::Basic}, {"improved", MlbVariant::Improved}, {"branchless", MlbVariant::Branchless}},
          file);
    else if (key == "angleJitter") e.angleJitter = static_cast<float>(numberFrom(v, key, file));
    else if (key == "scaleJitter") e.scaleJitter = static_cast<float>(numberFrom(v, key, file));
    else if (key == "rsmSamples") e.rsmSamples = intFrom(v, key, file);
    else if (key == "rsmWeights")
      e.weights = enumFrom<RsmWeights>(v, key, {{"paper", RsmWeights::Paper}, {"unbiased", RsmWeights::Unbiased}}, file);
    else if (key == "rmax") e.rmax = static_cast<float>(numberFrom(v, key, file));
    else if (key == "seed") {
      const double d = numberFrom(v, key, file);
      if (d < 0 || d > 4294967295.0 || d != std::floor(d))
        throw InputError(file, "parameter 'seed' must be an integer in [0, 2^32)");
      e.seed = static_cast<uint32_t>(d);
    } else if (key == "indirectScale") e.indirectScale = static_cast<float>(numberFrom(v, key, file));
    else if (key == "blur") p.blur.enabled = boolFrom(v, key, file);
    else if (key == "blurSize") p.blur.size = intFrom(v, key, file);
    else if (key == "blurDepthTolerance") p.blur.depthTolerance = static_cast<float>(numberFrom(v, key, file));
    else if (key == "blurNormalExponent") p.blur.normalExponent = static_cast<float>(numberFrom(v, key, file));
    else if (key == "blurSeparable") p.blur.separable = boolFrom(v, key, file);
    else throw InputError(file, "unknown parameter '" + key + "'");
  }
  if (p.rsmSize < 1 || p.rsmSize > 8192) throw InputError(file, "parameter 'rsmSize' must be in [1, 8192]");
  if (const std::string problem = blurSizeProblem(p.blur.size); !problem.empty())
    throw InputError(file, "parameter 'blurSize' " + problem);
  p.estimate.fp16 = p.fp16;
  return p;
}

json completeGoldenParams(const json& params, const std::string& file, std::vector<std::string>& defaulted) {
  json full = goldenParamsToJson(goldenParamsFromJson(params, file));
  const json defaults = goldenParamsToJson(GoldenParams{});
  for (const auto& [key, v] : defaults.items())
    if (!params.contains(key)) {
      defaulted.push_back(key);
      if (key == "shadowBias") full.erase(key);  // the scene's default: resolved by the pipeline only
    }
  return full;
}

namespace {
void collectDifferences(const json& va, const json& vb, const std::string& name, std::vector<std::string>& out) {
  if (va.is_object() && vb.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, v] : va.items()) keys.insert(k);
    for (const auto& [k, v] : vb.items()) keys.insert(k);
    for (const std::string& k : keys)
      collectDifferences(va.contains(k) ? va.at(k) : json("(absent)"), vb.contains(k) ? vb.at(k) : json("(absent)"),
                         name.empty() ? k : name + "." + k, out);
    return;
  }
  if (va.is_array() && vb.is_array() && va.size() == vb.size()) {
    const size_t before = out.size();
    for (size_t i = 0; i < va.size(); ++i) {
      std::vector<std::string> sub;
      collectDifferences(va[i], vb[i], name, sub);
      if (!sub.empty()) {
        out.push_back(name + " (" + jsonText(va) + " vs " + jsonText(vb) + ")");
        break;
      }
    }
    (void)before;
    return;
  }
  // Numbers compare at float precision: a port writes 0.05 where the golden holds float(0.05) widened.
  const bool same = (va.is_number() && vb.is_number())
                        ? static_cast<float>(va.get<double>()) == static_cast<float>(vb.get<double>())
                        : va == vb;
  if (!same) out.push_back(name + " (" + jsonText(va) + " vs " + jsonText(vb) + ")");
}
}  // namespace

std::vector<std::string> differingParams(const json& a, const json& b, const std::vector<std::string>& ignore) {
  json ca = a, cb = b;
  for (const std::string& k : ignore) {
    if (ca.is_object()) ca.erase(k);
    if (cb.is_object()) cb.erase(k);
  }
  std::vector<std::string> out;
  collectDifferences(ca, cb, "", out);
  return out;
}

json setupToJson(const Camera& c, const Light& l) {
  json j;
  j["camera"] = cameraToJson(c);
  j["light"] = lightToJson(l);
  return j;
}

namespace {
const json& member(const json& j, const char* key, const std::string& where, const std::string& file) {
  if (!j.is_object() || !j.contains(key)) throw InputError(file, "setup has no '" + where + key + "'");
  return j.at(key);
}
float setupFloat(const json& j, const char* key, const std::string& where, const std::string& file) {
  return static_cast<float>(numberFrom(member(j, key, where, file), where + key, file));
}
glm::vec3 setupVec3(const json& j, const char* key, const std::string& where, const std::string& file) {
  const json& v = member(j, key, where, file);
  if (!v.is_array() || v.size() != 3) throw InputError(file, "setup '" + where + key + "' must be [x, y, z]");
  return glm::vec3(static_cast<float>(numberFrom(v[0], where + key, file)),
                   static_cast<float>(numberFrom(v[1], where + key, file)),
                   static_cast<float>(numberFrom(v[2], where + key, file)));
}
}  // namespace

void setupFromJson(const json& setup, const std::string& file, Camera& c, Light& l) {
  const json& cj = member(setup, "camera", "", file);
  c.eye = setupVec3(cj, "eye", "camera.", file);
  c.target = setupVec3(cj, "target", "camera.", file);
  c.up = setupVec3(cj, "up", "camera.", file);
  c.yfov = setupFloat(cj, "yfov", "camera.", file);
  c.width = intFrom(member(cj, "width", "camera.", file), "camera.width", file);
  c.height = intFrom(member(cj, "height", "camera.", file), "camera.height", file);
  c.znear = setupFloat(cj, "znear", "camera.", file);
  c.zfar = setupFloat(cj, "zfar", "camera.", file);
  if (c.width < 1 || c.height < 1 || c.width > 16384 || c.height > 16384)
    throw InputError(file, "setup camera size must be in [1, 16384]");
  const json& lj = member(setup, "light", "", file);
  l.type = enumFrom<LightType>(member(lj, "type", "light.", file), "light.type",
                               {{"spot", LightType::Spot}, {"directional", LightType::Directional}}, file);
  l.position = setupVec3(lj, "position", "light.", file);
  l.direction = setupVec3(lj, "direction", "light.", file);
  l.color = setupVec3(lj, "color", "light.", file);
  l.intensity = setupFloat(lj, "intensity", "light.", file);
  l.innerConeAngle = setupFloat(lj, "innerConeAngle", "light.", file);
  l.outerConeAngle = setupFloat(lj, "outerConeAngle", "light.", file);
  l.orthoHalfExtent = setupFloat(lj, "orthoHalfExtent", "light.", file);
}

Image& GoldenStages::stage(int i) {
  switch (i) {
    case 0: return rsm;
    case 1: return gbuffer;
    case 2: return indirectRaw;
    case 3: return indirect;
    default: return final;
  }
}
const Image& GoldenStages::stage(int i) const { return const_cast<GoldenStages*>(this)->stage(i); }

IndirectBuffer estimateWithSlotMapping(const Estimator& est, const GBuffer& g,
                                       const std::function<int(float, float, float)>& slotMapping) {
  const EstimateOptions& o = est.options();
  if (o.method != EstimateMethod::Mlb) return est.estimate(g);
  IndirectBuffer out;
  out.width = indirectDimension(g.width, o.indirectScale);
  out.height = indirectDimension(g.height, o.indirectScale);
  const size_t n = static_cast<size_t>(out.width) * out.height;
  out.irradiance.assign(n, glm::vec3(0.0f));
  out.irradianceNoVis.assign(n, glm::vec3(0.0f));
  out.depth.assign(n, 0.0f);
  out.valid.assign(n, 0);
  out.gbufferIndex.assign(n, 0);
  const PreparedRsm& prsm = est.preparedRsm();
  const int M = std::max(1, o.slots);
  parallelForTiles(out.width, out.height, 16, [&](const Tile& tile) {
    EstimatorStats st;
    std::vector<SampleRecord> trace;
    MicroLinearBuffer mlb(o.slots, o.variant);
    for (int y = tile.y0; y < tile.y1; ++y) {
      const int gy = gbufferCoordinate(y, g.height, out.height);
      for (int x = tile.x0; x < tile.x1; ++x) {
        const int gx = gbufferCoordinate(x, g.width, out.width);
        const size_t gi = g.index(gx, gy);
        const size_t oi = static_cast<size_t>(y) * out.width + x;
        out.gbufferIndex[oi] = static_cast<int32_t>(gi);
        if (!g.valid[gi]) continue;
        out.valid[oi] = 1;
        out.depth[oi] = g.depth[gi];
        trace.clear();
        Estimator::Result r;
        // mlb = nullptr: the radial samples without visibility, each recorded in path order.
        if (!est.estimatePixel(static_cast<uint32_t>(x), static_cast<uint32_t>(y), g.pWorld[gi], g.nWorld[gi], r, st,
                               nullptr, &trace))
          continue;
        const glm::vec4 lv = prsm.lightFromWorld * glm::vec4(g.pWorld[gi], 1.0f);
        glm::vec3 E(0.0f), Enovis(0.0f);
        int path = -1;
        for (const SampleRecord& s : trace) {
          if (s.path != path) {
            mlb.beginPath();
            path = s.path;
          }
          const PackedTexel& T = prsm.texels[static_cast<size_t>(s.texelY) * prsm.width + s.texelX];
          const glm::vec3 contribution = (s.weight * s.geometry) * glm::vec3(T.fr, T.fg, T.fb);
          Enovis += contribution;
          const int slot = std::clamp(slotMapping(T.lx - lv.x, T.ly - lv.y, T.lz - lv.z), 0, M - 1);
          const float nu = mlb.visibility(slot);
          if (o.variant == MlbVariant::Branchless) E += nu * contribution;
          else if (nu != 0.0f) E += contribution;
        }
        out.irradiance[oi] = E;
        out.irradianceNoVis[oi] = Enovis;
      }
    }
  });
  if (o.fp16) {
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        out.irradiance[i][c] = quantizeHalf(out.irradiance[i][c]);
        out.irradianceNoVis[i][c] = quantizeHalf(out.irradianceNoVis[i][c]);
      }
      out.depth[i] = quantizeHalf(out.depth[i]);
    }
  }
  return out;
}

Image indirectRawStage(const Rsm& rsm, const GBuffer& g, const GoldenParams& params, const GoldenHooks& hooks,
                       IndirectBuffer* buffer) {
  EstimateOptions eo = params.estimate;
  eo.fp16 = params.fp16;
  const Estimator estimator(rsm, eo);
  IndirectBuffer ind = (hooks.slotMapping && eo.method == EstimateMethod::Mlb)
                           ? estimateWithSlotMapping(estimator, g, hooks.slotMapping)
                           : estimator.estimate(g);
  Image image = indirectRawImage(ind);
  if (buffer) *buffer = std::move(ind);
  return image;
}

Image indirectStage(const IndirectBuffer& ind, const GBuffer& g, const GoldenParams& params, EstimateFrame* frame) {
  EstimateFrame f = postProcess(ind, g, params.blur);
  Image image = indirectImage(g, f);
  if (frame) *frame = std::move(f);
  return image;
}

Image finalStage(const EstimateFrame& frame, const GBuffer& g, const Light& light) {
  return finalImage(composeEstimateImage(g, frame, directIrradiance(g, light)));
}

GoldenStages renderGoldenStages(const Scene& scene, const Camera& camera, const Light& light, const GoldenParams& params,
                                const GoldenHooks& hooks) {
  GoldenStages out;
  RsmOptions ro;
  ro.size = params.rsmSize;
  ro.fp16 = params.fp16;
  Rsm rsm = renderRsm(scene, light, ro);
  if (hooks.editRsm) hooks.editRsm(rsm);

  GBufferOptions go;
  go.shadowKernel = params.shadowKernel;
  go.shadowBias = params.shadowBias;
  go.fp16 = params.fp16;
  out.shadowBias = resolveShadowBias(scene, go);
  go.shadowBias = out.shadowBias;
  GBuffer g = renderGBuffer(scene, camera, rsm, go);
  if (hooks.editGBuffer) hooks.editGBuffer(g);

  IndirectBuffer ind;
  EstimateFrame frame;
  out.rsm = rsmToImage(rsm);
  out.gbuffer = gbufferToImage(g);
  out.indirectRaw = indirectRawStage(rsm, g, params, hooks, &ind);
  out.indirect = indirectStage(ind, g, params, &frame);
  out.final = finalStage(frame, g, light);
  json pj = goldenParamsToJson(params);
  pj["shadowBias"] = out.shadowBias;
  const std::string paramsText = jsonText(pj);
  for (int i = 0; i < kGoldenStageCount; ++i) stamp(out.stage(i), paramsText);
  return out;
}


std::string fnv1a64Hex(const void* data, size_t size, uint64_t seed) { return hex64(fnv1a64Update(seed, data, size)); }

std::string pixelChecksum(const Image& image) {
  std::vector<std::string> names = image.channels;
  std::sort(names.begin(), names.end());
  uint64_t h = kFnv1a64Offset;
  const int32_t dims[2] = {image.width, image.height};
  h = fnv1a64Update(h, dims, sizeof dims);
  for (const std::string& name : names) {
    h = fnv1a64Update(h, name.data(), name.size() + 1);
    const int c = image.channelIndex(name);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const float v = image.at(x, y, c);
        uint32_t bits;
        std::memcpy(&bits, &v, 4);
        const unsigned char le[4] = {static_cast<unsigned char>(bits), static_cast<unsigned char>(bits >> 8),
                                     static_cast<unsigned char>(bits >> 16), static_cast<unsigned char>(bits >> 24)};
        h = fnv1a64Update(h, le, 4);
      }
  }
  return "fnv1a64:" + hex64(h);
}

std::string goldenChecksumProblem(const json& manifest, const std::string& fileName, const Image& image) {
  if (!manifest.is_object() || !manifest.contains("files") || !manifest["files"].is_object())
    return "manifest.json lists no files and their checksums";
  const json& files = manifest["files"];
  if (!files.contains(fileName) || !files[fileName].is_object() || !files[fileName].contains("checksum") ||
      !files[fileName]["checksum"].is_string())
    return "not listed with a checksum in manifest.json";
  const std::string listed = files[fileName]["checksum"].get<std::string>();
  const std::string actual = pixelChecksum(image);
  if (listed == actual) return "";
  return "pixel checksum " + actual + " differs from manifest.json's " + listed +
         ": the golden file was changed after `rsmref golden` wrote it (re-bless with scripts/bless-golden)";
}

json goldenManifest(const GoldenStages& stages, const GoldenParams& params, const std::string& scenePath,
                    const Camera& camera, const Light& light) {
  json m;
  m["format"] = kGoldenFormat;
  m["rsmref"] = {{"version", versionString()}, {"commit", gitCommit()}};
  m["scene"] = {{"file", fs::path(scenePath).filename().string()}, {"hash", sceneHash(scenePath)}};
  m["setup"] = setupToJson(camera, light);
  json pj = goldenParamsToJson(params);
  pj["shadowBias"] = stages.shadowBias;
  m["params"] = pj;
  json files = json::object();
  for (int i = 0; i < kGoldenStageCount; ++i) {
    const Image& img = stages.stage(i);
    files[std::string(kGoldenStageNames[i]) + ".exr"] = {{"width", img.width},
                                                          {"height", img.height},
                                                          {"channels", img.channels},
                                                          {"pixelType", allHalf(img) ? "half" : "float"},
                                                          {"checksum", pixelChecksum(img)}};
  }
  m["files"] = files;
  return m;
}

json writeGoldenSet(const std::string& dir, const GoldenStages& stages, const GoldenParams& params,
                    const std::string& scenePath, const Camera& camera, const Light& light) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create the folder (" + ec.message() + ")");
  const json manifest = goldenManifest(stages, params, scenePath, camera, light);
  for (int i = 0; i < kGoldenStageCount; ++i) {
    const Image& img = stages.stage(i);
    const std::string name = std::string(kGoldenStageNames[i]) + ".exr";
    writeExr((fs::path(dir) / name).string(), img, allHalf(img) ? PixelType::Half : PixelType::Float);
  }
  writeTextFileAtomic((fs::path(dir) / kGoldenManifestName).string(), jsonText(manifest, 2) + "\n");
  return manifest;
}

}  // namespace rsmref
