#pragma once
// The one list of the port contract's stages (docs/port-contract.md §15, "Validation"): each stage's id, name,
// file and metrics with their default thresholds, in pipeline order. Golden writing (contract/golden_set.h),
// the validator (contract/validate_port.h) and the CLI look stages up here, by id or by name.
#include <string>
#include <vector>

#include "common/contract/validate.h"

namespace rsmref {

enum class StageId { Rsm, GBuffer, IndirectRaw, Indirect, Final };

struct ContractStage : analysis::StageSpec {  // name ("rsm") and metrics
  StageId id;
  std::string file() const { return name + ".exr"; }  // the stage's file in a dump or golden folder
  // Every channel a metric of the stage compares (what a port's file must hold).
  std::vector<std::string> comparedChannels() const;
  // At the G-buffer resolution (gbuffer, indirect, final), unlike rsm (the RSM's) and indirect_raw (the
  // indirect buffer's).
  bool atCameraResolution() const;
};

// The stages in pipeline order (validate compares them in this order).
const std::vector<ContractStage>& contractStages();
const ContractStage& contractStage(StageId id);
// The stage named `name`, nullptr when the contract has none.
const ContractStage* findStage(const std::string& name);

}  // namespace rsmref
