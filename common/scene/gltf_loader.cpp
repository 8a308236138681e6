#include "common/scene/gltf_loader.h"
#include "common/scene/scene_hash.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <new>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/huge_pages.h"
#include "common/scene/gltf_accessors.h"
#include "common/scene/gltf_checks.h"
#include "common/scene/gltf_meshes.h"
#include "common/scene/gltf_nodes.h"
#include "common/scene/gltf_textures.h"

// The loader's parts, in the order they run: gltf_checks.cpp (the GLB container, the JSON's sizes, indices and
// URIs, before tinygltf opens anything), this file (tinygltf with callbacks that never expand, write or leave the
// scene's folder), gltf_nodes.cpp (hierarchy, cameras, lights), gltf_textures.cpp (materials, textures),
// gltf_meshes.cpp (primitives to world space; mesh_weld.cpp welds them), gltf_accessors.cpp (bounds-checked
// reads).

namespace rsmref {

namespace fs = std::filesystem;
using gltf::firstLine;
using gltf::shortenDataUris;
using nlohmann::json;

namespace {

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string line;
  while (std::getline(ss, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

bool readWholeFile(const std::string& path, std::vector<unsigned char>& out, std::string& problem,
                   const char* what = "file") {
  try {
    readRegularFile(path, gltf::kMaxGltfFileBytes, what, out);
    return true;
  } catch (const InputError& e) {
    problem = e.problem();
    return false;
  }
}

// ---------------------------------------------------------------------------------------------------------------
// tinygltf callbacks: no shell expansion, no writes, and images kept encoded so that only the base-colour
// textures are decoded, after the pixel budget is checked.

struct LoadContext {
  gltf::EncodedImages encodedImages;
};

// user: the resolved scene folder (a const fs::path*), which every file tinygltf opens must resolve inside.
bool fsFileExists(const std::string& path, void*) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}
std::string fsExpandFilePath(const std::string& path, void*) { return path; }
bool fsReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  std::string problem;
  std::error_code ec;
  const fs::path real = fs::canonical(path, ec);
  if (user && !ec && !gltf::isInsideFolder(real, *static_cast<const fs::path*>(user))) {
    if (err) *err += path + ": resolves to " + real.string() + ", outside the scene's folder";
    return false;
  }
  if (!readWholeFile(path, *out, problem)) {
    if (err) *err += path + ": " + problem;
    return false;
  }
  return true;
}
bool fsWriteWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "rsmref's glTF loader never writes files";
  return false;
}
bool keepEncodedImage(tinygltf::Image* image, const int imageIndex, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  if (bytes && size > 0) ctx->encodedImages[imageIndex].assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

// ---------------------------------------------------------------------------------------------------------------

Scene buildScene(const std::string& file, const tinygltf::Model& model, const LoadContext& ctx,
                 const LoadLimits& limits, std::vector<std::string> warnings) {
  const gltf::Loader L{file, model, warnings};
  Scene scene;
  scene.sourcePath = file;
  const gltf::SceneRoots roots = gltf::sceneRoots(L);
  gltf::checkNodeGraph(L, roots);
  const std::vector<gltf::Instance> instances = gltf::flattenNodes(L, roots);
  gltf::checkTriangleBudget(L, instances, limits);
  gltf::readMaterials(L, ctx.encodedImages, limits.maxTexturePixels, scene);
  // Geometry, cameras and lights per node instance, in that order (so are their warnings).
  gltf::MeshReader meshes(L, scene);
  for (const gltf::Instance& inst : instances) {
    meshes.appendMesh(inst);
    gltf::readCamera(L, inst, scene);
    gltf::readLight(L, inst, scene);
  }
  meshes.finish();
  gltf::readMitsubaSun(L, roots.sceneIndex, scene);
  if (scene.materials.empty()) {
    Material m;
    m.name = "default";
    scene.materials.push_back(m);
  }
  for (const glm::vec3& p : scene.positions) scene.bounds.extend(p);
  moveToHugePages(scene.positions);  // read at random through the indices by every render
  moveToHugePages(scene.normals);
  moveToHugePages(scene.texcoords);
  moveToHugePages(scene.indices);
  moveToHugePages(scene.triangleMaterial);
  if (scene.indices.empty()) warnings.push_back("the scene has no triangles");
  scene.warnings = std::move(warnings);
  return scene;
}

// Where a glTF's files are: sceneDir, the glTF's own folder resolved (the files it names must resolve inside it:
// a symbolic link in the folder may point to a file in it, not outside it; a glTF that is itself a link has its
// files beside its target), and baseDir, the same folder as spelled where it resolves to sceneDir.
struct SceneFolders {
  fs::path sceneDir, baseDir;
};

SceneFolders sceneFoldersOf(const std::string& path) {
  std::error_code ec;
  const fs::path spelledDir = fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  SceneFolders f;
  f.sceneDir = fs::canonical(path, ec).parent_path();
  if (ec) throw InputError(path, "cannot resolve the file's path (" + ec.message() + ")");
  f.baseDir = fs::canonical(spelledDir, ec) == f.sceneDir ? spelledDir : f.sceneDir;
  return f;
}

// Parses the JSON with nlohmann (one-line messages) and runs the checks before tinygltf.
void prevalidate(const std::string& path, const std::string& jsonText, const SceneFolders& dirs, int64_t binChunkSize,
                 std::vector<std::string>& warnings, std::vector<std::string>& inputFiles) {
  json root;
  try {
    root = json::parse(jsonText);
  } catch (const json::exception& e) {
    std::string what = e.what();
    if (what.rfind("[json.exception.", 0) == 0 && what.find("] ") != std::string::npos)
      what = what.substr(what.find("] ") + 2);
    throw InputError(path, "not valid glTF JSON: " + firstLine(what));
  }
  gltf::prevalidateJson(path, root, dirs.baseDir, dirs.sceneDir, binChunkSize, warnings, inputFiles);
}

// tinygltf's parse of the checked file, through the callbacks above; its warnings appended to warnings.
void parseWithTinygltf(const std::string& path, const std::vector<unsigned char>& bytes, const std::string& jsonText,
                       bool isGlb, const SceneFolders& dirs, tinygltf::Model& model, LoadContext& ctx,
                       std::vector<std::string>& warnings) {
  std::string err, warn;
  bool ok = false;
  try {
    tinygltf::TinyGLTF gltf;
    tinygltf::FsCallbacks callbacks{&fsFileExists, &fsExpandFilePath, &fsReadWholeFile, &fsWriteWholeFile,
                                    const_cast<fs::path*>(&dirs.sceneDir)};
    gltf.SetFsCallbacks(callbacks);
    gltf.SetImageLoader(&keepEncodedImage, &ctx);
    const std::string base = dirs.baseDir.string();
    if (isGlb)
      ok = gltf.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), base);
    else
      ok = gltf.LoadASCIIFromString(&model, &err, &warn, jsonText.data(), static_cast<unsigned int>(jsonText.size()),
                                    base);
  } catch (const std::bad_alloc&) {
    throw InputError(path, "tinygltf ran out of memory parsing the file (malformed?)");
  } catch (const std::exception& e) {
    throw InputError(path, "tinygltf failed: " + firstLine(e.what()));
  }
  if (!ok)
    throw InputError(path,
                     shortenDataUris(firstLine(err.empty() ? std::string("tinygltf could not parse the file") : err)));
  for (const std::string& w : lines(warn)) warnings.push_back("tinygltf: " + shortenDataUris(w));
  for (const std::string& e : lines(err)) warnings.push_back("tinygltf: " + shortenDataUris(e));
  for (const std::string& used : model.extensionsUsed)
    if (used != "KHR_lights_punctual" && used != "KHR_materials_emissive_strength")
      warnings.push_back("extension " + used + " is used by the file but ignored");
}

}  // namespace

Scene loadGltf(const std::string& path, const LoadLimits& limits) {
  std::vector<unsigned char> bytes;
  std::string problem;
  if (!readWholeFile(path, bytes, problem, "glTF file")) throw InputError(path, problem);
  if (bytes.empty()) throw InputError(path, "empty file");
  const SceneFolders dirs = sceneFoldersOf(path);
  const bool isGlb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".glb" && !isGlb) throw InputError(path, "not a GLB file (it does not start with the 'glTF' magic)");

  gltf::GlbChunks chunks;
  if (isGlb)
    chunks = gltf::readGlbChunks(path, bytes);
  else
    chunks.json.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::vector<std::string> warnings, inputFiles{path};
  prevalidate(path, chunks.json, dirs, isGlb ? chunks.binChunkSize : -1, warnings, inputFiles);

  tinygltf::Model model;
  LoadContext ctx;
  parseWithTinygltf(path, bytes, chunks.json, isGlb, dirs, model, ctx, warnings);
  bytes.clear();
  bytes.shrink_to_fit();
  try {
    Scene scene = buildScene(path, model, ctx, limits, std::move(warnings));
    scene.contentHash = sceneContentHash(inputFiles);
    scene.inputFiles = std::move(inputFiles);
    return scene;
  } catch (const std::bad_alloc&) {
    throw InputError(path, "out of memory building the scene");
  }
}

}  // namespace rsmref
