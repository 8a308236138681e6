// glTF loader: small files written by the test itself (JSON + base64 buffers), so every value is known analytically.
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>

#include "common/core/color.h"
#include "common/core/error.h"
#include "common/scene/gltf_loader.h"
#include "tests/support.h"

namespace rsmref {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string base64(const std::vector<unsigned char>& data) {
  return OIIO::Strutil::base64_encode(OIIO::string_view(reinterpret_cast<const char*>(data.data()), data.size()));
}

// Builds a glTF document with one binary buffer; accessors are appended tightly packed.
struct GltfBuilder {
  json doc;
  std::vector<unsigned char> bin;

  GltfBuilder() {
    doc["asset"] = {{"version", "2.0"}};
    doc["scene"] = 0;
    doc["scenes"] = json::array({json{{"nodes", json::array()}}});
    doc["nodes"] = json::array();
    doc["meshes"] = json::array();
    doc["accessors"] = json::array();
    doc["bufferViews"] = json::array();
  }
  template <class T>
  int accessor(const std::vector<T>& values, int componentType, const char* type, int count, bool normalized = false) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t offset = bin.size();
    const unsigned char* p = reinterpret_cast<const unsigned char*>(values.data());
    bin.insert(bin.end(), p, p + values.size() * sizeof(T));
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(T)}});
    json a = {{"bufferView", doc["bufferViews"].size() - 1},
              {"componentType", componentType},
              {"count", count},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    doc["accessors"].push_back(a);
    return static_cast<int>(doc["accessors"].size() - 1);
  }
  int vec3(const std::vector<float>& v) { return accessor(v, 5126, "VEC3", static_cast<int>(v.size() / 3)); }
  int vec2(const std::vector<float>& v) { return accessor(v, 5126, "VEC2", static_cast<int>(v.size() / 2)); }
  // A mesh with one primitive; returns the mesh index.
  int mesh(json attributes, int indices = -1, int material = -1, int mode = -1) {
    json prim = {{"attributes", attributes}};
    if (indices >= 0) prim["indices"] = indices;
    if (material >= 0) prim["material"] = material;
    if (mode >= 0) prim["mode"] = mode;
    doc["meshes"].push_back({{"primitives", json::array({prim})}});
    return static_cast<int>(doc["meshes"].size() - 1);
  }
  int node(json n, bool root = true) {
    doc["nodes"].push_back(n);
    const int i = static_cast<int>(doc["nodes"].size() - 1);
    if (root) doc["scenes"][0]["nodes"].push_back(i);
    return i;
  }
  std::string write(const std::string& dir, const std::string& name = "scene.gltf") {
    json d = doc;
    d["buffers"] =
        json::array({{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
    const std::string path = dir + "/" + name;
    std::ofstream(path) << d.dump(1);
    return path;
  }
};

// One triangle in the z = 0 plane, counter-clockwise seen from +z.
const std::vector<float> kTriangle = {0, 0, 0, 1, 0, 0, 0, 1, 0};

glm::vec3 faceNormal(const Scene& s, size_t t) {
  const glm::vec3 a = s.positions[s.indices[3 * t]], b = s.positions[s.indices[3 * t + 1]],
                  c = s.positions[s.indices[3 * t + 2]];
  return glm::normalize(glm::cross(b - a, c - a));
}

void expectVec(const glm::vec3& got, const glm::vec3& want, float tol = 1e-5f) {
  EXPECT_NEAR(got.x, want.x, tol);
  EXPECT_NEAR(got.y, want.y, tol);
  EXPECT_NEAR(got.z, want.z, tol);
}

// Corners stored once per triangle are welded where position, normal and uv are the same bits, and only there:
// every corner still reads the attributes the file gave it.
TEST(SceneGltf, CornersWithTheSameBitsAreWeldedAndOnlyThose) {
  // Two triangles sharing an edge, non-indexed (six corners); corner 5 copies corner 2 except for a normal tilted
  // by 1e-6 in x, and corner 4 copies corner 1 but its uv differs in the last bit.
  const float u1 = 1.0f, u1next = std::nextafter(1.0f, 2.0f);
  auto twoTriangles = [](float corner4U) {
    GltfBuilder b;
    const int pos = b.vec3({0, 0, 0, 1, 0, 0, 0, 1, 0, /**/ 1, 1, 0, 1, 0, 0, 0, 1, 0});
    const int nrm = b.vec3({0, 0, 1, 0, 0, 1, 0, 0, 1, /**/ 0, 0, 1, 0, 0, 1, 1e-6f, 0, 1});
    const int uv = b.vec2({0, 0, 1, 0, 0, 1, /**/ 1, 1, corner4U, 0, 0, 1});
    b.node({{"mesh", b.mesh({{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}})}});
    return loadGltf(b.write(test::makeTempDir("gltf")));
  };
  const Scene scene = twoTriangles(u1next);
  ASSERT_EQ(scene.triangleCount(), 2u);
  EXPECT_EQ(scene.positions.size(), 6u) << "near-duplicates must stay apart";
  const Scene welded = twoTriangles(u1);  // corner 4 an exact copy of corner 1: welded
  ASSERT_EQ(welded.triangleCount(), 2u);
  EXPECT_EQ(welded.positions.size(), 5u);
  EXPECT_EQ(welded.indices[4], welded.indices[1]);
  EXPECT_NE(welded.indices[5], welded.indices[2]);  // the tilted normal
  const float uvs[6][2] = {{0, 0}, {u1, 0}, {0, 1}, {1, 1}, {u1, 0}, {0, 1}};
  for (int c = 0; c < 6; ++c) {
    const uint32_t v = welded.indices[c];
    EXPECT_EQ(welded.texcoords[v].x, uvs[c][0]) << c;
    EXPECT_EQ(welded.texcoords[v].y, uvs[c][1]) << c;
    EXPECT_EQ(welded.normals[v].x != 0.0f, c == 5) << c;
  }
}

TEST(SceneGltf, TrsTransformAppliesScaleThenRotationThenTranslation) {
  GltfBuilder b;
  const int pos = b.vec3(kTriangle), nrm = b.vec3({0, 0, 1, 0, 0, 1, 0, 0, 1});
  const int m = b.mesh({{"POSITION", pos}, {"NORMAL", nrm}});
  const double s = std::sqrt(0.5);
  b.node({{"mesh", m}, {"translation", {1, 2, 3}}, {"rotation", {0, s, 0, s}}, {"scale", {2, 2, 2}}});  // 90° about +Y
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 1u);
  // R_y(90°) maps x -> -z and z -> x.
  expectVec(scene.positions[0], {1, 2, 3});
  expectVec(scene.positions[1], {1, 2, 1});  // (1,0,0) * 2 -> (0,0,-2) + t
  expectVec(scene.positions[2], {1, 4, 3});  // (0,1,0) * 2 -> (0,2,0) + t
  for (int v = 0; v < 3; ++v) expectVec(scene.normals[v], {1, 0, 0});
  expectVec(scene.bounds.lower, {1, 2, 1});
  expectVec(scene.bounds.upper, {1, 4, 3});
}

TEST(SceneGltf, NestedMatrixAndTrsComposeParentTimesChild) {
  GltfBuilder b;
  const int m = b.mesh({{"POSITION", b.vec3(kTriangle)}});
  // Parent: column-major matrix rotating 90° about +Z (x -> y) and translating by (10, 0, 0).
  const int child = b.node({{"mesh", m}, {"translation", {1, 0, 0}}}, false);
  b.node({{"matrix", {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 10, 0, 0, 1}}, {"children", {child}}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 1u);
  // world = parent * child: the child's (1,0,0) offset is rotated into +y.
  expectVec(scene.positions[scene.indices[0]], {10, 1, 0});
  expectVec(scene.positions[scene.indices[1]], {10, 2, 0});
  expectVec(scene.positions[scene.indices[2]], {9, 1, 0});
}

TEST(SceneGltf, NormalsUseTheInverseTranspose) {
  GltfBuilder b;
  // A triangle in the plane x + y = 1 (normal (1,1,0)/√2), with that normal given per vertex.
  const float r = std::sqrt(0.5f);
  const int pos = b.vec3({1, 0, 0, 0, 1, 0, 1, 0, 1});
  const int nrm = b.vec3({r, r, 0, r, r, 0, r, r, 0});
  b.node({{"mesh", b.mesh({{"POSITION", pos}, {"NORMAL", nrm}})}, {"scale", {2, 1, 1}}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 1u);
  // diag(2,1,1)^-T = diag(1/2,1,1): n ∝ (0.5, 1, 0); the scaled plane x/2 + y = 1 has exactly that normal.
  const glm::vec3 want = glm::normalize(glm::vec3(0.5f, 1.0f, 0.0f));
  for (int v = 0; v < 3; ++v) expectVec(scene.normals[v], want);
  const glm::vec3 geometric = faceNormal(scene, 0);
  EXPECT_NEAR(std::abs(glm::dot(geometric, want)), 1.0f, 1e-5f);
}

TEST(SceneGltf, NegativeScaleFlipsTheWindingBack) {
  GltfBuilder b;
  const int pos = b.vec3(kTriangle), nrm = b.vec3({0, 0, 1, 0, 0, 1, 0, 0, 1});
  const int m = b.mesh({{"POSITION", pos}, {"NORMAL", nrm}});
  b.node({{"mesh", m}, {"scale", {-1, 1, 1}}});
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}, {"scale", {1, 1, -1}}, {"translation", {0, 0, 5}}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 2u);
  // Mirroring in x keeps the +z facing: the winding (cross product in index order) must agree with the normal.
  expectVec(faceNormal(scene, 0), {0, 0, 1});
  expectVec(scene.normals[scene.indices[0]], {0, 0, 1});
  // Mirroring in z turns the triangle to face -z; computed normals follow the (flipped) winding.
  expectVec(faceNormal(scene, 1), {0, 0, -1});
  expectVec(scene.normals[scene.indices[3]], {0, 0, -1});
}

TEST(SceneGltf, IndexTypesAndNonIndexedGiveTheSameTriangles) {
  // A unit quad as two triangles.
  const std::vector<float> quad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3};
  GltfBuilder b;
  const int p8 = b.vec3(quad), p16 = b.vec3(quad), p32 = b.vec3(quad);
  const int i8 = b.accessor(std::vector<uint8_t>(idx.begin(), idx.end()), 5121, "SCALAR", 6);
  const int i16 = b.accessor(std::vector<uint16_t>(idx.begin(), idx.end()), 5123, "SCALAR", 6);
  const int i32 = b.accessor(idx, 5125, "SCALAR", 6);
  std::vector<float> flat;
  for (uint32_t i : idx) flat.insert(flat.end(), {quad[3 * i], quad[3 * i + 1], quad[3 * i + 2]});
  const int pFlat = b.vec3(flat);
  b.node({{"mesh", b.mesh({{"POSITION", p8}}, i8)}});
  b.node({{"mesh", b.mesh({{"POSITION", p16}}, i16)}});
  b.node({{"mesh", b.mesh({{"POSITION", p32}}, i32)}});
  b.node({{"mesh", b.mesh({{"POSITION", pFlat}})}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 8u);
  for (size_t mesh = 1; mesh < 4; ++mesh)
    for (size_t t = 0; t < 2; ++t)
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(scene.positions[scene.indices[3 * (2 * mesh + t) + k]], scene.positions[scene.indices[3 * t + k]]);
  // Area: 4 quads of area 1.
  double area = 0;
  for (size_t t = 0; t < scene.triangleCount(); ++t) {
    const glm::vec3 a = scene.positions[scene.indices[3 * t]], bb = scene.positions[scene.indices[3 * t + 1]],
                    c = scene.positions[scene.indices[3 * t + 2]];
    area += 0.5 * glm::length(glm::cross(bb - a, c - a));
  }
  EXPECT_NEAR(area, 4.0, 1e-6);
}

TEST(SceneGltf, MissingNormalsAreFlatFaceNormals) {
  GltfBuilder b;
  // Two triangles sharing an edge, folded 90° along it: smooth normals would blend, flat ones must not.
  const int pos = b.vec3({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -1});
  const int idx = b.accessor(std::vector<uint16_t>{0, 1, 2, 0, 3, 1}, 5123, "SCALAR", 6);
  b.node({{"mesh", b.mesh({{"POSITION", pos}}, idx)}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.triangleCount(), 2u);
  EXPECT_EQ(scene.positions.size(), 6u);  // un-welded: three vertices per triangle
  for (int k = 0; k < 3; ++k) expectVec(scene.normals[scene.indices[k]], {0, 0, 1});
  // (0,0,0), (0,0,-1), (1,0,0): counter-clockwise seen from -y.
  for (int k = 3; k < 6; ++k) expectVec(scene.normals[scene.indices[k]], {0, -1, 0});
}

TEST(SceneGltf, SrgbEotfIsTheExactPiecewiseCurve) {
  EXPECT_DOUBLE_EQ(srgbToLinear(0.0), 0.0);
  EXPECT_DOUBLE_EQ(srgbToLinear(1.0), 1.0);
  EXPECT_DOUBLE_EQ(srgbToLinear(0.04045), 0.04045 / 12.92);
  EXPECT_NEAR(srgbToLinear(0.5), 0.214041140, 1e-9);
  EXPECT_NEAR(srgbToLinear(128 / 255.0), 0.215860500, 1e-9);
  // Continuous at the joint (to the precision of the standard's constants).
  EXPECT_NEAR(srgbToLinear(0.04045 + 1e-12), 0.04045 / 12.92, 1e-7);
}

std::string writePng(const std::string& path, int w, int h, int nc, const std::vector<uint8_t>& px) {
  auto out = OIIO::ImageOutput::create(path);
  OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:UnassociatedAlpha", 1);
  EXPECT_TRUE(out && out->open(path, spec));
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
  return path;
}

TEST(SceneGltf, BaseColorTextureIsDecodedFromSrgbWithAlphaAndWrapModes) {
  const std::string dir = test::makeTempDir("gltf");
  fs::create_directories(dir + "/tex");
  // 4 x 1 RGBA: code values 0, 10, 128, 255 in R; G = 255 - R; B = 64; A = 0, 77, 128, 255.
  writePng(dir + "/tex/albedo.png", 4, 1, 4, {0, 255, 64, 0, 10, 245, 64, 77, 128, 127, 64, 128, 255, 0, 64, 255});
  GltfBuilder b;
  const int pos = b.vec3(kTriangle), uv = b.vec2({0, 0, 1, 0, 0, 1});
  b.doc["images"] = {{{"uri", "tex/albedo.png"}}};
  b.doc["samplers"] = {{{"wrapS", 33071}, {"wrapT", 33648}}};
  b.doc["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.doc["materials"] = {{{"name", "masked"},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {0.5, 1, 1, 1}},
                           {"baseColorTexture", {{"index", 0}}},
                           {"metallicFactor", 0.3},
                           {"roughnessFactor", 0.7}}},
                         {"alphaMode", "MASK"},
                         {"alphaCutoff", 0.3},
                         {"doubleSided", true}}};
  b.node({{"mesh", b.mesh({{"POSITION", pos}, {"TEXCOORD_0", uv}}, -1, 0)}});
  const Scene scene = loadGltf(b.write(dir));
  ASSERT_EQ(scene.materials.size(), 1u);
  const Material& m = scene.materials[0];
  EXPECT_EQ(m.name, "masked");
  EXPECT_EQ(m.alphaMode, AlphaMode::Mask);
  EXPECT_FLOAT_EQ(m.alphaCutoff, 0.3f);
  EXPECT_TRUE(m.doubleSided);
  EXPECT_FLOAT_EQ(m.baseColorFactor.x, 0.5f);
  ASSERT_EQ(m.baseColorTexture, 0);
  const Texture& t = scene.textures[0];
  ASSERT_EQ(t.width, 4);
  ASSERT_EQ(t.height, 1);
  EXPECT_EQ(t.wrapS, WrapMode::ClampToEdge);
  EXPECT_EQ(t.wrapT, WrapMode::MirroredRepeat);
  const int codes[4] = {0, 10, 128, 255}, alphas[4] = {0, 77, 128, 255};
  for (int i = 0; i < 4; ++i) {
    EXPECT_FLOAT_EQ(t.texels[i].r, static_cast<float>(srgbToLinear(codes[i] / 255.0))) << i;
    EXPECT_FLOAT_EQ(t.texels[i].g, static_cast<float>(srgbToLinear((255 - codes[i]) / 255.0))) << i;
    EXPECT_FLOAT_EQ(t.texels[i].b, static_cast<float>(srgbToLinear(64 / 255.0))) << i;
    EXPECT_FLOAT_EQ(t.texels[i].a, alphas[i] / 255.0f) << i;  // alpha is linear
  }
  EXPECT_NEAR(t.texels[1].r, 0.0030352698, 1e-8);  // linear segment: (10/255)/12.92
  // baseColor = factor x texture, at the centre of texel 2.
  const glm::vec4 c = scene.baseColor(0, {2.5f / 4, 0.5f});
  EXPECT_FLOAT_EQ(c.r, 0.5f * t.texels[2].r);
  EXPECT_FLOAT_EQ(c.a, t.texels[2].a);
}

// 8-bit textures keep their code values for sampling (a quarter of the bytes); the filtered colour must be the
// one the float texels give, bit for bit, for RGB, RGBA and grey-alpha images and every wrap mode.
TEST(SceneGltf, EightBitTexturesSampleTheirCodeValuesToTheSameBitsAsTheirFloats) {
  const std::string dir = test::makeTempDir("gltf");
  fs::create_directories(dir + "/tex");
  const int w = 7, h = 5;
  uint32_t state = 12345u;
  auto next = [&] { return static_cast<uint8_t>((state = state * 1664525u + 1013904223u) >> 24); };
  const int channels[3] = {3, 4, 2};
  for (int k = 0; k < 3; ++k) {
    std::vector<uint8_t> px(static_cast<size_t>(w) * h * channels[k]);
    for (uint8_t& v : px) v = next();
    writePng(dir + "/tex/t" + std::to_string(k) + ".png", w, h, channels[k], px);
  }
  GltfBuilder b;
  const int pos = b.vec3(kTriangle), uv = b.vec2({0, 0, 1, 0, 0, 1});
  b.doc["images"] = {{{"uri", "tex/t0.png"}}, {{"uri", "tex/t1.png"}}, {{"uri", "tex/t2.png"}}};
  b.doc["textures"] = {{{"source", 0}}, {{"source", 1}}, {{"source", 2}}};
  nlohmann::json materials = nlohmann::json::array();
  for (int k = 0; k < 3; ++k) materials.push_back({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", k}}}}}});
  b.doc["materials"] = materials;
  for (int k = 0; k < 3; ++k) b.node({{"mesh", b.mesh({{"POSITION", pos}, {"TEXCOORD_0", uv}}, -1, k)}});
  const Scene scene = loadGltf(b.write(dir));
  ASSERT_EQ(scene.textures.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const Texture& t = scene.textures[k];
    ASSERT_EQ(t.codes.size(), t.texels.size()) << "texture " << k << " has no code values";
    for (size_t i = 0; i < t.texels.size(); ++i)
      for (int c = 0; c < 4; ++c)
        ASSERT_EQ(t.fromCode[c][(t.codes[i] >> (8 * c)) & 255u], t.texels[i][c]) << k << " " << i << " " << c;
    if (channels[k] == 3) {
      EXPECT_EQ(t.codes[3] >> 24, 255u);  // opaque
    }
    Texture floats = t;
    floats.codes.clear();
    for (WrapMode mode : {WrapMode::Repeat, WrapMode::ClampToEdge, WrapMode::MirroredRepeat}) {
      Texture a = t, f = floats;
      a.wrapS = a.wrapT = f.wrapS = f.wrapT = mode;
      for (int s = 0; s < 2000; ++s) {
        const glm::vec2 at((next() * 256 + next()) / 16384.0f - 1.5f, (next() * 256 + next()) / 16384.0f - 1.5f);
        const glm::vec4 fromCodes = sampleBilinear(a, at), fromFloats = sampleBilinear(f, at);
        for (int c = 0; c < 4; ++c) ASSERT_EQ(fromCodes[c], fromFloats[c]) << k << " (" << at.x << ", " << at.y << ")";
      }
    }
  }
}

TEST(SceneGltf, BilinearFilteringAndWrapModes) {
  Texture t;
  t.width = 2;
  t.height = 2;
  t.texels = {glm::vec4(0), glm::vec4(1), glm::vec4(2), glm::vec4(3)};  // row 0: 0 1; row 1: 2 3
  auto at = [&](float u, float v) { return sampleBilinear(t, {u, v}).x; };
  EXPECT_FLOAT_EQ(at(0.25f, 0.25f), 0.0f);  // texel centres
  EXPECT_FLOAT_EQ(at(0.75f, 0.75f), 3.0f);
  EXPECT_FLOAT_EQ(at(0.5f, 0.25f), 0.5f);  // halfway between 0 and 1
  EXPECT_FLOAT_EQ(at(0.5f, 0.5f), 1.5f);   // the mean of all four
  EXPECT_FLOAT_EQ(at(0.375f, 0.25f), 0.25f);
  // u = 0 lies halfway between texel 0 and its left neighbour.
  t.wrapS = t.wrapT = WrapMode::Repeat;
  EXPECT_FLOAT_EQ(at(0.0f, 0.25f), 0.5f);  // neighbour wraps to texel 1
  EXPECT_FLOAT_EQ(at(1.25f, 0.25f), at(0.25f, 0.25f));
  EXPECT_FLOAT_EQ(at(-0.75f, 0.75f), at(0.25f, 0.75f));
  t.wrapS = t.wrapT = WrapMode::ClampToEdge;
  EXPECT_FLOAT_EQ(at(0.0f, 0.25f), 0.0f);
  EXPECT_FLOAT_EQ(at(-3.0f, 0.25f), 0.0f);
  EXPECT_FLOAT_EQ(at(5.0f, 0.75f), 3.0f);
  t.wrapS = t.wrapT = WrapMode::MirroredRepeat;
  EXPECT_FLOAT_EQ(at(0.0f, 0.25f), 0.0f);   // texel -1 mirrors to texel 0
  EXPECT_FLOAT_EQ(at(1.25f, 0.25f), 1.0f);  // [1, 2) runs backwards: centre of texel 2 -> texel 1
  EXPECT_FLOAT_EQ(at(1.75f, 0.25f), 0.0f);
}

TEST(SceneGltf, SpotAndDirectionalLightsFromNodes) {
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
  b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
  b.doc["extensions"] = {{"KHR_lights_punctual",
                          {{"lights",
                            {{{"name", "spot"},
                              {"type", "spot"},
                              {"intensity", 5.0},
                              {"color", {1, 0.5, 0.25}},
                              {"spot", {{"innerConeAngle", 0.1}, {"outerConeAngle", 0.5}}}},
                             {{"name", "sun"}, {"type", "directional"}, {"intensity", 3.0}},
                             {{"name", "defaults"}, {"type", "spot"}, {"spot", json::object()}}}}}}};
  const double s = std::sqrt(0.5);
  // Rotation -90° about +X turns the local -Z axis into -Y: the spot points straight down.
  b.node({{"translation", {0, 2, 0}},
          {"rotation", {-s, 0, 0, s}},
          {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  // The sun under a parent rotated +90° about +Y: local -Z turns into -X.
  const int sun = b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}}, false);
  b.node({{"rotation", {0, s, 0, s}}, {"children", {sun}}});
  b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.lights.size(), 3u);
  const Light& spot = scene.lights[0];
  EXPECT_EQ(spot.type, LightType::Spot);
  EXPECT_EQ(spot.name, "spot");
  expectVec(spot.position, {0, 2, 0});
  expectVec(spot.direction, {0, -1, 0});
  EXPECT_FLOAT_EQ(spot.intensity, 5.0f);  // W/sr, read as is
  expectVec(spot.color, {1, 0.5f, 0.25f});
  EXPECT_FLOAT_EQ(spot.innerConeAngle, 0.1f);
  EXPECT_FLOAT_EQ(spot.outerConeAngle, 0.5f);
  const Light& dir = scene.lights[1];
  EXPECT_EQ(dir.type, LightType::Directional);
  expectVec(dir.direction, {-1, 0, 0});
  EXPECT_FLOAT_EQ(dir.intensity, 3.0f);  // W/m²
  const Light& def = scene.lights[2];
  EXPECT_FLOAT_EQ(def.innerConeAngle, 0.0f);  // KHR_lights_punctual defaults
  EXPECT_NEAR(def.outerConeAngle, glm::pi<double>() / 4, 1e-6);
  EXPECT_FLOAT_EQ(def.intensity, 1.0f);
  expectVec(def.direction, {0, 0, -1});
}

// The warnings that mention needle.
std::vector<std::string> warningsWith(const Scene& s, const std::string& needle) {
  std::vector<std::string> hits;
  for (const std::string& w : s.warnings)
    if (w.find(needle) != std::string::npos) hits.push_back(w);
  return hits;
}

// An 8 x 8 checker (code 0 / 255: linear 0 / 1) on the unit square, under a sampler with the given filters.
Scene checkerScene(const std::string& dir, int magFilter, int minFilter = -1) {
  std::vector<uint8_t> px;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) px.push_back((x + y) % 2 ? 255 : 0);
  writePng(dir + "/checker.png", 8, 8, 1, px);
  GltfBuilder b;
  const int pos = b.vec3({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0});
  const int uv = b.vec2({0, 1, 1, 1, 1, 0, 0, 1, 1, 0, 0, 0});
  b.doc["images"] = {{{"uri", "checker.png"}}};
  json sampler = {{"wrapS", 10497}, {"wrapT", 10497}};
  if (magFilter >= 0) sampler["magFilter"] = magFilter;
  if (minFilter >= 0) sampler["minFilter"] = minFilter;
  b.doc["samplers"] = {sampler};
  b.doc["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.node({{"mesh", b.mesh({{"POSITION", pos}, {"TEXCOORD_0", uv}}, -1, 0)}});
  return loadGltf(b.write(dir));
}

// Issue 30: a NEAREST sampler was sampled bilinearly, so every cell edge of a checker took another albedo.
TEST(SceneGltf, NearestSamplersGiveTheTexelUvFallsIn) {
  const std::string dir = test::makeTempDir("gltf-nearest");
  const Scene nearest = checkerScene(dir, 9728);
  ASSERT_EQ(nearest.textures.size(), 1u);
  EXPECT_EQ(nearest.textures[0].filter, TextureFilter::Nearest);
  const Scene linear = checkerScene(dir, 9729);
  EXPECT_EQ(linear.textures[0].filter, TextureFilter::Linear);
  EXPECT_EQ(checkerScene(dir, -1).textures[0].filter, TextureFilter::Linear);         // glTF leaves it to us: LINEAR
  EXPECT_EQ(checkerScene(dir, -1, 9984).textures[0].filter, TextureFilter::Nearest);  // NEAREST_MIPMAP_NEAREST
  const Scene mixed = checkerScene(dir, 9728, 9987);
  EXPECT_EQ(mixed.textures[0].filter, TextureFilter::Nearest);
  EXPECT_EQ(warningsWith(mixed, "samples every lookup with the magFilter").size(), 1u);
  auto cell = [](int i, int j) { return (i + j) % 2 ? 1.0f : 0.0f; };
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i)
      for (float fu : {0.02f, 0.5f, 0.98f})
        for (float fv : {0.02f, 0.5f, 0.98f}) {
          const glm::vec2 uv((i + fu) / 8.0f, (j + fv) / 8.0f);
          EXPECT_EQ(nearest.baseColor(0, uv).x, cell(i, j)) << "cell " << i << ", " << j << " at " << fu << ", " << fv;
          // Bilinear: the centre is the texel, the edges blend in the neighbour (0.02 of a cell from the edge:
          // 0.48 of it).
          if (fu == 0.5f && fv == 0.5f) {
            EXPECT_EQ(linear.baseColor(0, uv).x, cell(i, j));
          }
          if (fu == 0.02f && fv == 0.5f) {
            EXPECT_NEAR(linear.baseColor(0, uv).x, std::abs(cell(i, j) - 0.48f), 1e-5f);
          }
        }
  // The wrap modes apply (REPEAT): u just below 0 is column 7, just above 1 column 0.
  EXPECT_EQ(nearest.baseColor(0, {-0.01f, 0.5f / 8}).x, cell(7, 0));
  EXPECT_EQ(nearest.baseColor(0, {1.01f, 0.5f / 8}).x, cell(0, 0));
  Texture t = nearest.textures[0];
  t.wrapS = WrapMode::ClampToEdge;
  EXPECT_EQ(sampleTexture(t, {-0.5f, 0.5f / 8}).x, cell(0, 0));
  t.wrapS = WrapMode::MirroredRepeat;
  EXPECT_EQ(sampleTexture(t, {-0.01f, 0.5f / 8}).x, cell(0, 0));
  EXPECT_EQ(sampleTexture(t, {1.01f, 0.5f / 8}).x, cell(7, 0));
}

TEST(SceneGltf, PointLightsFromNodesAndUnknownTypesSkippedWithAWarning) {
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
  b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
  b.doc["extensions"] = {{"KHR_lights_punctual",
                          {{"lights",
                            {{{"name", "bulb"}, {"type", "point"}, {"intensity", 2.5}, {"color", {1, 0.8, 0.6}}},
                             {{"name", "panel"}, {"type", "area"}, {"intensity", 9.0}},
                             {{"name", "lamp"}, {"type", "point"}, {"range", 4.0}},
                             {{"type", "point"}, {"intensity", 0.0}}}}}}};
  // The bulb under a parent translated by (1, 2, 3), rotated +90° about +Y and scaled by 2: its local offset
  // (1, 0, 0) lands at (1, 2, 3) + R(2, 0, 0) = (1, 2, 1).
  const double s = std::sqrt(0.5);
  const int bulb =
      b.node({{"translation", {1, 0, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}, false);
  b.node({{"translation", {1, 2, 3}}, {"rotation", {0, s, 0, s}}, {"scale", {2, 2, 2}}, {"children", {bulb}}});
  b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  b.node({{"translation", {0, 1.5, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}});
  b.node({{"translation", {-1, 0.5, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 3}}}}}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.lights.size(), 3u);  // the area light is skipped
  const Light& p = scene.lights[0];
  EXPECT_EQ(p.type, LightType::Point);
  EXPECT_EQ(p.name, "bulb");
  expectVec(p.position, {1, 2, 1});
  EXPECT_FLOAT_EQ(p.intensity, 2.5f);  // W/sr, read as for a spot (glTF's candela)
  expectVec(p.color, {1, 0.8f, 0.6f});
  const Light& lamp = scene.lights[1];
  EXPECT_EQ(lamp.name, "lamp");
  EXPECT_EQ(lamp.type, LightType::Point);
  expectVec(lamp.position, {0, 1.5f, 0});
  EXPECT_FLOAT_EQ(lamp.intensity, 1.0f);  // KHR_lights_punctual default
  expectVec(lamp.color, {1, 1, 1});
  EXPECT_EQ(scene.lights[2].name, "light3");  // unnamed: named after its index in the file
  EXPECT_FLOAT_EQ(scene.lights[2].intensity, 0.0f);
  expectVec(scene.lights[2].position, {-1, 0.5f, 0});
  // One warning each, naming the light: the unknown type and the ignored range.
  const std::vector<std::string> area = warningsWith(scene, "'area'");
  ASSERT_EQ(area.size(), 1u) << testing::PrintToString(scene.warnings);
  EXPECT_EQ(area[0],
            "light 1 'panel': type 'area' is not a KHR_lights_punctual type (spot, directional, point): skipped");
  const std::vector<std::string> range = warningsWith(scene, "range");
  ASSERT_EQ(range.size(), 1u) << testing::PrintToString(scene.warnings);
  EXPECT_EQ(range[0].rfind("light 2 'lamp': range is ignored", 0), 0u) << range[0];
  EXPECT_EQ(scene.warnings.size(), 2u) << testing::PrintToString(scene.warnings);
}

TEST(SceneGltf, APointLightWithBadValuesIsAnErrorNamingTheLight) {
  auto loadWith = [](const json& light) {
    GltfBuilder b;
    b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
    b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
    b.doc["extensions"] = {{"KHR_lights_punctual", {{"lights", {light}}}}};
    b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    const std::string path = b.write(test::makeTempDir("gltf"));
    return test::errorOf([&] { loadGltf(path); });
  };
  const std::string negative = loadWith({{"name", "bulb"}, {"type", "point"}, {"intensity", -1.0}});
  EXPECT_NE(negative.find("light 0 'bulb': intensity must be finite and >= 0"), std::string::npos) << negative;
  const std::string colour = loadWith({{"name", "bulb"}, {"type", "point"}, {"color", {1, -0.5, 1}}});
  EXPECT_NE(colour.find("light 0 'bulb': color must be finite and >= 0"), std::string::npos) << colour;
  EXPECT_EQ(loadWith({{"name", "bulb"}, {"type", "point"}}), "");
}

// A zero scale loses a node's −Z: a spot has no direction then (an error), a point light needs none and keeps its
// position.
TEST(SceneGltf, APointLightNeedsNoDirectionButASpotDoes) {
  auto load = [](const std::string& type, Scene* out) {
    GltfBuilder b;
    b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
    b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
    json light = {{"name", "l"}, {"type", type}};
    if (type == "spot") light["spot"] = json::object();
    b.doc["extensions"] = {{"KHR_lights_punctual", {{"lights", {light}}}}};
    b.node({{"translation", {0.5, 2, -1}},
            {"scale", {0, 0, 0}},
            {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    const std::string path = b.write(test::makeTempDir("gltf"));
    return test::errorOf([&] { *out = loadGltf(path); });
  };
  Scene scene;
  EXPECT_EQ(load("point", &scene), "");
  ASSERT_EQ(scene.lights.size(), 1u);
  expectVec(scene.lights[0].position, {0.5f, 2, -1});
  const std::string spot = load("spot", &scene);
  EXPECT_NE(spot.find("the light's transform is singular"), std::string::npos) << spot;
}

TEST(SceneGltf, PerspectiveCameraFromNode) {
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
  b.doc["cameras"] = {{{"name", "cam"},
                       {"type", "perspective"},
                       {"perspective", {{"yfov", 0.6}, {"aspectRatio", 2.0}, {"znear", 0.1}, {"zfar", 50.0}}}}};
  const double s = std::sqrt(0.5);
  b.node({{"camera", 0}, {"translation", {3, 4, 5}}, {"rotation", {0, s, 0, s}}});  // looks down -X
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  ASSERT_EQ(scene.cameras.size(), 1u);
  const Camera& c = scene.cameras[0];
  EXPECT_EQ(c.name, "cam");
  expectVec(c.eye, {3, 4, 5});
  expectVec(glm::normalize(c.target - c.eye), {-1, 0, 0});
  expectVec(c.up, {0, 1, 0});
  EXPECT_FLOAT_EQ(c.yfov, 0.6f);
  EXPECT_EQ(c.width, 512);
  EXPECT_EQ(c.height, 256);
  EXPECT_FLOAT_EQ(c.znear, 0.1f);
  EXPECT_FLOAT_EQ(c.zfar, 50.0f);
}

TEST(SceneGltf, GlbAndExternalBufferLoadTheSameGeometry) {
  const std::string dir = test::makeTempDir("gltf");
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}, {"translation", {0, 0, 7}}});
  // External .bin next to the .gltf.
  json ext = b.doc;
  ext["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "geometry.bin"}}};
  std::ofstream(dir + "/ext.gltf") << ext.dump();
  std::ofstream(dir + "/geometry.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(b.bin.data()), b.bin.size());
  // The same as a .glb.
  json g = b.doc;
  g["buffers"] = {{{"byteLength", b.bin.size()}}};
  std::string js = g.dump();
  while (js.size() % 4) js += ' ';
  std::vector<unsigned char> bin = b.bin;
  while (bin.size() % 4) bin.push_back(0);
  auto u32 = [](std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  std::string glb = "glTF";
  u32(glb, 2);
  u32(glb, static_cast<uint32_t>(12 + 8 + js.size() + 8 + bin.size()));
  u32(glb, static_cast<uint32_t>(js.size()));
  u32(glb, 0x4E4F534A);
  glb += js;
  u32(glb, static_cast<uint32_t>(bin.size()));
  u32(glb, 0x004E4942);
  glb.append(reinterpret_cast<const char*>(bin.data()), bin.size());
  std::ofstream(dir + "/scene.glb", std::ios::binary) << glb;

  const Scene a = loadGltf(dir + "/ext.gltf"), c = loadGltf(dir + "/scene.glb");
  ASSERT_EQ(a.triangleCount(), 1u);
  ASSERT_EQ(c.triangleCount(), 1u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(a.positions[a.indices[k]], c.positions[c.indices[k]]);
  expectVec(a.positions[a.indices[0]], {0, 0, 7});
  // Removing the .bin is a clear error naming it.
  fs::remove(dir + "/geometry.bin");
  try {
    loadGltf(dir + "/ext.gltf");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("geometry.bin"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

TEST(SceneGltf, NonTriangleModesAreSkippedWithAWarning) {
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}}, -1, -1, 1)}});  // LINES
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}}, -1, -1, 4)}});
  const Scene scene = loadGltf(b.write(test::makeTempDir("gltf")));
  EXPECT_EQ(scene.triangleCount(), 1u);
  ASSERT_FALSE(scene.warnings.empty());
  bool found = false;
  for (const auto& w : scene.warnings) found = found || w.find("LINES") != std::string::npos;
  EXPECT_TRUE(found);
  // The primitive had no material: the default (white, opaque, single-sided) is added.
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_EQ(scene.materials[0].baseColorFactor, glm::vec4(1.0f));
  EXPECT_FALSE(scene.materials[0].doubleSided);
}

TEST(SceneGltf, BudgetsNameTheLimit) {
  GltfBuilder b;
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
  b.node({{"mesh", b.mesh({{"POSITION", b.vec3(kTriangle)}})}});
  const std::string path = b.write(test::makeTempDir("gltf"));
  LoadLimits limits;
  limits.maxTriangles = 1;
  try {
    loadGltf(path, limits);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--max-triangles"), std::string::npos) << e.what();
  }
  limits.maxTriangles = 2;
  EXPECT_EQ(loadGltf(path, limits).triangleCount(), 2u);
}

TEST(SceneGltf, NormalizedTexcoordsSparseAccessorsAndPercentEncodedUris) {
  const std::string dir = test::makeTempDir("gltf");
  writePng(dir + "/my tex.png", 1, 1, 3, {255, 0, 0});
  GltfBuilder b;
  const int pos = b.vec3(kTriangle);
  const int uv8 = b.accessor(std::vector<uint8_t>{0, 0, 255, 0, 0, 51, 0, 0}, 5121, "VEC2", 3, true);
  const int uv16 = b.accessor(std::vector<uint16_t>{0, 0, 65535, 0, 0, 13107}, 5123, "VEC2", 3, true);
  // Sparse: POSITION of the second node replaces vertex 2 with (0, 4, 0).
  const int sparsePos = b.vec3(kTriangle);
  b.bin.resize((b.bin.size() + 3) / 4 * 4);
  const size_t sparseOffset = b.bin.size();
  const uint16_t sparseIndex = 2;
  const float sparseValue[3] = {0, 4, 0};
  b.bin.insert(b.bin.end(), reinterpret_cast<const unsigned char*>(&sparseIndex),
               reinterpret_cast<const unsigned char*>(&sparseIndex) + 2);
  b.bin.resize(b.bin.size() + 2);
  b.bin.insert(b.bin.end(), reinterpret_cast<const unsigned char*>(sparseValue),
               reinterpret_cast<const unsigned char*>(sparseValue) + 12);
  b.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", sparseOffset}, {"byteLength", 2}});
  b.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", sparseOffset + 4}, {"byteLength", 12}});
  const size_t nViews = b.doc["bufferViews"].size();
  b.doc["accessors"][sparsePos]["sparse"] = {{"count", 1},
                                             {"indices", {{"bufferView", nViews - 2}, {"componentType", 5123}}},
                                             {"values", {{"bufferView", nViews - 1}}}};
  b.doc["images"] = {{{"uri", "my%20tex.png"}}};
  b.doc["textures"] = {{{"source", 0}}};
  b.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.node({{"mesh", b.mesh({{"POSITION", pos}, {"TEXCOORD_0", uv8}}, -1, 0)}});
  b.node({{"mesh", b.mesh({{"POSITION", sparsePos}, {"TEXCOORD_0", uv16}}, -1, 0)}});
  const Scene scene = loadGltf(b.write(dir));
  ASSERT_EQ(scene.triangleCount(), 2u);
  EXPECT_FLOAT_EQ(scene.texcoords[scene.indices[1]].x, 1.0f);
  EXPECT_FLOAT_EQ(scene.texcoords[scene.indices[2]].y, 0.2f);  // 51 / 255
  EXPECT_FLOAT_EQ(scene.texcoords[scene.indices[5]].y, 0.2f);  // 13107 / 65535
  expectVec(scene.positions[scene.indices[5]], {0, 4, 0});
  expectVec(scene.positions[scene.indices[4]], {1, 0, 0});
  ASSERT_EQ(scene.textures.size(), 1u);  // "my%20tex.png" names the file "my tex.png"
  EXPECT_FLOAT_EQ(scene.textures[0].texels[0].r, 1.0f);
  EXPECT_FLOAT_EQ(scene.textures[0].texels[0].g, 0.0f);
}

// The same cases as tests/test_cli_bad_inputs.cpp, in-process (fast, and where a sanitizer build sees them).
TEST(SceneGltf, MalformedFilesThrowOneLineInputErrorsNamingTheFile) {
  const std::string dir = test::dataDir() + "/bad";
  std::ifstream f(dir + "/expected.json");
  ASSERT_TRUE(f) << "data/bad/expected.json is missing";
  const json expected = json::parse(f);
  for (const auto& [name, e] : expected.items()) {
    const std::string path = dir + "/" + name, expect = e.get<std::string>();
    try {
      const Scene s = loadGltf(path);
      EXPECT_EQ(expect, "ok") << name << " loaded";
      for (uint32_t i : s.indices) ASSERT_LT(i, s.positions.size()) << name;
    } catch (const InputError& err) {
      EXPECT_NE(expect, "ok") << name << ": " << err.what();
      EXPECT_EQ(err.file(), path);
      EXPECT_EQ(std::string(err.what()).find('\n'), std::string::npos) << err.what();
      EXPECT_NE(err.problem().find(expect), std::string::npos) << name << ": " << err.what();
    }
  }
  if (!test::sharedDir().empty())
    for (const auto& entry : fs::recursive_directory_iterator(test::sharedDir() + "/bad-inputs")) {
      if (!entry.is_regular_file()) continue;
      try {
        loadGltf(entry.path().string());
      } catch (const InputError& err) {
        EXPECT_EQ(std::string(err.what()).find('\n'), std::string::npos) << err.what();
      }
    }
}

TEST(SceneGltf, SharedScenesHaveTheirPublishedTriangleCounts) {
  RSMREF_REQUIRE_SHARED();
  const std::pair<const char*, size_t> scenes[] = {{"cornell-box-mcguire/gltf/CornellBox-Original.gltf", 36},
                                                   {"cornell-box-measured/gltf/cbox_rgb.gltf", 38},
                                                   {"cornell-box-blender/cornell-box.glb", 1040},
                                                   {"dabrovic-sponza/gltf/sponza.gltf", 66445},
                                                   {"bitterli-dining-room/gltf/dining-room.gltf", 269538},
                                                   {"bitterli-classroom/gltf/classroom.gltf", 103832}};
  for (const auto& [rel, triangles] : scenes) {
    const Scene s = loadGltf(test::sharedDir() + "/scenes/" + rel);
    EXPECT_EQ(s.triangleCount(), triangles) << rel;
    EXPECT_EQ(s.triangleMaterial.size(), triangles) << rel;
    EXPECT_FALSE(s.bounds.empty()) << rel;
    for (const glm::vec3& n : s.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-4f) << rel;
    for (uint32_t i : s.indices) ASSERT_LT(i, s.positions.size()) << rel;
  }
}

}  // namespace
}  // namespace rsmref
