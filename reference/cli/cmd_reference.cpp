// rsmref reference [SCENE] -o FILE.exr: the ground truth (thesis 5.2): every G-buffer pixel gathers every RSM
// pixel light, with Embree visibility (reference/gather/gather.h). Also --points FILE, the same sum at given
// (position, normal) pairs, printed as JSON (an irradiance meter). docs/reference.md describes it all. The order
// of the stages is runReference's (reference/gather/run_reference.h); this file parses, checks, calls and writes.
#include <signal.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/json_text.h"
#include "common/core/image.h"
#include "common/raster/light_power.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/raster_options.h"
#include "reference/cli/reference_command.h"
#include "reference/gather/checkpoint.h"
#include "reference/gather/gather.h"
#include "reference/gather/progress.h"
#include "reference/gather/points_json.h"
#include "reference/gather/reference_image.h"
#include "reference/gather/run_reference.h"

namespace rsmref::cli {
namespace {

// Set by SIGINT/SIGTERM during a render: the tiles in flight finish (and reach the checkpoint), then it stops.
std::atomic<bool> g_interrupted{false};
extern "C" void onInterrupt(int) { g_interrupted.store(true); }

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
  g.exactWhenCheaper = !o.cutEveryTile;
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

// The parsed options as the library's parameters (run_reference.h); the scene's light indices name the layers.
ReferenceParams referenceParamsFrom(const ReferenceOptions& o, const LoadedScene& loaded, int slice, int sliceCount) {
  ReferenceParams p;
  p.raster = o.raster;
  p.gather = gatherOptionsFrom(o);
  p.pixelSamples = o.pixelSamples;
  p.slice = slice;
  p.sliceCount = sliceCount;
  p.checkpoint = o.checkpoint;
  p.perLightLayers = o.perLightLayers;
  p.lightIndices = usedLightIndices(loaded.lightCandidates);
  p.windowOf = o.windowOf;
  p.scenePath = loaded.scenePath;
  return p;
}

// runReference with the command's reports (the resume and cost lines, the progress line, the in-process caller's
// progress hook) and Ctrl-C / SIGTERM, which stop it with the finished tiles in the checkpoint.
ReferenceResult renderReference(const ReferenceOptions& o, const LoadedScene& loaded, const ReferenceParams& params,
                                const ReferenceHooks* caller) {
  std::optional<ProgressLine> progress;
  ReferenceHooks hooks;
  hooks.cancel = &g_interrupted;
  hooks.frameStarted = [&](const ReferenceFrame& f) {
    if (!o.quiet && f.checkpoint && (!f.checkpoint->completed().empty() || f.checkpoint->droppedBytes() > 0))
      std::fprintf(stderr, "reference: resuming from %s (%zu tiles done%s)\n", o.checkpoint.c_str(),
                   f.checkpoint->completed().size(), droppedText(*f.checkpoint).c_str());
    if (!o.quiet && f.index == 0) {
      const size_t vpls = f.gather->vplCount();
      std::fprintf(stderr,
                   "reference: %zu pixel lights x %llu pixels%s = %.3g pairs before culling; the estimated time "
                   "follows after a thirty-second of them\n",
                   vpls, static_cast<unsigned long long>(vpls ? f.pairs / vpls : 0),
                   f.count > 1 ? (" x " + std::to_string(f.count) + " frames").c_str() : "", double(f.pairs) * f.count);
    }
    progress.emplace(o.quiet);
    progress->setFrame(f.index, f.count);
  };
  hooks.progress = [&](const GatherProgress& p) {
    progress->update(p);
    return caller && caller->progress && caller->progress(p);
  };
  hooks.frameEnded = [&] { progress->finish(); };
  struct sigaction action {
  }, oldInt{}, oldTerm{};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, &oldInt);
  sigaction(SIGTERM, &action, &oldTerm);
  struct RestoreSignals {
    struct sigaction *oldInt, *oldTerm;
    ~RestoreSignals() {
      sigaction(SIGINT, oldInt, nullptr);
      sigaction(SIGTERM, oldTerm, nullptr);
    }
  } restore{&oldInt, &oldTerm};
  try {
    return runReference(loaded.scene, loaded.camera, loaded.lights, params, hooks);
  } catch (const ReferenceInterrupted& e) {
    if (e.tilesTotal == 0) throw Interrupted("reference: interrupted before any tile was rendered (nothing saved)");
    throw Interrupted("reference: interrupted with " + std::to_string(e.tilesDone) + " of " +
                      std::to_string(e.tilesTotal) + " tiles done" +
                      (e.checkpoint.empty()
                           ? " (nothing saved: use --checkpoint FILE to make a render resumable)"
                           : "; they are saved in " + e.checkpoint + ": rerun the same command to resume"));
  }
}

// What every mode does before its stages: the flags checked, the scene loaded and checked, the points read.
struct Prepared {
  LoadedScene loaded;
  ReferenceParams params;
  std::vector<glm::vec3> p, n;  // --points
};

Prepared prepare(const ReferenceOptions& o) {
  g_interrupted.store(false);  // in process (the Python module) an earlier run's interrupt must not stop this one
  if (o.dryRun && !o.points.empty()) throw Error("reference: --dry-run estimates an image render, not --points");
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
  if (o.cutEveryTile && !(o.tolerance > 0.0f))
    std::fprintf(stderr,
                 "reference: warning: --cut-every-tile does nothing without the certified mode (--tolerance EPS > "
                 "0): the exact sum is rendered\n");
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
  ReferenceParams params = referenceParamsFrom(o, loaded, slice, sliceCount);
  return {std::move(loaded), std::move(params), std::move(p), std::move(n)};
}

// The image: prepared, rendered, written where -o is given, summed up on stderr (unless -q).
ReferenceResult renderImage(const ReferenceOptions& o, const ReferenceHooks* caller) {
  if (!o.points.empty() || o.dryRun) throw Error("reference: --points and --dry-run give no image");
  const Prepared s = prepare(o);
  const LoadedScene& loaded = s.loaded;
  ReferenceResult result = renderReference(o, loaded, s.params, caller);
  if (!o.output.empty()) writeExr(o.output, result.image);
  if (o.quiet) return result;
  const GatherResult& g = result.gather;
  std::fprintf(stderr,
               "reference: %s: %zu VPLs x %dx%d pixels, %llu rays (%llu culled pairs) in %.2f s (%.2f CPU s), %.1f "
               "Mrays/s, %d threads\n",
               o.output.c_str(), g.vplCount, loaded.camera.width, loaded.camera.height,
               static_cast<unsigned long long>(g.counters.raysCast), static_cast<unsigned long long>(g.counters.culled),
               g.seconds, g.cpuSeconds, g.seconds > 0 ? g.renderedCounters.raysCast / g.seconds * 1e-6 : 0.0,
               g.threads);
  if (o.tolerance > 0.0f)
    std::fprintf(stderr,
                 "reference: certified within %g of each pixel's value (E_ind_bound): %llu pixel-light terms summed "
                 "exactly of %llu pairs, %llu clusters bounded; %llu of %zu tiles summed exactly (their cut would "
                 "have cost more)\n",
                 double(o.tolerance), static_cast<unsigned long long>(g.renderedCounters.termsEvaluated),
                 static_cast<unsigned long long>(g.renderedCounters.pairs),
                 static_cast<unsigned long long>(g.renderedCounters.clustersBounded),
                 static_cast<unsigned long long>(g.renderedCounters.tilesSummedExactly), g.tileDone.size());
  return result;
}

// --points or --dry-run (no image), else the image.
void run(const ReferenceOptions& o) {
  if (o.points.empty() && !o.dryRun) {
    if (o.output.empty()) throw Error("reference: -o FILE.exr is required (or --points FILE)");
    renderImage(o, nullptr);
    return;
  }
  const Prepared s = prepare(o);
  const LoadedScene& loaded = s.loaded;
  if (!o.points.empty()) {
    const std::string text = runReferencePoints(loaded.scene, loaded.camera, loaded.lights, s.params, s.p, s.n);
    if (o.output.empty())
      std::cout << text;
    else
      writeTextFileAtomic(o.output, text);
    return;
  }
  if (o.dryRun) {
    nlohmann::json plan = planReference(loaded.scene, loaded.camera, loaded.lights, s.params);
    plan["inputs"] = sceneInputs(loaded, o.scene);
    std::cout << plan.dump() + "\n";
  }
}

}  // namespace

ReferenceResult renderReferenceImage(ReferenceOptions& o, const ReferenceHooks* caller) {
  resolveWindow(o);
  return renderImage(o, caller);
}

CLI::App* addReferenceCommand(CLI::App& app, ReferenceOptions& options) {
  ReferenceOptions* o = &options;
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
         "polynomial atan, faster and within 3.6e-4 of each term (docs/reference.md), but not the default's bits")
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
  cmd->add_flag("--cut-every-tile", o->cutEveryTile,
                "Certified mode: cut every tile, also those whose cut would cost more than their exact sum (the "
                "default sums those exactly, with a bound of 0); for studying the cut, slower")
      ->group(g);
  cmd->add_flag("-q,--quiet", o->quiet, "No progress line or summary on stderr")->group(g);
  cmd->add_flag("--dry-run", o->dryRun,
                "Check the inputs and print, as one JSON line, the pixel lights, tiles and (pixel, light) pairs the "
                "render (or its --tile slice) would gather, and the files it reads; renders nothing")
      ->group(g);
  return cmd;
}

namespace {

void registerReference(CLI::App& app, int& exitCode) {
  auto o = std::make_shared<ReferenceOptions>();
  addReferenceCommand(app, *o)->callback([o, &exitCode]() {
    resolveWindow(*o);
    run(*o);
    exitCode = 0;
  });
}

CommandRegistrar reg(30, &registerReference);

}  // namespace
}  // namespace rsmref::cli
