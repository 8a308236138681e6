// The files a glTF names stay inside the scene's folder after symbolic links are resolved (docs/hardening.md): a
// link in the folder to a file in it is fine, one to a file or folder outside is refused naming both; a glTF that
// is itself a link has its files beside its target. And a message never quotes a whole data: URI.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/error.h"
#include "common/scene/gltf_loader.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string loadError(const std::string& path) {
  try {
    loadGltf(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

json readJson(const std::string& path) { return json::parse(test::readFileBytes(path)); }
void writeJson(const std::string& path, const json& j) { std::ofstream(path) << j.dump(1); }

struct SceneCopy {
  std::string root, scene, gltf, bin, outside;
  SceneCopy() {
    root = test::makeTempDir("links");
    scene = root + "/scene";
    outside = root + "/outside";
    fs::create_directories(scene);
    fs::create_directories(outside);
    fs::copy(test::dataDir() + "/cornell-box", scene, fs::copy_options::recursive);
    gltf = scene + "/cornell-box.gltf";
    bin = scene + "/cornell-box.bin";
  }
};

TEST(SceneLinks, ALinkToAFileOutsideTheSceneFolderIsRefused) {
  const SceneCopy s;
  ASSERT_EQ(loadError(s.gltf), "");
  fs::rename(s.bin, s.outside + "/cornell-box.bin");
  fs::create_symlink(s.outside + "/cornell-box.bin", s.bin);
  const std::string e = loadError(s.gltf);
  EXPECT_NE(e.find(s.gltf + ": buffer 0 URI 'cornell-box.bin' resolves to "), std::string::npos) << e;
  EXPECT_NE(e.find("outside the scene's folder"), std::string::npos) << e;
  // A relative link that climbs out is the same.
  fs::remove(s.bin);
  fs::create_symlink("../outside/cornell-box.bin", s.bin);
  EXPECT_NE(loadError(s.gltf).find("outside the scene's folder"), std::string::npos);
}

TEST(SceneLinks, ALinkToAFileInsideTheSceneFolderLoads) {
  const SceneCopy s;
  fs::create_directories(s.scene + "/data");
  fs::rename(s.bin, s.scene + "/data/real.bin");
  fs::create_symlink("data/real.bin", s.bin);
  EXPECT_EQ(loadError(s.gltf), "");
  EXPECT_GT(loadGltf(s.gltf).triangleCount(), 0u);
}

TEST(SceneLinks, ALinkedFolderOutsideIsRefused) {
  const SceneCopy s;
  fs::rename(s.bin, s.outside + "/cornell-box.bin");
  fs::create_directory_symlink(s.outside, s.scene + "/sub");
  json j = readJson(s.gltf);
  j["buffers"][0]["uri"] = "sub/cornell-box.bin";
  writeJson(s.gltf, j);
  EXPECT_NE(loadError(s.gltf).find("outside the scene's folder"), std::string::npos) << loadError(s.gltf);
}

TEST(SceneLinks, AnImageLinkedOutsideIsRefused) {
  const SceneCopy s;
  std::ofstream(s.outside + "/secret.png") << "not read";
  fs::create_symlink(s.outside + "/secret.png", s.scene + "/tex.png");
  json j = readJson(s.gltf);
  j["images"] = json::array({{{"uri", "tex.png"}}});
  writeJson(s.gltf, j);
  const std::string e = loadError(s.gltf);
  EXPECT_NE(e.find("image 0 URI 'tex.png' resolves to " + fs::canonical(s.outside).string() + "/secret.png"),
            std::string::npos)
      << e;
}

TEST(SceneLinks, AGltfThatIsALinkHasItsFilesBesideItsTarget) {
  const SceneCopy s;
  const std::string link = s.outside + "/linked.gltf";
  fs::create_symlink(s.gltf, link);
  EXPECT_EQ(loadError(link), "");
}

TEST(SceneLinks, ADataUriOfTheWrongLengthIsNotQuotedWhole) {
  const std::string dir = test::makeTempDir("links");
  json j = readJson(test::dataDir() + "/cornell-box/cornell-box.gltf");
  const std::string payload(4 << 20, 'A');  // 3 MiB of zeros in base64, declared as fewer bytes
  j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + payload;
  writeJson(dir + "/big-uri.gltf", j);
  const std::string e = loadError(dir + "/big-uri.gltf");
  ASSERT_FALSE(e.empty());
  EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
  EXPECT_NE(e.find("data:application/octet-stream;base64,AAAA"), std::string::npos) << e.substr(0, 400);
  EXPECT_NE(e.find("(" + std::to_string(payload.size() + 37) + " characters)"), std::string::npos) << e.substr(0, 400);
}

}  // namespace
}  // namespace rsmref
