// rsmref-gl: the thesis's pipeline in OpenGL 4.3 / GLSL (ports/gl/README.md). Renders a scene with the same
// scene, setup and parameter flags as `rsmref golden`, dumps every stage in the port contract's layout
// (docs/port-contract.md §15–16) for `rsmref validate`, and reports per-pass GPU times as thesis Table 5.3.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/resources.h"
#include "common/core/image.h"
#include "common/core/version.h"
#include "common/contract/fault_suggest.h"
#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "ports/gl/egl_context.h"
#include "ports/gl/faults.h"
#include "ports/gl/gl_pipeline.h"
#include "common/cli/options.h"
#include "common/cli/param_options.h"

namespace {

using namespace rsmref;
namespace fs = std::filesystem;

// The bug a planted fault makes, as the contract's catalogue (docs/port-contract.md §20) words it.
const char* faultWhat(const gl::PortFault& f) {
  const CatalogedFault* c = findCatalogedFault(f.name);
  return c ? c->what : "(not in the contract's fault catalogue)";
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// The files --dump writes: manifest.json and the five stage files.
std::vector<std::string> dumpFiles(const std::string& dumpDir) {
  std::vector<std::string> files = {(fs::path(dumpDir) / kGoldenManifestName).string()};
  for (const ContractStage& s : contractStages()) files.push_back((fs::path(dumpDir) / s.file()).string());
  return files;
}

int run(int argc, char** argv) {
  CLI::App app{
      "rsmref-gl: the thesis's RSM pipeline with the micro linear buffer in OpenGL 4.3/GLSL, headless\n"
      "(EGL). Dumps every stage for `rsmref validate` and times the passes (thesis Table 5.3)."};
  app.set_version_flag("--version", versionString());
  cli::SceneOptions sceneOptions;
  cli::addSceneOptions(app, sceneOptions);
  GoldenParams p;  // the schema's parameters the port implements, bound to rsmref golden's flags
  p.estimate.method = EstimateMethod::Mlb;
  p.estimate.variant = MlbVariant::Branchless;
  p.rsmSize = 512;  // as rsmref estimate's (a frame's RSM, not a golden set's)
  cli::addParamOptions(app, p, cli::kRasterParams, "Rasterization");
  cli::addParamOptions(app, p, cli::kKernelParams, "Kernel");
  const std::string g = "Estimator (rsmref estimate's flags; --method mlb, Algorithms 5 + 6)";
  cli::addParamOptions(app, p, cli::kSamplingParams, g);
  cli::addParamOptions(app, p, cli::kBlurParams, g);
  std::string dumpDir;
  int frames = 1;
  std::string timesJson;
  app.add_option("--dump", dumpDir, "Write the five stage files and manifest.json into this folder (created)");
  app.add_option("--frames", frames, "Frames to render; per-pass GPU times are the median over them")
      ->default_val(1)
      ->check(CLI::Range(1, 100000));
  app.add_option("--times-json", timesJson, "Write the per-pass times (every frame and the medians) as JSON");
  std::string faultName;
  bool listFaults = false;
  app.add_option("--fault", faultName,
                 "Test only: plant one catalogued port bug (--list-faults; docs/port-contract.md §20)")
      ->group("Testing");
  app.add_flag("--list-faults", listFaults, "Print the plantable faults (name, what) and exit")->group("Testing");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  if (listFaults) {
    for (const gl::PortFault& f : gl::portFaults()) std::printf("%-26s %s\n", f.name, faultWhat(f));
    return 0;
  }
  const gl::PortFault* fault = nullptr;
  if (!faultName.empty() && !(fault = gl::findPortFault(faultName)))
    throw Error("--fault " + faultName + ": no such fault (rsmref-gl --list-faults)");
  const std::string faultDefines = fault ? std::string("#define ") + fault->define + " 1" : "";
  const cli::LoadedScene ls = cli::loadScene(sceneOptions);
  cli::requireGoldenLights(ls, "rsmref-gl");  // the port is one light's pipeline
  checkGoldenParams(p);
  {
    // Host memory as `rsmref golden` (the read-back stages) plus the GL textures (RSM: 4 RGBA32F targets, depth,
    // the Δω table; G-buffer: 3 targets and depth; indirect: 2; post: 10 RGBA32F images), refused before any
    // allocation, like every rsmref command (docs/hardening.md).
    MemoryEstimate m = cli::pipelineMemory(ls, p.rsmSize, cli::kBytesPerCameraPixelGolden);
    const double rsmTexels = static_cast<double>(p.rsmSize) * p.rsmSize;
    const double pixels = static_cast<double>(ls.camera.width) * ls.camera.height;
    const double s = std::max(0.0f, p.estimate.indirectScale);
    m.add("GL RSM targets", rsmTexels, 4 * 16 + 4 + 4);
    m.add("GL G-buffer and post-processing images", pixels, 3 * 16 + 4 + 10 * 16);
    m.add("GL indirect buffer", std::ceil(ls.camera.width * s) * std::ceil(ls.camera.height * s), 2 * 16);
    m.require("rsmref-gl");
  }
  if (!dumpDir.empty()) refuseOverwritingInputs("rsmref-gl", dumpFiles(dumpDir), cli::sceneInputs(ls, sceneOptions));
  if (!timesJson.empty()) refuseOverwritingInputs("rsmref-gl", {timesJson}, cli::sceneInputs(ls, sceneOptions));
  // One file written twice would leave a dump that validate calls torn (issue 35: --times-json DUMP/rsm.exr).
  if (!timesJson.empty() && !dumpDir.empty())
    for (const std::string& f : dumpFiles(dumpDir))
      if (sameFile(timesJson, f))
        throw Error("rsmref-gl: --times-json '" + timesJson + "' is the dump's " + fs::path(f).filename().string() +
                    " (--dump " + dumpDir + "); give the times another file");

  gl::EglContext context;
  std::fprintf(stderr, "rsmref-gl: %s, OpenGL %s (EGL %s)\n", context.renderer().c_str(), context.version().c_str(),
               context.platform().c_str());
  if (fault) std::fprintf(stderr, "rsmref-gl: planted fault %s: %s\n", fault->name, faultWhat(*fault));
  gl::GlPipeline pipeline(ls.scene, ls.camera, ls.lights[0], p, faultDefines);
  std::vector<gl::PassTimes> times;
  for (int f = 0; f < frames; ++f) times.push_back(pipeline.renderFrame());

  if (!dumpDir.empty()) {
    const GoldenStages stages = pipeline.readStages();
    nlohmann::json manifest = writeGoldenSet(dumpDir, stages, p, ls.scenePath, ls.camera, ls.lights[0]);
    manifest["port"] = {{"name", "rsmref-gl"},
                        {"renderer", context.renderer()},
                        {"glVersion", context.version()},
                        {"eglPlatform", context.platform()},
                        {"fault", fault ? fault->name : ""}};
    writeTextFileAtomic((fs::path(dumpDir) / kGoldenManifestName).string(), manifest.dump(2) + "\n");
  }

  // Thesis Table 5.3's layout: render pass, render time, percentage.
  std::vector<double> rsm, gbuf, samp, post, total;
  for (const auto& t : times) {
    rsm.push_back(t.rsm);
    gbuf.push_back(t.gbuffer);
    samp.push_back(t.sampling);
    post.push_back(t.post);
    total.push_back(t.total());
  }
  const double mt = median(total);
  auto row = [&](const char* name, double ms) {
    std::printf("%-22s %9.3f ms %7.1f%%\n", name, ms, mt > 0.0 ? 100.0 * ms / mt : 0.0);
  };
  std::printf("%-22s %12s %8s   (median of %d frame%s, %s, RSM %d², G-buffer %dx%d, indirect scale %g)\n",
              "Render pass", "Render time", "Percent", frames, frames == 1 ? "" : "s", context.renderer().c_str(),
              p.rsmSize, ls.camera.width, ls.camera.height, p.estimate.indirectScale);
  row("RSM generation", median(rsm));
  row("G-buffer generation", median(gbuf));
  row("RSM sampling", median(samp));
  row("Post processing", median(post));
  row("Total", mt);
  if (!timesJson.empty()) {
    nlohmann::json j;
    j["renderer"] = context.renderer();
    j["glVersion"] = context.version();
    j["frames"] = frames;
    j["medianMs"] = {{"rsm", median(rsm)},
                     {"gbuffer", median(gbuf)},
                     {"sampling", median(samp)},
                     {"post", median(post)},
                     {"total", mt}};
    j["perFrameMs"] = {{"rsm", rsm}, {"gbuffer", gbuf}, {"sampling", samp}, {"post", post}};
    j["rsmSize"] = p.rsmSize;
    j["width"] = ls.camera.width;
    j["height"] = ls.camera.height;
    writeTextFileAtomic(timesJson, j.dump(2) + "\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const rsmref::Error& e) {
    // Messages that already name the command (the memory and overwrite checks) are printed as they are.
    const std::string what = e.what();
    std::fprintf(stderr, "%s%s\n", what.rfind("rsmref-gl:", 0) == 0 ? "" : "rsmref-gl: ", what.c_str());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "rsmref-gl: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rsmref-gl: internal error: %s\n", e.what());
  }
  return 1;
}
