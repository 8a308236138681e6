// `rsmref import-dump MAPPING.json -o DIR` (common/contract/import_dump.h), the documented example of
// docs/port-contract.md §15: rsmref-gl's own dump exported as a frame debugger would give it (other file names,
// channels packed into RGBA textures, rows bottom-up as GL stores them, the coverage mask as a PNG, the matrices in
// the mapping file), imported, and validated: the same verdict, stage by stage and metric by metric, as the
// original dump — for the faithful port and for a planted fault. Bad mapping files: one line naming the file and
// the key, exit non-zero, no folder written.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSpotTilted =
    " --rsm-size 64 --resolution 64x64 --light-position 0.3,1.8,0.25 --light-direction -0.35,-1,-0.45 "
    "--eye 0.55,1.25,0.9 --target -0.3,0.7,-0.7 --rmax 0.5";

// Exports a dump as an engine's textures: each stage's channels in RGBA textures of 4 ("<engine>_<stage>_<k>.exr"),
// rows bottom-up, the mask as an 8-bit PNG; returns the mapping file's JSON.
json exportLikeACapture(const std::string& dump, const std::string& out) {
  fs::create_directories(out);
  json mapping;
  const json manifest = json::parse(readFileBytes(dump + "/manifest.json"));
  mapping["params"] = manifest.at("params");
  if (manifest.contains("setup")) mapping["setup"] = manifest.at("setup");
  for (const char* stage : {"rsm", "gbuffer", "indirect_raw", "indirect", "final"}) {
    const Image img = readImage(dump + "/" + stage + ".exr");
    json& s = mapping["stages"][stage];
    s["flipRows"] = true;
    std::vector<std::string> rest;
    for (const std::string& c : img.channels)
      if (c != "mask") rest.push_back(c);
    for (size_t k = 0; k * 4 < rest.size(); ++k) {
      const std::string file = std::string("Engine_") + stage + "_RT" + std::to_string(k) + ".exr";
      Image tex(img.width, img.height, {"R", "G", "B", "A"});
      for (int i = 0; i < 4 && k * 4 + i < rest.size(); ++i) {
        const int src = img.requireChannel(rest[k * 4 + i]);
        for (int y = 0; y < img.height; ++y)
          for (int x = 0; x < img.width; ++x) tex.at(x, img.height - 1 - y, i) = img.at(x, y, src);
        s["channels"][rest[k * 4 + i]] = file + ":" + "RGBA"[i];
      }
      writeExr(out + "/" + file, tex);
    }
    std::vector<uint8_t> mask;
    const int m = img.requireChannel("mask");
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        for (int c = 0; c < 3; ++c) mask.push_back(img.at(x, img.height - 1 - y, m) > 0.5f ? 255 : 0);
    writePng8(out + "/Engine_" + stage + "_coverage.png", img.width, img.height, 3, mask);
    s["channels"]["mask"] = std::string("Engine_") + stage + "_coverage.png:G";
    for (const auto& [name, mat] : img.matrices) {
      json rows = json::array();
      for (int r = 0; r < 4; ++r) rows.push_back({mat[0][r], mat[1][r], mat[2][r], mat[3][r]});
      s["matrices"][name] = rows;
    }
  }
  std::ofstream(out + "/mapping.json") << mapping.dump(2);
  return mapping;
}

json validate(const std::string& port, const std::string& golden, int& exitCode) {
  const CommandResult r =
      runCommand(rsmrefBinary() + " validate --no-maps --port " + port + " --golden " + golden + " -o " + port + "-v");
  exitCode = r.exitCode;
  return json::parse(readFileBytes(port + "-v/validate.json"));
}

TEST(PortImportDump, ExportedTexturesGiveTheOriginalVerdict) {
  RSMREF_REQUIRE_GL_PORT();
  const std::string root = makeTempDir("import-dump");
  const std::string golden = dataDir() + "/golden/spot-tilted";
  for (const std::string fault : {"", "half-texel-offset"}) {
    const std::string dump = root + "/dump" + fault, capture = root + "/capture" + fault,
                      imported = root + "/imp" + fault;
    CommandResult r = runCommand(kGl + " " + dataDir() + "/cornell-box" + kSpotTilted + " --dump " + dump +
                                 (fault.empty() ? "" : " --fault " + fault));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    exportLikeACapture(dump, capture);
    r = runCommand(rsmrefBinary() + " import-dump " + capture + "/mapping.json -o " + imported);
    ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
    int before = -1, after = -1;
    const json a = validate(dump, golden, before), b = validate(imported, golden, after);
    EXPECT_EQ(before, fault.empty() ? 0 : 2) << fault;
    EXPECT_EQ(after, before) << fault;
    EXPECT_EQ(b.at("firstFailingStage"), a.at("firstFailingStage")) << fault;
    EXPECT_EQ(b.at("looksLike"), a.at("looksLike")) << fault;
    ASSERT_EQ(b.at("stages").size(), a.at("stages").size());
    for (size_t i = 0; i < a.at("stages").size(); ++i) {
      const json &sa = a["stages"][i], &sb = b["stages"][i];
      EXPECT_EQ(sb.at("verdict"), sa.at("verdict")) << sa.at("stage");
      ASSERT_EQ(sb.at("metrics").size(), sa.at("metrics").size()) << sa.at("stage");
      for (size_t k = 0; k < sa.at("metrics").size(); ++k) {
        EXPECT_EQ(sb["metrics"][k].at("worst"), sa["metrics"][k].at("worst")) << sa.at("stage") << " " << k;
        EXPECT_EQ(sb["metrics"][k].at("failPixels"), sa["metrics"][k].at("failPixels")) << sa.at("stage") << " " << k;
      }
    }
  }
}

TEST(PortImportDump, BadMappingFilesNameTheFileAndTheKey) {
  const std::string root = makeTempDir("import-dump-bad");
  Image tex(4, 4, {"R", "G", "B", "A"});
  writeExr(root + "/t.exr", tex);
  Image small(2, 2, {"R"});
  writeExr(root + "/small.exr", small);
  const struct {
    std::string text, needle;
  } cases[] = {
      {"[1]", "a mapping file is a JSON object"},
      {"{\"stages\": {}}", "key 'stages'"},
      {"{\"stages\": {\"shadow\": {}}, \"x\": 1}", "key 'x': unknown key"},
      {"{\"stages\": {\"shadow\": {\"channels\": {}}}}", "key 'stages.shadow': not a contract stage"},
      {"{\"stages\": {\"indirect_raw\": {\"channels\": {\"mask\": \"t.exr:R\"}}}}",
       "key 'stages.indirect_raw.channels': lacks E_ind.R"},
      {"{\"stages\": {\"indirect_raw\": {\"channels\": {\"E_ind.R\": \"t.exr:Q\", \"E_ind.G\": 0, \"E_ind.B\": 0, "
       "\"E_ind_novis.R\": 0, \"E_ind_novis.G\": 0, \"E_ind_novis.B\": 0, \"depth\": 1, \"mask\": 1}}}}",
       "key 'stages.indirect_raw.channels.E_ind.R': " + root + "/t.exr has no channel 'Q'"},
      {"{\"stages\": {\"indirect_raw\": {\"channels\": {\"E_ind.R\": \"t.exr:R\", \"E_ind.G\": \"small.exr:R\", "
       "\"E_ind.B\": 0, \"E_ind_novis.R\": 0, \"E_ind_novis.G\": 0, \"E_ind_novis.B\": 0, \"depth\": 1, \"mask\": "
       "1}}}}",
       "(one stage, one size)"},
      {"{\"stages\": {\"indirect_raw\": {\"channels\": {\"E_ind.R\": \"gone.exr:R\", \"E_ind.G\": 0, \"E_ind.B\": 0, "
       "\"E_ind_novis.R\": 0, \"E_ind_novis.G\": 0, \"E_ind_novis.B\": 0, \"depth\": 1, \"mask\": 1}}}}",
       "gone.exr is not a readable file"},
      {"{\"stages\": {\"indirect_raw\": {\"flipRows\": 1, \"channels\": {}}}}", "key 'stages.indirect_raw.flipRows'"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string mapping = root + "/m" + std::to_string(i) + ".json", out = root + "/out" + std::to_string(i++);
    std::ofstream(mapping) << c.text;
    const CommandResult r = runCommand(rsmrefBinary() + " import-dump " + mapping + " -o " + out);
    EXPECT_NE(r.exitCode, 0) << c.text;
    EXPECT_NE(r.err.find(mapping), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.text << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.text;
  }
}

}  // namespace
}  // namespace rsmref::test
