#include "common/contract/import_dump.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "common/contract/manifest.h"
#include "common/contract/stages.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "common/core/json_text.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr uint64_t kMaxMappingBytes = uint64_t(1) << 20;

struct Mapping {
  std::string path, dir;
  json root;
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw InputError(path, "key '" + key + "': " + problem);
  }
};

void allowOnly(const Mapping& m, const json& obj, const std::string& key, const std::set<std::string>& keys) {
  for (const auto& [k, v] : obj.items())
    if (!keys.count(k)) m.fail(key.empty() ? k : key + "." + k, "unknown key");
}

// A texture channel: its index in the texture (by name, by R/G/B/A as the texture's 1st-4th channel, or by index).
int textureChannel(const Mapping& m, const std::string& key, const Image& tex, const std::string& file,
                   const std::string& name) {
  if (int i = tex.channelIndex(name); i >= 0) return i;
  static const std::map<std::string, int> rgba = {{"R", 0}, {"G", 1}, {"B", 2}, {"A", 3}};
  if (auto it = rgba.find(name); it != rgba.end() && it->second < tex.channelCount()) return it->second;
  if (!name.empty() && name.find_first_not_of("0123456789") == std::string::npos && name.size() < 4 &&
      std::stoi(name) < tex.channelCount())
    return std::stoi(name);
  std::string have;
  for (const std::string& c : tex.channels) have += (have.empty() ? "" : ", ") + c;
  m.fail(key, file + " has no channel '" + name + "' (it has " + have + ")");
}

glm::mat4 matrixOf(const Mapping& m, const std::string& key, const json& rows) {
  if (!rows.is_array() || rows.size() != 4) m.fail(key, "a matrix is 4 rows of 4 numbers");
  glm::mat4 out(1.0f);
  for (int r = 0; r < 4; ++r) {
    if (!rows[r].is_array() || rows[r].size() != 4) m.fail(key, "a matrix is 4 rows of 4 numbers");
    for (int c = 0; c < 4; ++c) {
      if (!rows[r][c].is_number()) m.fail(key, "a matrix is 4 rows of 4 numbers");
      out[c][r] = rows[r][c].get<float>();  // glm is column-major: out[column][row]
    }
  }
  return out;
}

Image importStage(const Mapping& m, const ContractStage& spec, const json& stage,
                  std::map<std::string, Image>& textures) {
  const std::string key = "stages." + spec.name;
  if (!stage.is_object()) m.fail(key, "a stage is an object {\"channels\": {...}, \"flipRows\", \"matrices\"}");
  allowOnly(m, stage, key, {"channels", "flipRows", "matrices"});
  if (!stage.contains("channels") || !stage["channels"].is_object()) m.fail(key + ".channels", "missing (an object)");
  const json& channels = stage["channels"];
  if (stage.contains("flipRows") && !stage["flipRows"].is_boolean()) m.fail(key + ".flipRows", "true or false");
  const bool flip = stage.value("flipRows", false);
  std::string missing;
  for (const std::string& c : spec.comparedChannels())
    if (!channels.contains(c)) missing += (missing.empty() ? "" : ", ") + c;
  if (!missing.empty()) m.fail(key + ".channels", "lacks " + missing + " (the contract compares them, §15)");
  // The textures first: the stage's size is theirs.
  struct Source {
    const Image* tex = nullptr;
    int channel = -1;
    float value = 0;
  };
  std::vector<std::pair<std::string, Source>> sources;
  const Image* sized = nullptr;
  std::string sizedFile;
  for (const auto& [name, v] : channels.items()) {
    const std::string ck = key + ".channels." + name;
    Source s;
    if (v.is_number()) {
      s.value = v.get<float>();
      if (!std::isfinite(s.value)) m.fail(ck, "not a finite number");
    } else if (v.is_string()) {
      const std::string text = v.get<std::string>();
      const size_t colon = text.rfind(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
        m.fail(ck, "'" + text + "' is not FILE:CHANNEL");
      const std::string file = (fs::path(m.dir) / text.substr(0, colon)).lexically_normal().string();
      auto it = textures.find(file);
      if (it == textures.end()) {
        std::error_code ec;
        if (!fs::is_regular_file(file, ec)) m.fail(ck, file + " is not a readable file");
        it = textures.emplace(file, readAnyImage(file)).first;
      }
      s.tex = &it->second;
      s.channel = textureChannel(m, ck, it->second, file, text.substr(colon + 1));
      if (sized && (sized->width != s.tex->width || sized->height != s.tex->height))
        m.fail(ck, file + " is " + std::to_string(s.tex->width) + "x" + std::to_string(s.tex->height) + ", " +
                       sizedFile + " " + std::to_string(sized->width) + "x" + std::to_string(sized->height) +
                       " (one stage, one size)");
      if (!sized) sized = s.tex, sizedFile = file;
    } else {
      m.fail(ck, "a channel is \"FILE:CHANNEL\" or a number");
    }
    sources.emplace_back(name, s);
  }
  if (!sized) m.fail(key + ".channels", "names no texture (the stage's size is its textures')");
  std::vector<std::string> names;
  for (const auto& [name, s] : sources) names.push_back(name);
  Image out(sized->width, sized->height, names);
  for (size_t c = 0; c < sources.size(); ++c) {
    const Source& s = sources[c].second;
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x)
        out.at(x, y, static_cast<int>(c)) = s.tex ? s.tex->at(x, flip ? out.height - 1 - y : y, s.channel) : s.value;
  }
  if (const std::string problem = nonFiniteProblem(out); !problem.empty()) m.fail(key, problem);
  if (stage.contains("matrices")) {
    if (!stage["matrices"].is_object()) m.fail(key + ".matrices", "an object {\"name\": [[4 numbers] × 4]}");
    for (const auto& [name, rows] : stage["matrices"].items())
      out.matrices[name] = matrixOf(m, key + ".matrices." + name, rows);
  }
  return out;
}

}  // namespace

std::string importDump(const std::string& mappingPath, const std::string& outDir) {
  Mapping m;
  m.path = mappingPath;
  m.dir = fs::path(mappingPath).parent_path().string();
  const std::string text = readRegularFile(mappingPath, kMaxMappingBytes, "mapping file");
  try {
    m.root = parseJsonUniqueKeys(text);
  } catch (const std::exception& e) {
    throw InputError(mappingPath, std::string("is not valid JSON (") + e.what() + ")");
  }
  if (!m.root.is_object()) throw InputError(mappingPath, "a mapping file is a JSON object {\"stages\": {...}, ...}");
  allowOnly(m, m.root, "", {"params", "setup", "stages"});
  if (!m.root.contains("stages") || !m.root["stages"].is_object() || m.root["stages"].empty())
    m.fail("stages", "missing (an object of at least one of rsm, gbuffer, indirect_raw, indirect, final)");
  for (const char* k : {"params", "setup"})
    if (m.root.contains(k) && !m.root[k].is_object()) m.fail(k, "an object");
  std::map<std::string, Image> textures;
  std::vector<std::pair<std::string, Image>> stages;
  std::vector<std::string> outputs = {(fs::path(outDir) / kGoldenManifestName).string()};
  std::string written;
  for (const auto& [name, stage] : m.root["stages"].items()) {
    const ContractStage* spec = findStage(name);
    if (!spec) m.fail("stages." + name, "not a contract stage (rsm, gbuffer, indirect_raw, indirect, final)");
    stages.emplace_back(spec->file(), importStage(m, *spec, stage, textures));
    outputs.push_back((fs::path(outDir) / spec->file()).string());
    written += (written.empty() ? "" : ", ") + name;
  }
  std::vector<std::string> inputs = {mappingPath};
  for (const auto& [file, tex] : textures) inputs.push_back(file);
  refuseOverwritingInputs("import-dump", outputs, inputs);
  json manifest = json::object();
  for (const char* k : {"params", "setup"})
    if (m.root.contains(k)) manifest[k] = m.root[k];
  manifest["importedFrom"] = mappingPath;
  std::error_code ec;
  const fs::path parent = fs::absolute(outDir).lexically_normal().parent_path();
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) throw Error(outDir + ": cannot create the output folder");
  writeFolderAtomic(outDir, [&](const std::string& stage) {
    for (const auto& [file, img] : stages) writeExr((fs::path(stage) / file).string(), img);
    writeTextFileAtomic((fs::path(stage) / kGoldenManifestName).string(), jsonText(manifest, 2) + "\n");
  });
  return written;
}

}  // namespace rsmref
