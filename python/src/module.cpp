// The extension behind `import rsmref` (python/rsmref/__init__.py is its interface; docs/python.md). It holds
// no pipeline of its own: estimate calls runPipeline and reference runReference (each the function its command
// calls, reference through the command's own parser and checks), the other calls run the rsmref commands in
// process (the registry the executable's main uses, so every flag, check, message, output writer and bit is the
// CLI's); scenes load with the CLI's loadScene, and images pass between numpy and the library's Image without
// copying where the layout allows.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstring>
#include <map>
#include <exception>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/contract/pipeline.h"
#include "common/contract/stages.h"
#include "common/core/channels.h"
#include "common/core/json_text.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/version.h"
#include "common/scene/scene_json.h"
#include "reference/cli/commands.h"
#include "reference/cli/estimate_command.h"
#include "common/cli/options.h"
#include "common/cli/param_options.h"
#include "reference/cli/reference_command.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace rsmref::python {
namespace {

// JSON to Python through its text (the json module): the values are small tables, never pixels.
nb::object toPython(const nlohmann::json& j) { return nb::module_::import_("json").attr("loads")(j.dump()); }

// How a command ended: the exit status, the kind of failure ("" none, "usage", "input", "error", "interrupted",
// "memory", "internal") and the CLI's one line ("rsmref: ...").
using Outcome = std::tuple<int, std::string, std::string>;

std::string failureKind(std::exception_ptr error) {
  try {
    std::rethrow_exception(error);
  } catch (const CLI::ParseError&) {
    return "usage";
  } catch (const Interrupted&) {
    return "interrupted";
  } catch (const InputError&) {
    return "input";
  } catch (const Error&) {
    return "error";
  } catch (const std::bad_alloc&) {
    return "memory";
  } catch (...) {
    return "internal";
  }
}

// args as after `rsmref` on a command line. Runs without the GIL: no Python object is touched here.
Outcome runArgs(const std::vector<std::string>& args) {
  CLI::App app{"rsmref"};
  app.require_subcommand(1);
  int exitCode = 0;
  cli::addCommands(app, exitCode);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes a vector last argument first
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return {0, "", ""};  // --help: nothing to run
    const cli::Failure f = cli::describeFailure(std::current_exception(), exitCode, &app);
    return {f.status, "usage", f.message};
  } catch (const std::exception&) {
    const cli::Failure f = cli::describeFailure(std::current_exception(), exitCode, &app);
    return {f.status, failureKind(std::current_exception()), f.message};
  }
  return {exitCode, "", ""};
}

// Runs a command with the GIL released.
Outcome runCommand(const std::vector<std::string>& args) {
  nb::gil_scoped_release released;
  return runArgs(args);
}

using FloatArray = nb::ndarray<nb::numpy, float, nb::ndim<3>>;

// The image's pixels as an (height, width, channels) float32 array that owns the Image: no copy.
FloatArray pixelsOf(Image&& image) {
  auto* owned = new Image(std::move(image));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<Image*>(p); });
  return FloatArray(owned->pixels.data(), {size_t(owned->height), size_t(owned->width), size_t(owned->channels.size())},
                    owner);
}

nb::dict headerOf(const Image& image) {
  nb::dict strings;
  for (const auto& [k, v] : image.strings) strings[k.c_str()] = v;
  return strings;
}

// (pixels, channel names, header strings) of an image file (any format compare reads; EXR channels as stored).
nb::tuple readImageFile(const std::string& path) {
  Image image;
  {
    nb::gil_scoped_release released;
    image = readAnyImage(path);
  }
  std::vector<std::string> channels = image.channels;
  nb::dict header = headerOf(image);
  return nb::make_tuple(pixelsOf(std::move(image)), channels, header);
}

// Writes an (h, w, c) float32 array as a float EXR through the library's atomic writer.
void writeImageFile(const std::string& path, nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu> a,
                    const std::vector<std::string>& channels, const std::map<std::string, std::string>& strings) {
  if (a.shape(2) != channels.size())
    throw Error(path + ": " + std::to_string(a.shape(2)) + " channels in the array, " +
                std::to_string(channels.size()) + " names");
  Image image(int(a.shape(1)), int(a.shape(0)), channels);
  std::memcpy(image.pixels.data(), a.data(), image.pixels.size() * sizeof(float));
  image.strings = strings;
  nb::gil_scoped_release released;
  writeExr(path, image);
}

// The scene options (SCENE, --setup, --eye, ...) parsed and the scene loaded as every command does.
cli::LoadedScene loadSceneFrom(const std::vector<std::string>& args) {
  CLI::App app{"scene"};
  cli::SceneOptions o;
  cli::addSceneOptions(app, o);
  cli::hardenOptions(app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);
  return cli::loadScene(o);
}

// The scene, camera and lights as the CLI resolves them from these scene options (args as for any command: SCENE,
// --setup, --eye, --light, ...): {scenePath, triangles, camera, cameraSource, lights: [{index, used, source,
// whyNot, light}]}. Errors are the CLI's.
nb::object loadSceneInfo(const std::vector<std::string>& args) {
  nlohmann::json info;
  Outcome failure;
  {
    nb::gil_scoped_release released;
    try {
      const cli::LoadedScene loaded = loadSceneFrom(args);
      info["scenePath"] = loaded.scenePath;
      info["triangles"] = loaded.scene.triangleCount();
      info["camera"] = cameraToJson(loaded.camera);
      info["cameraSource"] = loaded.cameraSource;
      nlohmann::json lights = nlohmann::json::array();
      for (size_t i = 0; i < loaded.lightCandidates.size(); ++i) {
        const LightCandidate& c = loaded.lightCandidates[i];
        lights.push_back({{"index", i},
                          {"used", c.used},
                          {"source", c.source},
                          {"whyNot", c.whyNot},
                          {"light", lightToJson(c.light)}});
      }
      info["lights"] = lights;
    } catch (const std::exception&) {
      const cli::Failure f = cli::describeFailure(std::current_exception(), 0, nullptr);
      failure = {f.status, failureKind(std::current_exception()), f.message};
    }
  }
  if (!std::get<1>(failure).empty()) return nb::cast(failure);
  return toPython(info);
}

nb::tuple imageTuple(const std::string& name, Image&& image) {
  std::vector<std::string> channels = image.channels;
  nb::dict header = headerOf(image);
  return nb::make_tuple(name, pixelsOf(std::move(image)), channels, header);
}

// `rsmref reference ARGS...` (args as after `rsmref`: "reference", SCENE, flags) parsed by the command's own parser
// and checked by its own checks (cli::renderReferenceImage: the same messages), rendered by runReference
// (reference/gather/run_reference.h) with the GIL released, and returned as [("reference", pixels, channels,
// header)] without a file (written to -o only where given). progress (or None) is called with a dict after every
// finished tile; when it raises, or a signal handler of Python's does (PyErr_CheckSignals), the render stops as on
// Ctrl-C (the tiles in flight finish and reach the checkpoint) and that exception is raised here. During the render
// the command's own SIGINT handler stands in for Python's, so Ctrl-C stops it the same way and the call ends with
// kind "interrupted". A failure: (status, kind, message) as run_command's.
nb::object runReferenceOn(const std::vector<std::string>& args, nb::object progress) {
  std::optional<nb::python_error> raised;
  ReferenceHooks hooks;
  hooks.progress = [&](const GatherProgress& p) -> bool {
    nb::gil_scoped_acquire gil;
    if (raised) return true;
    try {
      if (!progress.is_none()) {
        nb::dict d;
        d["tiles_done"] = p.tilesDone;
        d["tiles_total"] = p.tilesTotal;
        d["pairs_done"] = p.pairsDone;
        d["pairs_total"] = p.pairsTotal;
        d["rays_cast"] = p.raysCast;
        d["seconds"] = p.seconds;
        progress(d);
      }
      if (PyErr_CheckSignals() != 0) throw nb::python_error();
    } catch (nb::python_error& e) {
      raised.emplace(std::move(e));
      return true;
    }
    return false;
  };
  Image image;
  Outcome failure;
  {
    nb::gil_scoped_release released;
    CLI::App app{"rsmref"};
    app.require_subcommand(1);
    cli::ReferenceOptions o;
    cli::addReferenceCommand(app, o);
    cli::hardenOptions(app);
    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes a vector last argument first
    try {
      app.parse(reversed);
      image = cli::renderReferenceImage(o, &hooks).image;
    } catch (const CLI::ParseError&) {
      const cli::Failure f = cli::describeFailure(std::current_exception(), 0, &app);
      failure = {f.status, "usage", f.message};
    } catch (const std::exception&) {
      const cli::Failure f = cli::describeFailure(std::current_exception(), 0, &app);
      failure = {f.status, failureKind(std::current_exception()), f.message};
    }
  }
  if (raised) {
    raised->restore();
    raised.reset();
    throw nb::python_error();
  }
  if (!std::get<1>(failure).empty()) return nb::cast(failure);
  nb::list out;
  out.append(imageTuple("reference", std::move(image)));
  return out;
}

// The pipeline (common/contract/pipeline.h: runPipeline, the one `rsmref estimate` runs) on a scene loaded from
// scene options, with the schema's parameters as JSON (goldenParamsFromJson: every parameter by name, the
// schema's defaults for the rest, the schema's range checks). Returns [(name, pixels, channels, header)]:
// "estimate" (cli::estimateImage: the image `rsmref estimate` writes, its header and, with perLightLayers, each
// light's layers), and with stages the
// contract's five stage images (one light: rsm, gbuffer, indirect_raw, indirect, final). progress(stage, seconds) after
// each stage. The GIL is released while it runs and taken before each stage to poll Python's signal handlers
// (PyErr_CheckSignals), so Ctrl-C stops it between stages with KeyboardInterrupt. A failure: (status, kind, message) as
// run_command's.
nb::object runPipelineOn(const std::vector<std::string>& sceneArgs, const std::string& paramsJson, bool stages,
                         bool perLightLayers, nb::object progress) {
  std::optional<nb::python_error> raised;
  PipelineHooks hooks;
  hooks.progress = [&](const std::string& stage, double seconds) {
    if (progress.is_none()) return;
    nb::gil_scoped_acquire gil;
    if (raised) return;
    try {
      progress(stage, seconds);
    } catch (nb::python_error& e) {
      raised.emplace(std::move(e));
    }
  };
  hooks.cancelled = [&]() {
    nb::gil_scoped_acquire gil;
    if (!raised && PyErr_CheckSignals() != 0) raised.emplace();
    return raised.has_value();
  };
  std::vector<std::pair<std::string, Image>> images;
  Outcome failure;
  {
    nb::gil_scoped_release released;
    try {
      const cli::LoadedScene loaded = loadSceneFrom(sceneArgs);
      const GoldenParams params = goldenParamsFromJson(nlohmann::json::parse(paramsJson), "rsmref.estimate");
      cli::requireEstimateRuns(loaded, params, perLightLayers);
      const PipelineStages s = runPipeline(loaded.scene, loaded.camera, loaded.lights, params, hooks);
      images.emplace_back("estimate", cli::estimateImage(loaded, params, s, perLightLayers));
      if (stages) {
        GoldenStages g = goldenStagesOf(s, params);
        for (const ContractStage& c : contractStages()) images.emplace_back(c.name, std::move(g.stage(c.id)));
      }
    } catch (const PipelineCancelled&) {
      failure = {1, "cancelled", ""};
    } catch (const std::exception&) {
      const cli::Failure f = cli::describeFailure(std::current_exception(), 0, nullptr);
      failure = {f.status, failureKind(std::current_exception()), f.message};
    }
  }
  if (raised) {
    raised->restore();  // the callback's exception, or the KeyboardInterrupt PyErr_CheckSignals raised
    raised.reset();
    throw nb::python_error();
  }
  if (!std::get<1>(failure).empty()) return nb::cast(failure);
  nb::list out;
  for (auto& [name, image] : images) out.append(imageTuple(name, std::move(image)));
  return out;
}

// The parameter schema (common/contract/params.h) as a list of dicts, for the Python side's keyword arguments.
nb::object schema() {
  nlohmann::json list = nlohmann::json::array();
  for (const ParamSpec& s : pipelineParams()) {
    static const char* kTypes[] = {"integer", "real", "boolean", "choice", "seed"};
    auto bound = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
    list.push_back({{"name", s.name},
                    {"flag", s.flag},
                    {"type", kTypes[int(s.type)]},
                    {"lo", bound(s.lo)},
                    {"hi", bound(s.hi)},
                    {"loOpen", s.loOpen},
                    {"odd", s.odd},
                    {"choices", s.choices},
                    {"default", s.defaultValue},
                    {"doc", s.doc},
                    {"range", s.rangeText()}});
  }
  return toPython(list);
}

// The command-line words of one parameter value (cli::paramArguments); a (status, kind, message) tuple when the
// schema refuses it.
nb::object paramArguments(const std::string& name, const std::string& valueJson) {
  try {
    return nb::cast(cli::paramArguments(name, nlohmann::json::parse(valueJson)));
  } catch (const Error& e) {
    return nb::cast(Outcome{1, "usage", std::string("rsmref: ") + e.what()});
  }
}

// Which parameters buffers and reference take (the groups their commands register).
nb::dict paramGroups() {
  nb::dict d;
  d["raster"] = cli::kRasterParams;
  d["kernel"] = cli::kKernelParams;
  return d;
}

// "" when value (JSON text) is a valid value of the parameter, else the schema's "must be ..." line.
std::string paramProblem(const std::string& name, const std::string& valueJson) {
  const ParamSpec* spec = findParam(name);
  if (!spec) return "is no pipeline parameter";
  return spec->problem(nlohmann::json::parse(valueJson));
}

}  // namespace
}  // namespace rsmref::python

NB_MODULE(_rsmref, m) {
  using namespace rsmref::python;
  m.doc() = "rsmref's extension: commands in process, scenes, images (use the rsmref package)";
  m.def("run_command", &runCommand, "args"_a,
        "Runs `rsmref ARGS...` in process with the GIL released: (status, kind, message)");
  m.def("run_reference", &runReferenceOn, "args"_a, "progress"_a = nb::none(),
        "`rsmref reference ARGS...` in process through runReference: [(name, pixels, channels, header)]");
  m.def("read_image", &readImageFile, "path"_a, "(pixels (h, w, c) float32, channel names, header strings)");
  m.def("write_exr", &writeImageFile, "path"_a, "pixels"_a, "channels"_a, "strings"_a,
        "Writes a float EXR atomically (temp + rename)");
  m.def("load_scene_info", &loadSceneInfo, "args"_a,
        "The scene as the CLI resolves it from scene options; a (status, kind, message) tuple on failure");
  m.def("run_pipeline", &runPipelineOn, "scene_args"_a, "params_json"_a, "stages"_a = false,
        "per_light_layers"_a = false, "progress"_a = nb::none(),
        "runPipeline on a scene with the schema's parameters: [(name, pixels, channels, header)]");
  m.def("schema", &schema, "The pipeline parameter schema (common/contract/params.h)");
  m.def("param_problem", &paramProblem, "name"_a, "value_json"_a);
  m.def("param_arguments", &paramArguments, "name"_a, "value_json"_a,
        "The command-line words that set a parameter to a value, or a failure tuple");
  m.def("param_groups", &paramGroups);
  m.def("version", &rsmref::versionString);
}
