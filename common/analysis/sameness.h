#pragma once
// Are the two images of a comparison of the same thing? rsmref writes into every image's header what it is of
// (rsmref:params: the scene by content hash, the camera, the light set, the kernel; the channel names say the
// quantity), so `compare` and `sweep` can tell an estimate of another scene, light set, camera or kernel, or an
// L_ind against an E_ind, before a number is read as an error. Each difference is one line naming both values;
// `--strict` makes them an error. An image without an rsmref header (a capture) is compared as before, with a
// note saying what could not be checked. docs/compare.md, "Sameness".
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/analysis/metrics.h"
#include "common/core/image.h"

namespace rsmref::analysis {

// One property in which the two inputs differ: what ("scene", "lights", "camera", "kernel", "quantity",
// "window") and each side's value in words.
struct InputDifference {
  std::string what, test, ref;
};

struct SamenessCheck {
  std::vector<InputDifference> mismatches;
  std::vector<std::string> notes;  // what was not checked, and why
};

// Compares the headers of test and ref (and the quantities their compared sets testSet, refSet hold).
SamenessCheck checkSameInputs(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet);

// "scene: test.exr is of scene 1a2b… (data/cornell-box/scene.gltf), ref.exr of 9f8e… (data/dining-room/…)".
std::string differenceLine(const InputDifference& d, const std::string& testPath, const std::string& refPath);

// report.json's "sameness": {"checked", "mismatches": [{what, test, reference, line}], "notes"}.
nlohmann::json samenessJson(const SamenessCheck& check, const std::string& testPath, const std::string& refPath);

// The quantity a compared set holds in words ("E_ind", "light1.E_ind (light 1's layer)", "L_ind"), or "" when
// the names do not say (a capture's plain R, G, B).
std::string quantityOf(const ChannelSet& set);

}  // namespace rsmref::analysis
