#pragma once
// The glTF loader's node hierarchy (gltf_loader.h): the scene's roots, the checks that make the hierarchy a
// forest (no cycles, no shared nodes), its flattening into world-space instances, and the cameras and lights the
// instances carry (KHR_lights_punctual; Mitsuba's sun from the scene's extras). Internal to common/scene.
#include <vector>

#include <glm/mat4x4.hpp>

#include "common/scene/gltf_accessors.h"
#include "common/scene/scene.h"

namespace rsmref::gltf {

// The nodes to draw: the default scene's roots, or scene 0's, or (no scenes at all) every root node, with a
// warning. sceneIndex: the scene drawn, or -1.
struct SceneRoots {
  std::vector<int> roots;
  int sceneIndex = -1;
};
SceneRoots sceneRoots(const Loader& L);

// Refuses children out of range, cycles, nodes with two parents, and roots that are children or listed twice.
void checkNodeGraph(const Loader& L, const SceneRoots& roots);

// A node with its transform composed to world space.
struct Instance {
  int node;
  glm::dmat4 worldFromNode;
};
// The hierarchy flattened, depth first in the file's order (explicit stack: a crafted deep chain must not
// overflow the call stack).
std::vector<Instance> flattenNodes(const Loader& L, const SceneRoots& roots);

// The instance's perspective camera (appended to scene.cameras) and KHR_lights_punctual light (scene.lights).
void readCamera(const Loader& L, const Instance& inst, Scene& scene);
void readLight(const Loader& L, const Instance& inst, Scene& scene);

// Real scenes converted from Mitsuba carry their sun only in scenes[0].extras (../shared/scenes/README.md): where
// the file has no light, the first sunsky emitter there becomes a directional light of 1 W/m².
void readMitsubaSun(const Loader& L, int sceneIndex, Scene& scene);

// "node 3 'name'"
std::string nodeName(const Loader& L, int node);

}  // namespace rsmref::gltf
