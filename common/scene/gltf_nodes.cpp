#include <glm/gtc/constants.hpp>

#include "common/scene/gltf_nodes.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "common/scene/gltf_checks.h"
#include "common/scene/scene_json.h"

namespace rsmref::gltf {

std::string nodeName(const Loader& L, int node) {
  const std::string& name = L.model.nodes[node].name;
  return "node " + std::to_string(node) + (name.empty() ? "" : " '" + name + "'");
}

SceneRoots sceneRoots(const Loader& L) {
  const tinygltf::Model& model = L.model;
  SceneRoots r;
  if (!model.scenes.empty()) {
    r.sceneIndex = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (static_cast<size_t>(r.sceneIndex) >= model.scenes.size())
      L.fail("'scene' = " + std::to_string(r.sceneIndex) + " but the file has " +
             countOf(model.scenes.size(), "scenes"));
    r.roots = model.scenes[r.sceneIndex].nodes;
  } else if (!model.nodes.empty()) {
    std::vector<bool> isChild(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && static_cast<size_t>(c) < model.nodes.size()) isChild[c] = true;
    for (size_t i = 0; i < model.nodes.size(); ++i)
      if (!isChild[i]) r.roots.push_back(static_cast<int>(i));
    L.warnings.push_back("the file has no scenes: drawing every root node");
  }
  return r;
}

namespace {

// Each node's parent (-1 for none), refusing children out of range, self-children and second parents.
std::vector<int> parentsOf(const Loader& L) {
  const tinygltf::Model& model = L.model;
  std::vector<int> parent(model.nodes.size(), -1);
  for (size_t i = 0; i < model.nodes.size(); ++i)
    for (int c : model.nodes[i].children) {
      if (c < 0 || static_cast<size_t>(c) >= model.nodes.size())
        L.fail("node " + std::to_string(i) + " has child " + std::to_string(c) + ", but the file has " +
               countOf(model.nodes.size(), "nodes"));
      if (static_cast<size_t>(c) == i) L.fail("node cycle: node " + std::to_string(i) + " is its own child");
      if (parent[c] >= 0)
        L.fail("node " + std::to_string(c) + " is used twice (child of nodes " + std::to_string(parent[c]) + " and " +
               std::to_string(i) + "); a glTF node may have only one parent");
      parent[c] = static_cast<int>(i);
    }
  return parent;
}

}  // namespace

// A node may have at most one parent and appear in a scene at most once: anything else is a cycle or a DAG,
// which glTF forbids (and which would make an unbounded or duplicated traversal).
void checkNodeGraph(const Loader& L, const SceneRoots& r) {
  const size_t nodeCount = L.model.nodes.size();
  const std::vector<int> parent = parentsOf(L);
  for (size_t i = 0; i < nodeCount; ++i) {  // walk up from each node: a cycle never reaches a root
    size_t steps = 0;
    for (int p = parent[i]; p >= 0; p = parent[p])
      if (++steps > nodeCount) L.fail("node cycle through node " + std::to_string(i));
  }
  std::set<int> seen;
  for (int root : r.roots) {
    if (root < 0 || static_cast<size_t>(root) >= nodeCount)
      L.fail("scene " + std::to_string(r.sceneIndex) + " refers to node " + std::to_string(root) +
             ", but the file has " + countOf(nodeCount, "nodes"));
    if (parent[root] >= 0)
      L.fail("node " + std::to_string(root) + " is a scene root and also a child of node " +
             std::to_string(parent[root]));
    if (!seen.insert(root).second)
      L.fail("node " + std::to_string(root) + " is listed twice in scene " + std::to_string(r.sceneIndex));
  }
}

namespace {

glm::dmat4 localTransform(const Loader& L, const tinygltf::Node& node, int index) {
  const std::string what = "node " + std::to_string(index);
  auto finite = [&](const std::vector<double>& v, const char* name) {
    for (double x : v)
      if (!std::isfinite(x)) L.fail(what + " has a non-finite " + std::string(name));
  };
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) L.fail(what + " 'matrix' does not have 16 numbers");
    finite(node.matrix, "matrix");
    return glm::make_mat4(node.matrix.data());  // column-major, as glTF stores it
  }
  glm::dmat4 m(1.0);
  if (!node.translation.empty()) {
    if (node.translation.size() != 3) L.fail(what + " 'translation' does not have 3 numbers");
    finite(node.translation, "translation");
    m = glm::translate(m, glm::dvec3(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (!node.rotation.empty()) {
    if (node.rotation.size() != 4) L.fail(what + " 'rotation' does not have 4 numbers");
    finite(node.rotation, "rotation");
    glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);  // glTF stores x,y,z,w
    const double len = glm::length(q);
    if (len < 1e-12) L.fail(what + " 'rotation' is a zero quaternion");
    if (std::abs(len - 1.0) > 1e-3)
      L.warnings.push_back(what + ": rotation quaternion is not unit length (normalised)");
    m = m * glm::mat4_cast(q / len);
  }
  if (!node.scale.empty()) {
    if (node.scale.size() != 3) L.fail(what + " 'scale' does not have 3 numbers");
    finite(node.scale, "scale");
    m = glm::scale(m, glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
  }
  return m;
}

}  // namespace

std::vector<Instance> flattenNodes(const Loader& L, const SceneRoots& r) {
  std::vector<Instance> instances;
  std::vector<Instance> stack;
  for (auto it = r.roots.rbegin(); it != r.roots.rend(); ++it) stack.push_back({*it, glm::dmat4(1.0)});
  while (!stack.empty()) {
    Instance cur = stack.back();
    stack.pop_back();
    cur.worldFromNode = cur.worldFromNode * localTransform(L, L.model.nodes[cur.node], cur.node);
    instances.push_back(cur);
    const auto& children = L.model.nodes[cur.node].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back({*it, cur.worldFromNode});
  }
  return instances;
}

namespace {

void checkPerspective(const Loader& L, int index, const tinygltf::PerspectiveCamera& pc) {
  const std::string what = "camera " + std::to_string(index);
  if (!std::isfinite(pc.yfov) || pc.yfov <= 0 || pc.yfov >= glm::pi<double>())
    L.fail(what + ": yfov " + std::to_string(pc.yfov) + " is not in (0, pi)");
  if (!std::isfinite(pc.aspectRatio) || pc.aspectRatio < 0) L.fail(what + ": aspectRatio is not a positive number");
  if (!std::isfinite(pc.znear) || pc.znear < 0 || !std::isfinite(pc.zfar) || pc.zfar < 0 ||
      (pc.zfar > 0 && pc.zfar <= pc.znear))
    L.fail(what + ": znear/zfar are invalid");
}

}  // namespace

void readCamera(const Loader& L, const Instance& inst, Scene& scene) {
  const tinygltf::Model& model = L.model;
  const int index = model.nodes[inst.node].camera;
  if (index < 0) return;
  if (static_cast<size_t>(index) >= model.cameras.size())
    L.fail(nodeName(L, inst.node) + " refers to camera " + std::to_string(index) + ", but the file has " +
           countOf(model.cameras.size(), "cameras"));
  const tinygltf::Camera& gc = model.cameras[index];
  if (gc.type != "perspective") {
    L.warnings.push_back("camera " + std::to_string(index) + ": type '" + gc.type +
                         "' is not supported (only perspective): skipped");
    return;
  }
  const auto& pc = gc.perspective;
  checkPerspective(L, index, pc);
  Camera c;
  c.name = gc.name.empty() ? "camera" + std::to_string(index) : gc.name;
  const glm::dmat4& M = inst.worldFromNode;
  const glm::dvec3 eye = glm::dvec3(M * glm::dvec4(0, 0, 0, 1));
  const glm::dvec3 forward = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));
  const glm::dvec3 up = glm::dvec3(M * glm::dvec4(0, 1, 0, 0));
  if (!(glm::length(forward) > 0) || !(glm::length(up) > 0))
    L.fail(nodeName(L, inst.node) + ": the camera's transform is singular");
  c.eye = glm::vec3(eye);
  c.target = glm::vec3(eye + glm::normalize(forward));
  c.up = glm::vec3(glm::normalize(up));
  c.yfov = static_cast<float>(pc.yfov);
  // Long side 512 pixels at the file's aspect ratio (square when absent).
  const double aspect = pc.aspectRatio > 0 ? pc.aspectRatio : 1.0;
  if (aspect >= 1) {
    c.width = 512;
    c.height = std::max(1, static_cast<int>(std::lround(512 / aspect)));
  } else {
    c.height = 512;
    c.width = std::max(1, static_cast<int>(std::lround(512 * aspect)));
  }
  c.znear = static_cast<float>(pc.znear);
  c.zfar = static_cast<float>(pc.zfar);
  scene.cameras.push_back(c);
}

namespace {

// The light's colour, intensity and (spot) cone angles, checked.
void readLightValues(const Loader& L, const tinygltf::Light& gl, const std::string& what, Light& l) {
  if (!gl.color.empty()) {
    if (gl.color.size() != 3) L.fail(what + ": color does not have 3 numbers");
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(gl.color[c]) || gl.color[c] < 0) L.fail(what + ": color must be finite and >= 0");
      l.color[c] = static_cast<float>(gl.color[c]);
    }
  }
  if (!std::isfinite(gl.intensity) || gl.intensity < 0) L.fail(what + ": intensity must be finite and >= 0");
  l.intensity = static_cast<float>(gl.intensity);  // read radiometrically: W/sr (spot) or W/m² (directional)
}

void readSpotCone(const Loader& L, const tinygltf::Light& gl, const std::string& what, Light& l) {
  const double inner = gl.spot.innerConeAngle, outer = gl.spot.outerConeAngle;
  if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= 0 || inner > outer ||
      outer > glm::pi<double>() / 2 + 1e-9)
    L.fail(what + ": cone angles must satisfy 0 <= innerConeAngle <= outerConeAngle <= pi/2 (got " +
           std::to_string(inner) + ", " + std::to_string(outer) + ")");
  l.innerConeAngle = static_cast<float>(inner);
  l.outerConeAngle = static_cast<float>(outer);
}

}  // namespace

void readLight(const Loader& L, const Instance& inst, Scene& scene) {
  const tinygltf::Node& node = L.model.nodes[inst.node];
  auto ext = node.extensions.find("KHR_lights_punctual");
  if (ext == node.extensions.end()) return;
  const tinygltf::Value& v = ext->second;
  if (!v.IsObject() || !v.Has("light") || !v.Get("light").IsNumber())
    L.fail(nodeName(L, inst.node) + ": KHR_lights_punctual has no light index");
  const int li = v.Get("light").GetNumberAsInt();
  if (li < 0 || static_cast<size_t>(li) >= L.model.lights.size())
    L.fail(nodeName(L, inst.node) + " refers to light " + std::to_string(li) + ", but the file has " +
           countOf(L.model.lights.size(), "lights"));
  const tinygltf::Light& gl = L.model.lights[li];
  const std::string what = "light " + std::to_string(li) + (gl.name.empty() ? "" : " '" + gl.name + "'");
  const std::optional<LightType> type = enumFromName(kLightTypeNames, gl.type);
  if (!type) {
    L.warnings.push_back(what + ": type '" + gl.type + "' is not a KHR_lights_punctual type (" +
                         enumNameList(kLightTypeNames, ", ") + "): skipped");
    return;
  }
  Light l;
  l.name = gl.name.empty() ? "light" + std::to_string(li) : gl.name;
  l.type = *type;
  readLightValues(L, gl, what, l);
  const glm::dmat4& M = inst.worldFromNode;
  const glm::dvec3 dir = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));  // lights shine down their local -Z
  const bool hasDirection = glm::length(dir) > 0 && std::isfinite(glm::length(dir));
  // A point light shines every way: a transform that loses its -Z (a zero scale) still places it.
  if (!hasDirection && l.type != LightType::Point)
    L.fail(nodeName(L, inst.node) + ": the light's transform is singular");
  if (hasDirection) l.direction = glm::vec3(glm::normalize(dir));
  l.position = glm::vec3(M * glm::dvec4(0, 0, 0, 1));
  if (l.type == LightType::Spot) readSpotCone(L, gl, what, l);
  if (gl.range > 0) L.warnings.push_back(what + ": range is ignored (physical inverse-square falloff)");
  scene.lights.push_back(l);
}

namespace {

// A sunsky emitter's direction towards the sun, where it is a finite non-zero 3-vector.
bool sunDirectionOf(const tinygltf::Value& e, glm::dvec3& towardsSun) {
  if (!e.IsObject() || !e.Has("type") || !e.Get("type").IsString() || e.Get("type").Get<std::string>() != "sunsky")
    return false;
  const tinygltf::Value& d = e.Get("sunDirection");
  if (!d.IsArray() || d.ArrayLen() != 3) return false;
  bool ok = true;
  for (int c = 0; c < 3; ++c) {
    ok = ok && d.Get(c).IsNumber();
    towardsSun[c] = d.Get(c).GetNumberAsDouble();
  }
  return ok && glm::length(towardsSun) > 0 && std::isfinite(glm::length(towardsSun));
}

}  // namespace

void readMitsubaSun(const Loader& L, int sceneIndex, Scene& scene) {
  if (!scene.lights.empty() || sceneIndex < 0) return;
  const tinygltf::Value& extras = L.model.scenes[sceneIndex].extras;
  if (!extras.IsObject() || !extras.Has("mitsuba_emitters") || !extras.Get("mitsuba_emitters").IsArray()) return;
  const tinygltf::Value& emitters = extras.Get("mitsuba_emitters");
  for (size_t i = 0; i < emitters.ArrayLen(); ++i) {
    glm::dvec3 towardsSun;
    if (!sunDirectionOf(emitters.Get(static_cast<int>(i)), towardsSun)) continue;
    Light l;
    l.name = "sun (scenes[" + std::to_string(sceneIndex) + "].extras.mitsuba_emitters)";
    l.type = LightType::Directional;
    l.direction = glm::vec3(-glm::normalize(towardsSun));  // Mitsuba gives the direction towards the sun
    l.intensity = 1.0f;
    scene.lights.push_back(l);
    L.warnings.push_back("no KHR_lights_punctual light: using the Mitsuba sun direction from scenes[" +
                         std::to_string(sceneIndex) +
                         "].extras as a directional light of 1 W/m² (set the intensity in a setup file)");
    return;
  }
}

}  // namespace rsmref::gltf
