// The GL port samples textures as rsmref does (issue 30): an 8 x 8 checker under a NEAREST sampler gives every
// G-buffer pixel and RSM texel of the port's dump exactly its cell's albedo, 0 or 1 (bilinear filtering, which the
// port's shader did for every sampler, blends the neighbour in along every cell edge), and validate passes it.
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/gl_port_support.h"

namespace rsmref {
namespace {

// A floor [0, 1]² (y = 0, facing up, uv = (x, z)) with the checker, a spot light and a camera above it.
std::string writeCheckerScene(const std::string& dir, int magFilter) {
  std::vector<uint8_t> px;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) px.push_back((x + y) % 2 ? 255 : 0);
  writePng8(dir + "/checker.png", 8, 8, 1, px);
  // Two triangles, counter-clockwise seen from +y: positions then uvs, as floats.
  const float data[] = {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1, 0};
  std::ofstream(dir + "/checker.bin", std::ios::binary).write(reinterpret_cast<const char*>(data), sizeof data);
  using nlohmann::json;
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_lights_punctual"}},
      {"extensions",
       {{"KHR_lights_punctual",
         {{"lights",
           {{{"type", "spot"}, {"intensity", 5.0}, {"spot", {{"innerConeAngle", 0.7}, {"outerConeAngle", 0.7}}}}}}}}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0, 1, 2}}}}},
      {"nodes",
       {{{"mesh", 0}},
        {{"translation", {0.5, 1.0, 0.5}},
         {"rotation", {-0.7071068, 0, 0, 0.7071068}},
         {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}},
        {{"translation", {0.5, 1.2, 0.5}}, {"rotation", {-0.7071068, 0, 0, 0.7071068}}, {"camera", 0}}}},
      {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", 0.7}, {"aspectRatio", 1.0}, {"znear", 0.01}}}}}},
      {"buffers", {{{"uri", "checker.bin"}, {"byteLength", sizeof data}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 72}},
        {{"buffer", 0}, {"byteOffset", 72}, {"byteLength", 48}}}},
      {"accessors",
       {{{"bufferView", 0},
         {"componentType", 5126},
         {"count", 6},
         {"type", "VEC3"},
         {"min", {0, 0, 0}},
         {"max", {1, 0, 1}}},
        {{"bufferView", 1}, {"componentType", 5126}, {"count", 6}, {"type", "VEC2"}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"material", 0}}}}}}},
      {"materials", {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}}},
      {"textures", {{{"source", 0}, {"sampler", 0}}}},
      {"samplers", {{{"magFilter", magFilter}, {"minFilter", magFilter}}}},
      {"images", {{{"uri", "checker.png"}}}}};
  std::ofstream(dir + "/checker.gltf") << doc.dump(1);
  return dir + "/checker.gltf";
}

// Points of an image (P, albedo) off the cell edges whose albedo is not exactly their cell's; counts those checked.
int wrongAlbedos(const Image& im, int& checked) {
  const auto px = im.plane("P.X"), pz = im.plane("P.Z"), albedo = im.plane("albedo.R");
  int wrong = 0;
  checked = 0;
  for (size_t i = 0; i < px.size(); ++i) {
    const float u = px[i] * 8.0f, v = pz[i] * 8.0f;
    if (!(u > 0.0f && v > 0.0f && u < 8.0f && v < 8.0f)) continue;
    if (std::abs(u - std::round(u)) < 0.02f || std::abs(v - std::round(v)) < 0.02f) continue;
    ++checked;
    const int cx = static_cast<int>(u), cy = static_cast<int>(v);
    wrong += albedo[i] != ((cx + cy) % 2 ? 1.0f : 0.0f);
  }
  return wrong;
}

TEST(GlPortTexture, NearestCheckerGivesExactTexelValuesInThePortsBuffers) {
  RSMREF_REQUIRE_GL_PORT();
  const std::string dir = test::makeTempDir("gl-checker");
  const std::string scene = writeCheckerScene(dir, 9728);
  const test::CommandResult r =
      test::runCommand(test::kGl + " " + scene + " --rsm-size 64 --resolution 64x64 --dump " + dir + "/port");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* buffer : {"gbuffer.exr", "rsm.exr"}) {
    int checked = 0;
    const int wrong = wrongAlbedos(readExr(dir + "/port/" + buffer), checked);
    EXPECT_GT(checked, 500) << buffer;
    EXPECT_EQ(wrong, 0) << "of " << checked << " points of the port's " << buffer;
  }
  const test::CommandResult v =
      test::runCommand(test::rsmrefBinary() + " validate --port " + dir + "/port " + scene + " -o " + dir + "/v");
  EXPECT_EQ(v.exitCode, 0) << v.out << v.err;
}

}  // namespace
}  // namespace rsmref
