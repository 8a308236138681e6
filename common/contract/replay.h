#pragma once
// The replay of a port's estimator stages (docs/port-contract.md §17, "Replay"): rsmref's own indirect_raw,
// indirect and final computed from the port's RSM, G-buffer and earlier stages instead of from rsmref's.
//
// Why: the two rasterization stages of a correct port differ from the golden by rounding (a GPU interpolates
// attributes in its own order; an fp16 store rounds a value that lies on a rounding boundary either way). A
// sample whose RSM coordinate lies within that rounding of a texel edge then reads the neighbouring texel, and a
// pixel of indirect_raw differs from the golden although the port's sampling is exact. The replay sees the same
// inputs, so it differs from the golden in that pixel too: a port that matches its replay but not the golden
// inherited the difference from upstream; a port that differs from its replay has a bug in the stage itself.
#include <map>
#include <set>
#include <string>

#include "common/core/image.h"
#include <map>
#include <set>

#include <functional>

#include "common/contract/faults.h"
#include "common/contract/params.h"
#include "common/contract/stages.h"
#include "common/scene/scene.h"

namespace rsmref {

// Each the port's stage image when it dumped one, else the golden's (nullptr when neither has it). The header
// matrices are taken from `lightView` and `cameraView` (the golden's rsm.exr and gbuffer.exr: the host's
// matrices, §3, §14) when given, so that the replay projects with the contract's transform even where a port's
// header rounds it differently or has none (a port need not write them).
struct ReplaySources {
  const Image* rsm = nullptr;
  const Image* gbuffer = nullptr;
  const Image* indirectRaw = nullptr;
  const Image* indirect = nullptr;
  const Image* lightView = nullptr;
  const Image* cameraView = nullptr;
  std::string rsmFile, gbufferFile, indirectRawFile, indirectFile;  // for errors
};

// The replayed estimator stages (indirect_raw, indirect, final), each of `wanted` whose inputs exist. params:
// the port's (completed) parameters, its precision included. Throws InputError naming
// the file whose buffer cannot be read back.
std::map<StageId, Image> replayStages(const ReplaySources& sources, const Light& light, const GoldenParams& params,
                                      const std::set<StageId>& wanted = {StageId::IndirectRaw, StageId::Indirect,
                                                                         StageId::Final});

// indirect_raw replayed as a port with a given bug would compute it (a hypothesis of contract/fault_suggest.h):
// params and the hooks that hooksFor returns for the replay's RSM (its light matrices) replace the contract's.
// Empty when the sources have no RSM or G-buffer.
Image replayIndirectRawWith(const ReplaySources& sources, const GoldenParams& params,
                            const std::function<GoldenHooks(const Rsm&)>& hooksFor);

}  // namespace rsmref
