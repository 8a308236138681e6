#pragma once
// What a caller that runs `rsmref reference` in process (the Python module, python/) adds to the command: its
// progress hook (ReferenceHooks::progress, run_reference.h; the other hooks are the command's own), called after
// each finished tile (never concurrently, from a worker thread), which can stop the render as Ctrl-C does: the
// tiles in flight finish and reach the checkpoint, then the command throws Interrupted.
#include "reference/gather/run_reference.h"

namespace rsmref::cli {

// The hooks of the next reference commands (nullptr: none); the caller keeps them alive while a command runs.
void setReferenceHooks(const ReferenceHooks* hooks);

}  // namespace rsmref::cli
