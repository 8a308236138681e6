#pragma once
// What a failing port's bug looks like (docs/port-contract.md §20, "Which fault it looks like"): from the pattern
// of its differences, the catalogued faults that match, best first. Each fault has a test on the images that
// only it (of the catalogue) passes at its stage — an RSM upside down, shadow added where the golden is lit, the
// shading point's depth moved, a constant factor π, a hash symmetric in x and y, a slot mapping or micro linear
// buffer variant whose replay reproduces the port — so a suggestion says what was seen, not only where.
#include <map>
#include <string>
#include <vector>

#include "common/contract/params.h"
#include "common/contract/replay.h"
#include "common/contract/stages.h"
#include "common/contract/validate.h"
#include "common/core/image.h"

namespace rsmref {

// One catalogued fault: its name (rsmref-gl --fault NAME), the stage the bug lives in (the first failing stage
// validate must report; tests/test_port_gl_faults.cpp asserts it), the contract section to read, the bug.
struct CatalogedFault {
  const char* name;
  const char* stage;
  const char* section;
  const char* what;
};
// The catalogue of §20 (ports/gl/faults.h plants each; its test checks the two lists name the same faults).
const std::vector<CatalogedFault>& faultCatalogue();
// nullptr when the catalogue has no fault of this name.
const CatalogedFault* findCatalogedFault(const std::string& name);

struct FaultSuggestion {
  std::string fault, section, what;
  std::string evidence;  // what in the images matched, one clause
  double match = 0;      // in [0, 1]: the share of the evidence that fits (1: the fault's test holds everywhere)
};

struct FaultEvidence {
  const std::vector<analysis::StageResult>* stages = nullptr;
  std::string firstFailingStage;
  const std::map<StageId, Image>* port = nullptr;
  const std::map<StageId, Image>* golden = nullptr;
  const std::map<StageId, Image>* replay = nullptr;  // may be empty (statistical mode, or no replay)
  const ReplaySources* sources = nullptr;            // for the hypothesis replays; nullptr: none run
  const GoldenParams* params = nullptr;              // the port's
};

// The faults that match, best first, at most two; empty when nothing failed or nothing catalogued matches.
std::vector<FaultSuggestion> suggestFaults(const FaultEvidence& e);

// "looks like: half-texel-offset (§3): the projection … [evidence]" lines for the report.
std::string suggestionLine(const FaultSuggestion& s);

}  // namespace rsmref
