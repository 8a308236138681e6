// The RSM's and the G-buffer's texture lookups honour the sampler's filter (issue 30): an 8 x 8 checker under a
// NEAREST sampler gives every texel and pixel exactly its cell's albedo, 0 or 1, where bilinear filtering blends
// the neighbour in along every cell edge.
#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/texture_lookup.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

Scene checkerQuad(TextureFilter filter) {
  Scene scene;
  Texture t;
  t.width = t.height = 8;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) t.texels.push_back(glm::vec4(glm::vec3((x + y) % 2 ? 1.0f : 0.0f), 1.0f));
  t.filter = filter;
  scene.textures.push_back(t);
  Material m;
  m.baseColorTexture = 0;
  scene.materials.push_back(m);
  test::addQuad(scene, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});  // uv = (x, y)
  return scene;
}

// How many of the surface points' albedos are not exactly their cell's (points within 1e-3 of a cell edge,
// where the interpolated uv may round across it, are left out); also counts the points checked.
int wrongAlbedos(const std::vector<glm::vec3>& p, const std::vector<glm::vec3>& albedo,
                 const std::vector<uint8_t>& valid, int& checked) {
  int wrong = 0;
  checked = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (!valid[i]) continue;
    const float u = p[i].x * 8.0f, v = p[i].y * 8.0f;
    if (std::abs(u - std::round(u)) < 8e-3f || std::abs(v - std::round(v)) < 8e-3f) continue;
    const int cx = static_cast<int>(std::floor(u)), cy = static_cast<int>(std::floor(v));
    if (cx < 0 || cy < 0 || cx > 7 || cy > 7) continue;
    ++checked;
    wrong += albedo[i].x != ((cx + cy) % 2 ? 1.0f : 0.0f);
  }
  return wrong;
}

TEST(RasterTextureFilter, NearestCheckerGivesExactTexelValuesInTheRsmAndGBuffer) {
  Light light;
  light.type = LightType::Spot;
  light.position = {0.5f, 0.5f, 1.0f};
  light.direction = {0, 0, -1};
  light.outerConeAngle = light.innerConeAngle = 0.7f;
  Camera cam;
  cam.eye = {0.5f, 0.5f, 1.2f};
  cam.target = {0.5f, 0.5f, 0.0f};
  cam.yfov = 0.7f;
  cam.width = cam.height = 96;
  RsmOptions ro;
  ro.size = 96;
  for (TextureFilter filter : {TextureFilter::Nearest, TextureFilter::Linear}) {
    const Scene scene = checkerQuad(filter);
    const Rsm rsm = renderRsm(scene, light, ro);
    const GBuffer g = renderGBuffer(scene, cam, rsm, GBufferOptions{});
    int rsmChecked = 0, gChecked = 0;
    const int rsmWrong = wrongAlbedos(rsm.pWorld, rsm.albedo, rsm.valid, rsmChecked);
    const int gWrong = wrongAlbedos(g.pWorld, g.albedo, g.valid, gChecked);
    ASSERT_GT(rsmChecked, 3000);
    ASSERT_GT(gChecked, 3000);
    if (filter == TextureFilter::Nearest) {
      EXPECT_EQ(rsmWrong, 0) << "of " << rsmChecked << " RSM texels";
      EXPECT_EQ(gWrong, 0) << "of " << gChecked << " G-buffer pixels";
    } else {  // bilinear: every point off a texel centre blends in a neighbour
      EXPECT_GT(rsmWrong, rsmChecked / 2);
      EXPECT_GT(gWrong, gChecked / 2);
    }
  }
}

// The resolves' three-channel lookup (texture::baseColor<3>) is Scene::baseColor's red, green and blue, bit for
// bit: 8-bit code and float textures, both filters, every wrap mode, uvs inside, across and far outside [0, 1],
// a factor that is not 1, and a material without a texture.
TEST(RasterTextureFilter, ThreeChannelBaseColourIsTheFourChannelOnesRgb) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), wide(-3.0f, 4.0f);
  Scene scene;
  for (bool codes : {true, false})
    for (WrapMode wrap : {WrapMode::Repeat, WrapMode::ClampToEdge, WrapMode::MirroredRepeat})
      for (TextureFilter filter : {TextureFilter::Linear, TextureFilter::Nearest}) {
        Texture t;
        t.width = 7;
        t.height = 5;
        t.wrapS = wrap;
        t.wrapT = wrap == WrapMode::Repeat ? WrapMode::MirroredRepeat : WrapMode::Repeat;
        t.filter = filter;
        for (int c = 0; c < 4; ++c)
          for (int k = 0; k < 256; ++k) t.fromCode[c][k] = std::pow(k / 255.0f, 1.0f + 0.3f * c);
        for (int i = 0; i < t.width * t.height; ++i) {
          const uint32_t code = static_cast<uint32_t>(rng());
          t.codes.push_back(code);
          glm::vec4 v;
          for (int c = 0; c < 4; ++c) v[c] = t.fromCode[c][(code >> (8 * c)) & 255u];
          t.texels.push_back(v);
        }
        if (!codes) t.codes.clear();
        Material m;
        m.baseColorFactor = glm::vec4(0.7f, 0.9f, 0.35f, 0.5f);
        m.baseColorTexture = static_cast<int>(scene.textures.size());
        scene.textures.push_back(t);
        scene.materials.push_back(m);
      }
  scene.materials.push_back(Material{});  // no texture: the factor alone
  for (uint32_t tri = 0; tri < scene.materials.size(); ++tri) scene.triangleMaterial.push_back(tri);
  int compared = 0, differ = 0;
  for (uint32_t tri = 0; tri < scene.materials.size(); ++tri)
    for (int k = 0; k < 2000; ++k) {
      const glm::vec2 uv = k % 2 ? glm::vec2(unit(rng), unit(rng)) : glm::vec2(wide(rng), wide(rng));
      const glm::vec3 rgba = glm::vec3(scene.baseColor(tri, uv)), rgb = texture::baseColor<3>(scene, tri, uv);
      differ += std::memcmp(&rgba, &rgb, sizeof rgb) != 0;
      ++compared;
    }
  EXPECT_EQ(differ, 0) << "of " << compared << " lookups";
  // The lookups are not trivial: a texel's blend differs from the texel beside it.
  EXPECT_NE(texture::baseColor<3>(scene, 0, {0.3f, 0.3f}), texture::baseColor<3>(scene, 0, {0.37f, 0.3f}));
}

}  // namespace
}  // namespace rsmref
