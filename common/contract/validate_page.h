#pragma once
// validate's page (`rsmref validate --report DIR`, docs/port-contract.md §17): DIR/index.html with the verdict,
// the notes, the fault it looks like (§20) and per stage its verdict rows beside the stage's viewer, and one page
// per stage, DIR/<stage>.html, in the compare report's viewer (analysis/report.h): the port, the golden, the
// replay (rsmref's stage from the port's own earlier stages) and their differences with synchronized zoom and
// pan, and the values under the cursor. The folder is written all or nothing (writeFolderAtomic).
#include <map>
#include <string>

#include "common/contract/stages.h"
#include "common/contract/validate_port.h"
#include "common/core/image.h"

namespace rsmref {

struct ValidatePageImages {
  const std::map<StageId, Image>* port = nullptr;
  const std::map<StageId, Image>* golden = nullptr;
  const std::map<StageId, Image>* replay = nullptr;  // may hold none of a stage's
};

// The file names the page writes into DIR (for validate's overwrite checks).
std::vector<std::string> validatePageFiles();

void writeValidatePage(const std::string& dir, const ValidateReport& report, const ValidatePageImages& images);

}  // namespace rsmref
