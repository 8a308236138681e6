#pragma once
// `rsmref import-dump MAPPING.json -o DIR` (docs/port-contract.md §15, "From a frame capture to a dump"): a port
// dump folder built from textures exported by a frame debugger (RenderDoc, Nsight, PIX) under the engine's own
// names and layouts, and a small mapping file that says which texture channel is which contract channel:
//
//   {"params": {...},                      → manifest.json "params" (§16; optional)
//    "setup": {...},                       → manifest.json "setup" (optional)
//    "stages": {
//      "rsm": {"flipRows": true,           the textures' row 0 is the bottom row (GL, RenderDoc's default export)
//              "channels": {"P.X": "shadow_position.exr:R", "mask": "coverage.png:R", "area": 0.25, ...},
//              "matrices": {"rsmref:lightFromWorld": [[4 numbers] × 4 rows], ...}},
//      "gbuffer": {...}, "indirect_raw": {...}, "indirect": {...}, "final": {...}}}
//
// A channel is "FILE:CHANNEL" (FILE relative to the mapping file; CHANNEL a channel name of the texture, R, G, B,
// A, or a 0-based index) or a number (that value everywhere). Every channel the contract compares in a stage must
// be given. Textures are read by readAnyImage (OpenEXR, PNG, TIFF, JPEG, Radiance HDR; integer formats as [0, 1]
// code values, no transfer function). Any problem is one InputError naming the mapping file and the key (or the
// texture); the folder is written all or nothing.
#include <string>

namespace rsmref {

// Returns the names of the stages written ("rsm, gbuffer").
std::string importDump(const std::string& mappingPath, const std::string& outDir);

}  // namespace rsmref
