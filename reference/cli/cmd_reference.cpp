// rsmref reference [SCENE] -o FILE.exr: the ground truth (thesis 5.2): every G-buffer pixel gathers every RSM
// pixel light, with Embree visibility (reference/gather/gather.h). Also --points FILE, the same sum at given
// (position, normal) pairs, printed as JSON (an irradiance meter). docs/reference.md describes it all.
#include <signal.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/json_text.h"
#include "common/core/image.h"
#include "common/core/version.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_power.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm_render.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"
#include "common/scene/scene_json.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/raster_options.h"
#include "reference/cli/reference_hooks.h"
#include "reference/gather/checkpoint.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"
#include "reference/gather/progress.h"
#include "reference/gather/points_json.h"
#include "reference/gather/reference_image.h"
#include "reference/gather/traced_direct.h"

namespace rsmref::cli {
namespace {

// Set by SIGINT/SIGTERM during a render: the tiles in flight finish (and reach the checkpoint), then it stops.
std::atomic<bool> g_interrupted{false};
extern "C" void onInterrupt(int) { g_interrupted.store(true); }
const ReferenceHooks* g_hooks = nullptr;

struct ReferenceOptions {
  SceneOptions scene;
  RasterOptions raster;
  std::string output;
  KernelOptions kernel;
  std::string visibility = "on";
  float rayEpsilon = -1.0f;
  float nearField = kDefaultNearFieldTexels;
  std::string nearFieldPrecision = "double";
  int tileSize = 16;
  std::string checkpoint;
  std::string tile;
  std::string points;
  bool perLightLayers = false;
  bool quiet = false;
  float windowRmax = 0.0f;  // --window-rmax, or the rmax of --window-of's estimate
  std::string windowOf;
  int pixelSamples = 1;
  bool dryRun = false;
  float tolerance = -1.0f;  // --tolerance ε: the certified mode (certified_gather.h); < 0: the exact sum alone
};

GatherOptions gatherOptionsFrom(const ReferenceOptions& o) {
  GatherOptions g;
  g.kernel = vplKernelFrom(o.kernel);
  g.visibility = o.visibility == "on";
  g.rayEpsilon = o.rayEpsilon;
  g.nearFieldTexels = o.nearField;
  g.nearFieldFloat = o.nearFieldPrecision == "float";
  g.tileSize = o.tileSize;
  g.windowRmax = o.windowRmax;
  g.tolerance = o.tolerance;
  return g;
}

// --window-of FILE: the r_max of the estimate in FILE (its rsmref:params "rmax", as `rsmref estimate` writes it).
float rmaxOfEstimate(const std::string& path) {
  const Image img = readExr(path);
  auto it = img.strings.find(channels::kAttrParams);
  const nlohmann::json p =
      it == img.strings.end() ? nlohmann::json() : nlohmann::json::parse(it->second, nullptr, false);
  if (!p.is_object() || !p.contains("rmax") || !p["rmax"].is_number())
    throw InputError(path,
                     "has no rmax in its rsmref:params header (is it an `rsmref estimate` output? else give "
                     "--window-rmax R)");
  const float rmax = p["rmax"].get<float>();
  if (!(rmax > 0.0f) || !std::isfinite(rmax)) throw InputError(path, "has an rmax that is not a positive number");
  return rmax;
}

// --window-of FILE: its estimate's rmax becomes the window's (before anything is rendered).
void resolveWindow(ReferenceOptions& o) {
  if (o.windowOf.empty()) return;
  if (o.windowRmax > 0.0f) throw Error("reference: give --window-of or --window-rmax, not both");
  o.windowRmax = rmaxOfEstimate(o.windowOf);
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

void parseSlice(const std::string& s, int& slice, int& count) {
  if (!parseSliceLabel(s, slice, count))
    throw Error("--tile " + s + ": expected i/N with 0 <= i < N <= 2147483647, decimal digits only (e.g. 0/4)");
}

// Whether a points file is JSON (its first non-blank byte is [ or {), as readPoints decides.
bool startsLikeJson(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char c = 0;
  while (f.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  return f && (c == '[' || c == '{');
}

// "; a damaged or torn record at byte 9480 dropped with the 2.3 MB after it, which held 47 whole tiles: they are
// rendered again", or "" when nothing was dropped.
std::string droppedText(const Checkpoint& c) {
  if (c.droppedBytes() == 0) return "";
  char buf[256];
  std::snprintf(buf, sizeof buf, "; a damaged or torn record at byte %llu dropped with the %llu bytes from there on",
                static_cast<unsigned long long>(c.droppedOffset()), static_cast<unsigned long long>(c.droppedBytes()));
  std::string s = buf;
  if (c.droppedTiles() > 0)
    s += ", which held " + std::to_string(c.droppedTiles()) + " more whole tile" + (c.droppedTiles() == 1 ? "" : "s") +
         " after it: rendered again";
  return s;
}

// Reads (position, normal) pairs: JSON ([{"position": [x,y,z], "normal": [x,y,z]}, ...] or {"points": [...]})
// or CSV (x,y,z,nx,ny,nz per line; '#' comments and a non-numeric header line are skipped).
void readPoints(const std::string& path, std::vector<glm::vec3>& p, std::vector<glm::vec3>& n) {
  const std::string text = readRegularFile(path, uint64_t(1) << 30, "points file");
  auto addPoint = [&](glm::vec3 pos, glm::vec3 nrm, const std::string& where) {
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(pos[c]) || !std::isfinite(nrm[c])) throw InputError(path, where + ": a value is not finite");
    const float len = glm::length(nrm);
    if (!(len > 0.0f)) throw InputError(path, where + ": the normal is zero");
    p.push_back(pos);
    n.push_back(nrm / len);
  };
  size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && (text[first] == '[' || text[first] == '{')) {
    nlohmann::json j;
    try {
      j = parseJsonUniqueKeys(text);
    } catch (const DuplicateJsonKey& e) {
      throw InputError(path, e.what());
    } catch (const nlohmann::json::exception&) {
      throw InputError(path, "is not valid JSON");
    }
    const nlohmann::json& list = j.is_object() && j.contains("points") ? j["points"] : j;
    if (!list.is_array()) throw InputError(path, "expected an array of points or {\"points\": [...]}");
    auto vec3 = [&](const nlohmann::json& e, const char* a, const char* b, const std::string& where) {
      const nlohmann::json* v = e.contains(a) ? &e[a] : e.contains(b) ? &e[b] : nullptr;
      if (!v || !v->is_array() || v->size() != 3) throw InputError(path, where + ": needs \"" + a + "\": [x, y, z]");
      glm::vec3 r;
      for (int c = 0; c < 3; ++c) {
        if (!(*v)[c].is_number()) throw InputError(path, where + ": \"" + a + "\" holds a non-number");
        r[c] = (*v)[c].get<float>();
      }
      return r;
    };
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string where = "point " + std::to_string(i);
      if (!list[i].is_object()) throw InputError(path, where + " is not an object");
      addPoint(vec3(list[i], "position", "p", where), vec3(list[i], "normal", "n", where), where);
    }
  } else {
    std::istringstream lines(text);
    std::string line;
    int lineNo = 0;
    bool seenData = false;
    while (std::getline(lines, line)) {
      ++lineNo;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      if (line.find_first_not_of(" \t\r,;") == std::string::npos) continue;
      for (char& c : line)
        if (c == ',' || c == ';' || c == '\t') c = ' ';
      std::istringstream fields(line);
      float v[6];
      int k = 0;
      while (k < 6 && fields >> v[k]) ++k;
      std::string rest;
      if (k != 6 || (fields >> rest)) {
        if (!seenData && k == 0) continue;  // a header line
        throw InputError(path, "line " + std::to_string(lineNo) + ": expected x,y,z,nx,ny,nz");
      }
      seenData = true;
      addPoint({v[0], v[1], v[2]}, {v[3], v[4], v[5]}, "line " + std::to_string(lineNo));
    }
  }
  if (p.empty()) throw InputError(path, "holds no points");
}

// --pixel-samples N (N = s², issue 30): the frame averaged over s × s strata of the pixel, one jittered sample in
// each, so that a pixel is an area average as a path tracer's (box filter) is. Each stratum is one whole frame whose
// G-buffer is sampled at the same offset in every pixel; the jitter is a fixed hash of the stratum, and the means
// are taken in double precision in stratum order, so the result has the same bits for any thread count. Every
// channel is the mean of its frames' values (L and final: the mean of ρ/π · E, not ρ̄/π · Ē), but V_ind, which is
// the ratio of the means, and mask, which is the pixel's covered fraction.
// The G-buffer offsets of --pixel-samples' frames, in frame order (pixels from the centres).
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

// The lights' power within a float's range before any work (issue 30: 3e38 W/sr, or 1e38 x 1e38, wrote inf).
void requireFiniteLightPower(const LoadedScene& loaded) {
  const std::vector<size_t> index = usedLightIndices(loaded.lightCandidates);
  std::vector<std::string> names;
  for (size_t i = 0; i < loaded.lights.size(); ++i)
    names.push_back("light " + std::to_string(i < index.size() ? index[i] : i) +
                    (loaded.lights[i].name.empty() ? "" : " ('" + loaded.lights[i].name + "')"));
  if (const std::string problem = lightPowerOverflow(loaded.lights, names, loaded.scene.bounds); !problem.empty())
    throw Error("reference: " + problem);
}

// A non-finite value is a bug or an input out of range, never an output: nothing is written (as estimate).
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

// --dry-run: what the render would gather, without gathering. pairs (G-buffer pixels on a surface x pixel lights,
// before the cosine culling) is the gather's cost in kernel evaluations and an upper bound on its rays; inputs are
// the files the render reads, so that a driver can check them before it submits anything.
// With --pixel-samples, pairs counts every frame's (each frame's G-buffer is sampled at its own offset).
uint64_t runPairs(const GatherSet& gather, int slice, int sliceCount) {
  uint64_t pairs = 0;
  for (int t : sliceTiles(gather.tileCount(), std::max(slice, 0), slice >= 0 ? sliceCount : 1))
    pairs += gather.tilePairs(t);
  return pairs;
}

std::string dryRunJson(const GatherSet& gather, uint64_t pairs, int frames, const std::vector<std::string>& inputs,
                       int slice, int sliceCount) {
  const std::vector<int> tiles = sliceTiles(gather.tileCount(), std::max(slice, 0), slice >= 0 ? sliceCount : 1);
  nlohmann::json j = {{"vpls", gather.vplCount()},
                      {"tiles", gather.tileCount()},
                      {"renderedTiles", tiles.size()},
                      {"pairs", pairs},
                      {"inputs", inputs}};
  if (frames > 1) j["frames"] = frames;  // absent for one: the line stays as it was
  return j.dump() + "\n";
}

void run(const ReferenceOptions& o) {
  g_interrupted.store(false);  // in process (the Python module) an earlier run's interrupt must not stop this one
  if (o.dryRun && !o.points.empty()) throw Error("reference: --dry-run estimates an image render, not --points");
  if (o.output.empty() && o.points.empty() && !o.dryRun)
    throw Error("reference: -o FILE.exr is required (or --points FILE)");
  int slice = -1, sliceCount = 0;
  if (!o.tile.empty()) parseSlice(o.tile, slice, sliceCount);
  if (!o.checkpoint.empty() && !o.output.empty() && sameFile(o.checkpoint, o.output))
    throw Error("reference: --checkpoint and -o name the same file");
  if (o.pixelSamples > 1) {
    const long side = std::lround(std::sqrt(double(o.pixelSamples)));
    if (side * side != o.pixelSamples)
      throw Error("reference: --pixel-samples " + std::to_string(o.pixelSamples) +
                  " is not a square (1, 4, 9, 16, ...): the samples are s x s strata of the pixel");
    if (!o.points.empty() || !o.checkpoint.empty() || !o.tile.empty())
      throw Error(
          "reference: --pixel-samples averages whole frames: it does not combine with --points, "
          "--checkpoint or --tile");
  }
  if (o.tolerance > 0.0f && (!o.points.empty() || !o.checkpoint.empty()))
    throw Error(
        "reference: --tolerance renders an image in one run: it does not combine with --points or --checkpoint");
  requireWritableOutputFile("reference", o.output);
  requireWritableOutputFile("reference --checkpoint", o.checkpoint);
  if (o.windowRmax > 0.0f && slice >= 0)
    throw Error("reference: --window-of / --window-rmax cannot be sliced with --tile (render the window whole)");

  LoadedScene loaded = loadScene(o.scene);
  requireFiniteLightPower(loaded);
  {
    std::vector<std::string> inputs = sceneInputs(loaded, o.scene);
    if (!o.points.empty()) inputs.push_back(o.points);
    if (!o.windowOf.empty()) inputs.push_back(o.windowOf);
    // The checkpoint is read and written, but must be none of the other inputs.
    refuseOverwritingInputs("reference", {o.output, o.checkpoint}, inputs);
  }
  auto memory = [&] {
    MemoryEstimate m = pipelineMemory(loaded, o.raster.rsmSize, kBytesPerCameraPixelBuffers);
    // Each worker holds one tile's double-precision sums with and without visibility.
    const int workers =
        std::max(1, o.scene.threads > 0 ? o.scene.threads : static_cast<int>(std::thread::hardware_concurrency()));
    m.add("tiles in flight", double(o.tileSize) * o.tileSize * workers, 64);
    if (loaded.lights.size() > 1)  // each light's sums (GatherResult::lightInd) and, when asked, its layers
      m.add(std::to_string(loaded.lights.size()) + " lights' images",
            double(loaded.camera.width) * loaded.camera.height * loaded.lights.size(),
            o.perLightLayers ? 24 + 21 * 4 : 24);
    return m;
  };
  {
    MemoryEstimate m = memory();
    if (!o.points.empty()) {
      // Reading: the file's text and, for JSON, its tree (about 8 bytes per byte of text, measured with
      // /usr/bin/time on 600k points: 608 MB peak against 423 MB for the same points as CSV). The output is
      // counted once the points are known (below).
      std::error_code ec;
      const auto size = std::filesystem::file_size(o.points, ec);
      m.add("points file", ec ? 0.0 : double(size), startsLikeJson(o.points) ? 10 : 2);
    }
    m.require("reference");
  }
  // The points are read before any work, so that a bad file is refused at once.
  std::vector<glm::vec3> p, n;
  if (!o.points.empty()) {
    readPoints(o.points, p, n);
    MemoryEstimate m = memory();
    // Per point: position and normal (floats), the two sums (doubles), and its share of the output text.
    m.add(std::to_string(p.size()) + " points", double(p.size()), 2 * 12 + 2 * 24 + kPointsJsonBytesPerPoint);
    m.require("reference");
  }
  const GatherOptions gatherOptions = gatherOptionsFrom(o);
  const RsmOptions rsmOptions = rsmOptionsFrom(o.raster);
  const GBufferOptions gbufferOptions = gbufferOptionsFrom(o.raster);
  const std::vector<LightRsms> lights = renderLightRsms(loaded.scene, loaded.lights, rsmOptions);
  std::vector<const Rsm*> rsms;
  for (const LightRsms& l : lights)
    for (const Rsm& r : l.rsms) rsms.push_back(&r);
  const EmbreeScene embree(loaded.scene);

  nlohmann::json params;
  params["scene"] = {{"hash", loaded.scene.contentHash}};  // identity by content, not by the path's spelling
  params["camera"] = cameraToJson(loaded.camera);
  addLightParams(params, loaded.lightCandidates);
  if (o.perLightLayers) params["perLightLayers"] = true;  // absent unless asked: one-light params stay as they were
  params["raster"] = rasterParamsJson(o.raster, loaded.scene);
  const float epsilon = resolvedRayEpsilon(gatherOptions.rayEpsilon, embree.sceneScale());
  params["gather"] = gatherParamsJson(gatherOptions, epsilon);
  if (o.windowRmax > 0.0f)  // absent otherwise: a full reference's params stay as they were
    params["window"] = {{"rmax", o.windowRmax},
                        {"rule",
                         "texels whose centre is within rmax * RSM width of the shading point's RSM "
                         "projection (common/estimate/estimator_window.h)"},
                        {"of", o.windowOf}};

  if (!o.points.empty()) {
    const GBuffer none = pointsOnlyGBuffer();
    const GatherSet gather(embree, lights, none, gatherOptions);
    std::vector<glm::dvec3> e, eNoVis;
    GatherCounters counters;
    gather.gatherPoints(p, n, e, eNoVis, counters);
    requireFinite(e, eNoVis);
    nlohmann::json head;
    head["version"] = versionString();
    head["params"] = params;
    head["stats"] = {{"vpls", gather.vplCount()},
                     {"pairs", counters.pairs},
                     {"culled", counters.culled},
                     {"raysCast", counters.raysCast},
                     {"raysOccluded", counters.raysOccluded}};
    const std::string text = pointsJsonText(head, p, n, e, eNoVis);
    if (o.output.empty())
      std::cout << text;
    else
      writeTextFileAtomic(o.output, text);
    return;
  }

  if (o.pixelSamples > 1) params["pixelSamples"] = o.pixelSamples;  // absent for one: params stay as they were
  if (o.dryRun) {
    const std::vector<glm::vec2> offsets =
        o.pixelSamples > 1 ? pixelSampleOffsets(o.pixelSamples) : std::vector<glm::vec2>{glm::vec2(0.0f)};
    uint64_t pairs = 0;
    for (const glm::vec2& offset : offsets) {
      GBufferOptions frameOptions = gbufferOptions;
      frameOptions.pixelOffset = offset;
      const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, lights[0], frameOptions);
      pairs += runPairs(GatherSet(embree, lights, gbuffer, gatherOptions), slice, sliceCount);
    }
    const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, lights[0], gbufferOptions);
    std::cout << dryRunJson(GatherSet(embree, lights, gbuffer, gatherOptions), pairs, static_cast<int>(offsets.size()),
                            sceneInputs(loaded, o.scene), slice, sliceCount);
    return;
  }
  const std::string paramsJson = jsonText(params);
  std::unique_ptr<Checkpoint> checkpoint;
  GatherResult result;
  int frameIndex = 0;
  // One frame: the G-buffer sampled at offset (pixels from the centres; --pixel-samples), its gather and image.
  auto renderFrame = [&](const glm::vec2& offset) {
    GBufferOptions frameOptions = gbufferOptions;
    frameOptions.pixelOffset = offset;
    const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, lights[0], frameOptions);
    const std::vector<std::vector<glm::vec3>> eDirPerLight =
        directIrradiancePerLight(gbuffer, lights, gbufferOptions.shadowKernel,
                                 resolveShadowBias(loaded.scene, gbufferOptions), gbufferOptions.fp16);
    const uint64_t inputsHash = hashGatherInputs(paramsJson, loaded.scene, rsms, gbuffer);

    const GatherSet gather(embree, lights, gbuffer, gatherOptions);
    GatherRun runSpec;
    if (slice >= 0) runSpec.tiles = sliceTiles(gather.tileCount(), slice, sliceCount);
    if (!o.checkpoint.empty()) {
      checkpoint = std::make_unique<Checkpoint>(o.checkpoint, inputsHash, gather);
      runSpec.completed = &checkpoint->completed();
      runSpec.onTileDone = [&](const TileResult& t) { checkpoint->append(t); };
      if (!o.quiet && (!checkpoint->completed().empty() || checkpoint->droppedBytes() > 0))
        std::fprintf(stderr, "reference: resuming from %s (%zu tiles done%s)\n", o.checkpoint.c_str(),
                     checkpoint->completed().size(), droppedText(*checkpoint).c_str());
    }
    if (!o.quiet && frameIndex == 0) {
      const uint64_t pairs = runPairs(gather, slice, sliceCount);
      std::fprintf(stderr,
                   "reference: %zu pixel lights x %llu pixels%s = %.3g pairs before culling; the estimated time "
                   "follows after a thirty-second of them\n",
                   gather.vplCount(),
                   static_cast<unsigned long long>(gather.vplCount() ? pairs / gather.vplCount() : 0),
                   o.pixelSamples > 1 ? (" x " + std::to_string(o.pixelSamples) + " frames").c_str() : "",
                   double(pairs) * o.pixelSamples);
    }
    ProgressLine progress(o.quiet);
    progress.setFrame(frameIndex++, o.pixelSamples);
    runSpec.onProgress = [&](const GatherProgress& p) {
      progress.update(p);
      if (g_hooks && g_hooks->onProgress && g_hooks->onProgress(p)) g_interrupted.store(true);
    };
    runSpec.cancel = &g_interrupted;
    struct sigaction action {
    }, oldInt{}, oldTerm{};
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &oldInt);
    sigaction(SIGTERM, &action, &oldTerm);
    result = gatherReference(gather, runSpec);
    sigaction(SIGINT, &oldInt, nullptr);
    sigaction(SIGTERM, &oldTerm, nullptr);
    progress.finish();
    if (!result.complete) {
      size_t done = 0;
      for (uint8_t d : result.tileDone) done += d;
      throw Interrupted("reference: interrupted with " + std::to_string(done) + " of " +
                        std::to_string(result.tileDone.size()) + " tiles done" +
                        (checkpoint ? "; they are saved in " + o.checkpoint + ": rerun the same command to resume"
                                    : " (nothing saved: use --checkpoint FILE to make a render resumable)"));
    }

    ReferenceHeader header;
    header.paramsJson = paramsJson;
    header.scenePath = loaded.scenePath;
    header.inputsHash = inputsHash;
    header.slice = slice;
    header.sliceCount = sliceCount;
    header.tileSize = gatherOptions.tileSize;
    ReferenceLightLayers layers;
    if (o.perLightLayers && lights.size() > 1) {
      layers.lightIndex = usedLightIndices(loaded.lightCandidates);
      layers.eDir = eDirPerLight;
    }
    std::vector<std::vector<glm::vec3>> eDirTracedPerLight;
    for (const LightRsms& l : lights)
      eDirTracedPerLight.push_back(tracedDirectIrradiance(embree, gbuffer, l.light, epsilon));
    return makeReferenceImage(result, gbuffer, rsms.size() == 1 ? rsms[0] : nullptr, sumLayers(eDirPerLight), header,
                              layers.lightIndex.empty() ? nullptr : &layers, sumLayers(eDirTracedPerLight));
  };
  const Image image = o.pixelSamples > 1 ? averageFrames(o.pixelSamples, renderFrame) : renderFrame(glm::vec2(0.0f));
  requireFinite(image);
  writeExr(o.output, o.windowRmax > 0.0f ? windowImage(image) : image);
  if (!o.quiet)
    std::fprintf(stderr,
                 "reference: %s: %zu VPLs x %dx%d pixels, %llu rays (%llu culled pairs) in %.2f s (%.2f CPU s), %.1f "
                 "Mrays/s, %d threads\n",
                 o.output.c_str(), result.vplCount, loaded.camera.width, loaded.camera.height,
                 static_cast<unsigned long long>(result.counters.raysCast),
                 static_cast<unsigned long long>(result.counters.culled), result.seconds, result.cpuSeconds,
                 result.seconds > 0 ? result.renderedCounters.raysCast / result.seconds * 1e-6 : 0.0, result.threads);
  if (!o.quiet && o.tolerance > 0.0f)
    std::fprintf(stderr,
                 "reference: certified within %g of each pixel's value (E_ind_bound): %llu pixel-light terms summed "
                 "exactly of %llu pairs, %llu clusters bounded\n",
                 double(o.tolerance), static_cast<unsigned long long>(result.renderedCounters.termsEvaluated),
                 static_cast<unsigned long long>(result.renderedCounters.pairs),
                 static_cast<unsigned long long>(result.renderedCounters.clustersBounded));
}

void registerReference(CLI::App& app, int& exitCode) {
  auto o = std::make_shared<ReferenceOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reference",
      "Ground truth: every G-buffer pixel gathers every RSM pixel light with Embree visibility (docs/reference.md)");
  addSceneOptions(*cmd, o->scene);
  addRasterOptions(*cmd, o->raster);
  cmd->add_option("-o,--output", o->output, "Output EXR (with --points: JSON file instead of stdout)");
  const std::string g = "Reference";
  addKernelOptions(*cmd, o->kernel, g);
  cmd->add_option("--visibility", o->visibility,
                  "on: Embree occlusion rays (default); off: V = 1, the original RSM's assumption")
      ->check(CLI::IsMember({"on", "off"}))
      ->group(g);
  cmd->add_option(
         "--ray-epsilon", o->rayEpsilon,
         "Offset of both ray ends along their normals, scene units (default: 1e-4 x the scene's bounding-box diagonal)")
      ->check(kFiniteNonNegative)
      ->group(g);
  cmd->add_option("--near-field", o->nearField,
                  "Physical kernel: pixel lights closer than K texel sizes are the patches their texels cover, "
                  "with exact polygon irradiance (default 4; 0 = point lights everywhere)")
      ->check(CLI::Range(0.0, 1000.0))
      ->group(g);
  cmd->add_option(
         "--near-field-precision", o->nearFieldPrecision,
         "double: the near field's polygon term in double precision (default); float: in float with a "
         "polynomial atan, faster and within 3.1e-4 of each term (docs/reference.md), but not the default's bits")
      ->check(CLI::IsMember({"double", "float"}))
      ->group(g);
  cmd->add_option("--tile-size", o->tileSize,
                  "Tile edge in pixels: the unit of scheduling, checkpoints and --tile slices")
      ->check(CLI::Range(1, 4096))
      ->group(g);
  cmd->add_option("--checkpoint", o->checkpoint,
                  "Save finished tiles to FILE as they complete; rerunning the same command resumes from it")
      ->group(g);
  cmd->add_option("--tile", o->tile,
                  "Render only slice i of N (i/N) into a partial EXR; join the parts with `rsmref merge`")
      ->group(g);
  cmd->add_option("--points", o->points,
                  "Evaluate the sum at (position, normal) pairs from a JSON or CSV file and print JSON (no image)")
      ->group(g);
  cmd->add_flag("--per-light-layers", o->perLightLayers,
                "Several lights: also write each light's channels as light<i>.E_ind etc. (i as --light numbers "
                "lights); the summed channels are written either way")
      ->group(g);
  cmd->add_option("--window-of", o->windowOf,
                  "Gather only the pixel lights within the r_max of this `rsmref estimate` output (its header's rmax) "
                  "around each shading point's RSM projection, as the estimator does; writes E_ind_window and "
                  "E_ind_window_novis (and mask) for `rsmref compare --window`'s error split")
      ->group(g);
  cmd->add_option("--window-rmax", o->windowRmax,
                  "The same window with r_max given (a fraction of the RSM width, as estimate's --rmax)")
      ->check(CLI::PositiveNumber)
      ->group(g);
  cmd->add_option("--pixel-samples", o->pixelSamples,
                  "Average N = s*s stratified, jittered sub-pixel samples per pixel (1, 4, 9, ...; default 1: the "
                  "pixel centre), so that pixels are area averages as a path tracer's are; costs N frames")
      ->check(CLI::Range(1, 1024))
      ->group(g);
  cmd->add_option("--tolerance", o->tolerance,
                  "Certified fast mode: a light tree per RSM, refined per pixel until its proven error bound is at "
                  "most EPS x the pixel's value; writes that bound as E_ind_bound (0: the exact sum with a bound of "
                  "0; default: the exact sum alone). EPS is 0 or in [1e-4, 0.5]")
      ->check(CLI::Range(0.0, double(kMaxTolerance)))
      ->group(g);
  cmd->add_flag("-q,--quiet", o->quiet, "No progress line or summary on stderr")->group(g);
  cmd->add_flag("--dry-run", o->dryRun,
                "Check the inputs and print, as one JSON line, the pixel lights, tiles and (pixel, light) pairs the "
                "render (or its --tile slice) would gather, and the files it reads; renders nothing")
      ->group(g);
  cmd->callback([o, &exitCode]() {
    resolveWindow(*o);
    run(*o);
    exitCode = 0;
  });
}

CommandRegistrar reg(30, &registerReference);

}  // namespace

void setReferenceHooks(const ReferenceHooks* hooks) { g_hooks = hooks; }
}  // namespace rsmref::cli
