#pragma once
// The scene, setup file, camera/light overrides and thread count every subcommand shares. Registered once here
// so that --help is the same everywhere.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/core/files.h"
#include "common/core/parallel.h"
#include "common/core/resources.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/scene.h"
#include "common/scene/setup.h"

namespace rsmref::cli {

struct SceneOptions {
  std::string scene;  // file or folder; empty = the bundled data/cornell-box
  std::string setup;  // setup file (docs/setup-file.md)
  // Overrides as typed (parsed and checked in loadScene so that a message can name the flag).
  std::string eye, target, up, yfov, resolution;
  std::string lightType, lightPosition, lightDirection, lightTarget, lightInner, lightOuter, lightIntensity, lightColor,
      lightOrthoExtent;
  std::vector<std::string> lightSelect;  // --light NAME|INDEX, repeatable
  int threads = 0;                       // 0 = all cores
  int64_t maxTriangles = LoadLimits{}.maxTriangles;
  int64_t maxTexturePixels = LoadLimits{}.maxTexturePixels;
  std::string maxMemory;  // --max-memory ("" = $RSMREF_MAX_MEMORY or the default, common/core/resources.h)
};

// Parse-time checks of option values (issue 17), one definition for every command. CLI11's own ranges let NaN and
// infinities through and print their bounds with 309 digits; these name the rule and the value.
extern const CLI::Validator kFiniteNumber;       // a finite number
extern const CLI::Validator kFiniteNonNegative;  // a finite number >= 0
extern const CLI::Validator kFinitePositive;     // a finite number > 0
// Applies the rules every option follows to app and all its subcommands: a value-taking option refuses an empty
// value (it would read as "not given"; --mask-channel and --estimate-args, where "" means none, excepted), and a
// floating-point option refuses NaN and infinities. Called once, after every command is registered.
void hardenOptions(CLI::App& app);

// Adds the positional SCENE and the scene/setup/camera/light/thread options to a subcommand.
void addSceneOptions(CLI::App& cmd, SceneOptions& o);

struct LoadedScene {
  Scene scene;
  Camera camera;
  std::vector<LightCandidate> lightCandidates;  // every light given, used or not (resolveLights)
  std::vector<Light> lights;                    // the used ones, in index order; never empty
  std::string scenePath;                        // the resolved .gltf/.glb
  std::string cameraSource;
  // Holds the --threads limit for as long as the command keeps the scene.
  std::shared_ptr<ThreadLimit> threadLimit;

  // The one light of a command that takes one (why: the reason, for the message); an Error naming the lights
  // and --light when there are several.
  const Light& onlyLight(const std::string& command, const std::string& why) const;
  // Where the used lights came from, "; " between lights (one light: its LightCandidate::source).
  std::string lightSource() const;
};

// An Error for the first used light whose type is not accepted, naming it, the reason (why: "the radial pattern
// has no cube version of") and --light: a light the command cannot use is never dropped in silence.
void requireLightTypes(const LoadedScene& loaded, const std::string& command, const std::vector<LightType>& accepted,
                       const std::string& why);

// golden and validate: the port contract's stages are one spot or directional light's (docs/port-contract.md,
// "Lights"); an Error otherwise.
void requireGoldenLights(const LoadedScene& loaded, const std::string& command);

// Resolves, loads and sets up the scene (flags > setup file > glTF > fitted camera). Throws Error/InputError.
LoadedScene loadScene(const SceneOptions& o);

// The files a loaded scene was read from (the glTF, its buffers and images) and the setup file: what no output
// of the command may be (refuseOverwritingInputs, common/core/files.h).
std::vector<std::string> sceneInputs(const LoadedScene& loaded, const SceneOptions& o);

// Adds --max-memory SIZE to a command that has no SceneOptions (compare, merge).
void addMemoryOption(CLI::App& cmd, std::string& value);

// Peak memory per item of a command that renders a scene, measured with /usr/bin/time -f %M on data/cornell-box
// (docs/hardening.md, "Resource limits") plus about 25 %: the RSM with its visibility buffer, EXR image and VPL
// arrays; a camera pixel with the G-buffer, direct light, gather sums and output image (buffers, reference), the
// estimator's full-resolution post-processing (estimate), or all five golden stages (golden, validate).
inline constexpr double kBytesPerRsmTexel = 200;
inline constexpr double kBytesPerCameraPixelBuffers = 240;
inline constexpr double kBytesPerCameraPixelEstimate = 280;
inline constexpr double kBytesPerCameraPixelGolden = 420;
inline constexpr double kBytesPerIndirectPixel = 40;
inline constexpr double kBytesPerTriangle = 260;         // the flat scene (~110) and Embree's BVH
inline constexpr double kBaseBytes = 160.0 * (1 << 20);  // the process, its libraries and thread stacks
// The common part of such a command's estimate; the command adds its own buffers and calls require().
MemoryEstimate pipelineMemory(const LoadedScene& loaded, int rsmSize, double bytesPerCameraPixel);

// Pieces of loadScene, for commands (info) that must work without a light.
std::string defaultScenePath();
std::string scenePathFrom(const SceneOptions& o);
LoadLimits loadLimitsFrom(const SceneOptions& o);
// The setup file (if any) merged under the command-line overrides.
SetupOverrides overridesFrom(const SceneOptions& o);
std::shared_ptr<ThreadLimit> threadLimitFrom(const SceneOptions& o);

}  // namespace rsmref::cli
