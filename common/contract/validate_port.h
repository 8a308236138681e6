#pragma once
// validatePort: a GPU port's stage dumps against the golden stages, stage by stage, in pipeline order, as
// docs/port-contract.md ("Validation") describes: read the port's dumps and parameters, read the golden set (its
// checksums verified) or regenerate it from the scene with the port's parameters, replay the port's estimator
// stages from its own earlier ones, compare each stage (texel by texel, or by mean tests with --statistical),
// blame the first failing stage, write the error maps. `rsmref validate` parses its options into a
// ValidateRequest, calls this, prints the report and writes validate.json.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/fault_suggest.h"
#include "common/contract/params.h"
#include "common/contract/statistical.h"
#include "common/contract/validate.h"
#include "common/core/error.h"
#include "common/scene/scene.h"

namespace rsmref {

// Exit codes (like idiff): 0 pass, 1 warn, 2 fail, 3 size/channel/parameter mismatch, 4 unreadable input.
inline constexpr int kExitMismatch = 3;
inline constexpr int kExitUnreadable = 4;

// An error that ends validation with its exit code (kExitMismatch or kExitUnreadable).
class ValidateError : public Error {
 public:
  ValidateError(int exitCode, const std::string& message) : Error(message), exitCode_(exitCode) {}
  int exitCode() const { return exitCode_; }

 private:
  int exitCode_;
};

// The scene the golden stages are regenerated from (no golden folder given).
struct ValidateScene {
  const Scene* scene = nullptr;  // owned by the caller for as long as validatePort runs
  Camera camera;
  Light light;
  std::string scenePath;
  std::vector<std::string> inputFiles;  // never overwritten by validate's outputs
};

struct ValidateRequest {
  std::string port, golden;  // golden "" : regenerated from the scene
  std::string outDir;        // "" : PORT/validate
  std::string reportDir;     // "" : no page; else --report's folder (contract/validate_page.h)
  std::string thresholdsFile;
  // Threshold flags by key of thresholdKeys() ("warn" → --warn's specs), applied after the thresholds file.
  std::vector<std::pair<std::string, std::vector<std::string>>> thresholdFlags;
  bool statistical = false, noMaps = false;
  int tileSize = 8;
  double alpha = 0.01;
  int seeds = 8;  // golden seeds regenerated with the scene (--statistical)
  // Regenerating: the setup and scene files named by the caller (checked against the outputs before anything is
  // read), whether it fixed the resolution (else the port's is used), how to load the scene (called once the
  // port's dumps are read), and a check before rendering (a memory estimate; may throw).
  std::vector<std::string> sceneArguments;
  bool resolutionGiven = false;
  std::function<ValidateScene()> loadScene;
  std::function<void(const ValidateScene&, const GoldenParams&)> beforeRender;
};

struct ValidateReport {
  std::string port, goldenSource, outDir;
  bool statistical = false;
  nlohmann::json portParams;  // completed; null when the port states none
  std::vector<std::string> notes;
  std::vector<analysis::StageResult> stages;
  std::optional<analysis::StatisticalReport> statisticalTest;
  std::string firstFailingStage;             // "" when none fails
  std::vector<FaultSuggestion> suggestions;  // the catalogued faults it looks like, best first (§20)
  std::vector<std::string> errorMaps;        // file names in outDir
  int exitCode = 0;                          // 0 pass, 1 warn, 2 fail
};

// Runs the validation and writes the error maps of failing metrics (unless noMaps). Throws ValidateError for a
// mismatch or an unreadable input, Error for a bad request.
ValidateReport validatePort(ValidateRequest request);

// "PASS", "WARN" or "FAIL".
const char* verdictWord(int exitCode);
// validate.json's content, and the file itself (outDir/validate.json, written atomically).
nlohmann::json validateReportJson(const ValidateReport& report);
void writeValidateReport(const ValidateReport& report);

}  // namespace rsmref
