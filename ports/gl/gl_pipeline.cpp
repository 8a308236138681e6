#include "ports/gl/gl_pipeline.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "common/contract/buffers_io.h"
#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/post_process.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_geometry.h"
#include "common/raster/rsm_render.h"
#include "common/raster/shadow_density.h"
#include "ports/gl/gl_util.h"
#include "ports/gl/shaders.h"

namespace rsmref::gl {
namespace {

constexpr int kMaxSlots = 32;       // sampling.comp
constexpr int kMaxBlurRadius = 64;  // blur.comp
static_assert(2 * kMaxBlurRadius + 1 == kMaxBlurSize, "the CPU's blur-size limit is what blur.comp holds");

// One vertex of the expanded (non-indexed) triangle list: per-triangle data (the face normal) needs no
// provoking-vertex convention that way.
struct Vertex {
  glm::vec3 position, normal;
  glm::vec2 texcoord;
  glm::vec3 faceNormal;
};

struct DrawRange {
  uint32_t material = 0;
  GLint first = 0;
  GLsizei count = 0;
};

// surface.glsl's wrap codes (the shader filters itself).
int wrapIndex(WrapMode m) {
  switch (m) {
    case WrapMode::ClampToEdge:
      return 1;
    case WrapMode::MirroredRepeat:
      return 2;
    default:
      return 0;
  }
}

void setMat4(const Program& p, const char* name, const glm::mat4& m) {
  glProgramUniformMatrix4fv(p.id(), p.uniform(name), 1, GL_FALSE, glm::value_ptr(m));
}
void setVec3(const Program& p, const char* name, const glm::vec3& v) {
  glProgramUniform3f(p.id(), p.uniform(name), v.x, v.y, v.z);
}
void setFloat(const Program& p, const char* name, float v) { glProgramUniform1f(p.id(), p.uniform(name), v); }
void setInt(const Program& p, const char* name, int v) { glProgramUniform1i(p.id(), p.uniform(name), v); }
void setIVec2(const Program& p, const char* name, int x, int y) { glProgramUniform2i(p.id(), p.uniform(name), x, y); }

void bindTexture(int unit, const Texture& t) { glBindTextureUnit(static_cast<GLuint>(unit), t.id()); }
void bindImage(int unit, const Texture& t) {
  glBindImageTexture(static_cast<GLuint>(unit), t.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, t.format());
}
void dispatch(int width, int height) {
  glDispatchCompute(static_cast<GLuint>((width + 7) / 8), static_cast<GLuint>((height + 7) / 8), 1);
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
}

// A render target read back as its RGB triplets and, when alpha is given, its fourth channel (every target of the
// port packs a triplet and one scalar: position + depth, normal + area, …).
void readRgbAlpha(const Texture& texture, std::vector<glm::vec3>& rgb, std::vector<float>* alpha = nullptr) {
  const std::vector<float> rgba = texture.readRgba();
  const size_t n = rgba.size() / 4;
  rgb.resize(n);
  if (alpha) alpha->resize(n);
  for (size_t i = 0; i < n; ++i) {
    rgb[i] = {rgba[4 * i], rgba[4 * i + 1], rgba[4 * i + 2]};
    if (alpha) (*alpha)[i] = rgba[4 * i + 3];
  }
}

// A mask channel as the buffers' valid flags.
std::vector<uint8_t> nonZero(const std::vector<float>& mask) {
  std::vector<uint8_t> valid(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) valid[i] = mask[i] != 0.0f ? 1 : 0;
  return valid;
}

}  // namespace

struct GlPipeline::State {
  const Scene& scene;
  Camera camera;
  Light light;
  GoldenParams params;
  LightView lightView;
  CameraView cameraView;
  float shadowBias = 0.0f;
  bool rsmRowsBottomUp = false;  // the planted rsm-rows-flipped fault (faults.h)
  int indirectWidth = 0, indirectHeight = 0;
  std::vector<float> solidAngles;  // Δω_p per texel (spot), float of the double value

  GLuint vao = 0;
  std::unique_ptr<Buffer> vertices;
  std::vector<DrawRange> draws;
  std::vector<Texture> materialTextures;

  Program rsmProgram, gbufferProgram, samplingProgram, upsampleProgram, blurProgram, composeProgram;

  Texture solidAngleTable;
  Texture rsmPositionDepth, rsmNormalArea, rsmFluxSolidAngle, rsmAlbedoMask, rsmDepthBuffer;
  Texture gPositionDepth, gAlbedoShadow, gNormalMask, gDepthBuffer;
  Texture indirectIrradianceDepth, indirectNoVisMask;
  Texture upIrradiance, upNoVis, tmpIrradiance, tmpNoVis, blurIrradiance, blurNoVis;
  Texture finalMask, directRadiance, indirectRadiance, directIrradiance;
  std::unique_ptr<Framebuffer> rsmFbo, gbufferFbo;
  TimestampQuery stamps[5];  // before pass 1, after passes 1–4

  State(const Scene& s) : scene(s) {}
  ~State() {
    if (vao) glDeleteVertexArrays(1, &vao);
  }

  void drawScene(const Program& program, bool cullBackFaces, bool yFlipped = true) {
    glBindVertexArray(vao);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    // Clip y is flipped (common.glsl): CW on screen is CCW in the unflipped NDC.
    glFrontFace(yFlipped ? GL_CW : GL_CCW);
    glCullFace(GL_BACK);
    for (const DrawRange& d : draws) {
      const Material& m = scene.materials[d.material];
      if (cullBackFaces && !m.doubleSided)
        glEnable(GL_CULL_FACE);
      else
        glDisable(GL_CULL_FACE);
      glProgramUniform4fv(program.id(), program.uniform("baseColorFactor"), 1, glm::value_ptr(m.baseColorFactor));
      const bool textured = m.baseColorTexture >= 0 && m.baseColorTexture < static_cast<int>(materialTextures.size());
      glProgramUniform1i(program.id(), program.uniform("hasBaseColorTexture"), textured ? 1 : 0);
      if (textured) {
        bindTexture(7, materialTextures[m.baseColorTexture]);
        const rsmref::Texture& t = scene.textures[m.baseColorTexture];
        glProgramUniform2i(program.id(), program.uniform("baseColorWrap"), wrapIndex(t.wrapS), wrapIndex(t.wrapT));
        glProgramUniform1i(program.id(), program.uniform("baseColorNearest"),
                           t.filter == TextureFilter::Nearest ? 1 : 0);
      }
      glProgramUniform1i(program.id(), program.uniform("alphaMask"), m.alphaMode == AlphaMode::Mask ? 1 : 0);
      glProgramUniform1f(program.id(), program.uniform("alphaCutoff"), m.alphaCutoff);
      glDrawArrays(GL_TRIANGLES, d.first, d.count);
    }
    glDisable(GL_CULL_FACE);
    glBindVertexArray(0);
  }
};

GlPipeline::GlPipeline(const Scene& scene, const Camera& camera, const Light& light, const GoldenParams& params,
                       const std::string& defines)
    : s_(std::make_unique<State>(scene)) {
  State& s = *s_;
  s.camera = camera;
  s.light = light;
  s.params = params;
  s.rsmRowsBottomUp = defines.find("RSMREF_FAULT_RSM_ROWS_FLIPPED") != std::string::npos;
  const EstimateOptions& eo = params.estimate;
  if (eo.method != EstimateMethod::Mlb || eo.variant != MlbVariant::Branchless)
    throw Error("rsmref-gl implements --method mlb with Algorithms 5 + 6 (branchless) only");
  checkGoldenParams(params);  // the schema's ranges, in parameter names (common/contract/params.h)
  if (!params.blur.separable) throw Error("rsmref-gl implements the separable blur only");

  s.lightView = makeLightView(scene, light, params.rsmSize);
  s.cameraView = makeCameraView(scene, camera);
  s.shadowBias = resolveShadowBias(scene, gbufferOptionsOf(params));
  s.indirectWidth = indirectDimension(camera.width, eo.indirectScale);
  s.indirectHeight = indirectDimension(camera.height, eo.indirectScale);

  GLint maxTexture = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTexture);
  const int largest = std::max({params.rsmSize, camera.width, camera.height});
  if (largest > maxTexture)
    throw Error("rsmref-gl: " + std::to_string(largest) + " pixels exceeds this GL's GL_MAX_TEXTURE_SIZE " +
                std::to_string(maxTexture));

  // Geometry, grouped by material (one draw per material; depth ties between coplanar triangles of different
  // materials may then resolve differently from the CPU rasterizer's triangle order).
  std::vector<uint32_t> order(scene.triangleCount());
  for (size_t t = 0; t < order.size(); ++t) order[t] = static_cast<uint32_t>(t);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return scene.triangleMaterial[a] < scene.triangleMaterial[b]; });
  std::vector<Vertex> verts;
  verts.reserve(order.size() * 3);
  for (uint32_t t : order) {
    const uint32_t* idx = &scene.indices[static_cast<size_t>(t) * 3];
    const glm::vec3 g = glm::cross(scene.positions[idx[1]] - scene.positions[idx[0]],
                                   scene.positions[idx[2]] - scene.positions[idx[0]]);
    const float glen = glm::length(g);
    const glm::vec3 face = glen > 0.0f ? g / glen : glm::vec3(0.0f);
    const uint32_t material = scene.triangleMaterial[t];
    if (s.draws.empty() || s.draws.back().material != material)
      s.draws.push_back({material, static_cast<GLint>(verts.size()), 0});
    for (int k = 0; k < 3; ++k) {
      Vertex v;
      v.position = scene.positions[idx[k]];
      v.normal = scene.normals.empty() ? glm::vec3(0.0f) : scene.normals[idx[k]];
      v.texcoord = scene.texcoords.empty() ? glm::vec2(0.0f) : scene.texcoords[idx[k]];
      v.faceNormal = face;
      verts.push_back(v);
    }
    s.draws.back().count += 3;
  }
  s.vertices = std::make_unique<Buffer>(GL_ARRAY_BUFFER, verts.size() * sizeof(Vertex), verts.data());
  glCreateVertexArrays(1, &s.vao);
  glVertexArrayVertexBuffer(s.vao, 0, s.vertices->id(), 0, sizeof(Vertex));
  const GLuint offsets[4] = {offsetof(Vertex, position), offsetof(Vertex, normal), offsetof(Vertex, texcoord),
                             offsetof(Vertex, faceNormal)};
  const GLint sizes[4] = {3, 3, 2, 3};
  for (GLuint a = 0; a < 4; ++a) {
    glEnableVertexArrayAttrib(s.vao, a);
    glVertexArrayAttribFormat(s.vao, a, sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(s.vao, a, 0);
  }
  for (const rsmref::Texture& t : scene.textures) {
    Texture tex(std::max(1, t.width), std::max(1, t.height), GL_RGBA32F);
    if (!t.texels.empty())
      glTextureSubImage2D(tex.id(), 0, 0, 0, t.width, t.height, GL_RGBA, GL_FLOAT, t.texels.data());
    s.materialTextures.push_back(std::move(tex));
  }
  checkGlError("scene upload");

  // Programs.
  const std::string allDefines = defines + (params.fp16 ? "\n#define RSMREF_FP16 1\n" : "\n");
  const ShaderSource header = shaderSource("common.glsl");
  const ShaderSource vert = shaderSource("geometry.vert");
  s.rsmProgram =
      Program({{GL_VERTEX_SHADER, vert}, {GL_FRAGMENT_SHADER, shaderSource("rsm.frag")}}, allDefines, header);
  s.gbufferProgram =
      Program({{GL_VERTEX_SHADER, vert}, {GL_FRAGMENT_SHADER, shaderSource("gbuffer.frag")}}, allDefines, header);
  s.samplingProgram = Program({{GL_COMPUTE_SHADER, shaderSource("sampling.comp")}}, allDefines, header);
  s.upsampleProgram = Program({{GL_COMPUTE_SHADER, shaderSource("upsample.comp")}}, allDefines, header);
  s.blurProgram = Program({{GL_COMPUTE_SHADER, shaderSource("blur.comp")}}, allDefines, header);
  s.composeProgram = Program({{GL_COMPUTE_SHADER, shaderSource("compose.comp")}}, allDefines, header);

  // Render targets: RGBA32F, or RGBA16F as the thesis's Figs. 4.2–4.4 with --precision fp16.
  const GLenum target = params.fp16 ? GL_RGBA16F : GL_RGBA32F;
  const int R = params.rsmSize, W = camera.width, H = camera.height;
  s.rsmPositionDepth = Texture(R, R, target);
  s.rsmNormalArea = Texture(R, R, target);
  s.rsmFluxSolidAngle = Texture(R, R, target);
  s.rsmAlbedoMask = Texture(R, R, target);
  s.rsmDepthBuffer = Texture(R, R, GL_DEPTH_COMPONENT32F);
  s.gPositionDepth = Texture(W, H, target);
  s.gAlbedoShadow = Texture(W, H, target);
  s.gNormalMask = Texture(W, H, target);
  s.gDepthBuffer = Texture(W, H, GL_DEPTH_COMPONENT32F);
  s.indirectIrradianceDepth = Texture(s.indirectWidth, s.indirectHeight, target);
  s.indirectNoVisMask = Texture(s.indirectWidth, s.indirectHeight, target);
  for (Texture* t : {&s.upIrradiance, &s.upNoVis, &s.tmpIrradiance, &s.tmpNoVis, &s.blurIrradiance, &s.blurNoVis,
                     &s.finalMask, &s.directRadiance, &s.indirectRadiance, &s.directIrradiance})
    *t = Texture(W, H, GL_RGBA32F);
  s.rsmFbo = std::make_unique<Framebuffer>(
      std::vector<const Texture*>{&s.rsmPositionDepth, &s.rsmNormalArea, &s.rsmFluxSolidAngle, &s.rsmAlbedoMask},
      s.rsmDepthBuffer);
  s.gbufferFbo = std::make_unique<Framebuffer>(
      std::vector<const Texture*>{&s.gPositionDepth, &s.gAlbedoShadow, &s.gNormalMask}, s.gDepthBuffer);

  // Δω_p table (light_geometry.h texelSolidAngle, double precision, rounded to float once).
  const bool spot = light.type == LightType::Spot;
  s.solidAngles.assign(static_cast<size_t>(R) * R, 0.0f);
  if (spot)
    for (int y = 0; y < R; ++y)
      for (int x = 0; x < R; ++x)
        s.solidAngles[static_cast<size_t>(y) * R + x] =
            static_cast<float>(texelSolidAngle(x, y, R, R, s.lightView.tanHalfFov));
  s.solidAngleTable = Texture(R, R, GL_R32F);
  glTextureSubImage2D(s.solidAngleTable.id(), 0, 0, 0, R, R, GL_RED, GL_FLOAT, s.solidAngles.data());

  // Uniforms that stay for the pipeline's lifetime.
  const glm::vec3 lightDir = glm::normalize(light.direction);
  const glm::vec3 radiant = light.intensity * light.color;
  const SpotCone cone(light);
  const float texelSide = 2.0f * s.lightView.orthoHalfExtent / static_cast<float>(R);
  const float texelCrossSection = texelSide * (2.0f * s.lightView.orthoHalfExtent / static_cast<float>(R));
  for (const Program* p : {&s.rsmProgram, &s.composeProgram}) {
    setInt(*p, "spotLight", spot ? 1 : 0);
    setVec3(*p, "lightPosition", light.position);
    setVec3(*p, "lightDirection", lightDir);
    setVec3(*p, "lightRadiant", radiant);
    setFloat(*p, "cosInner", cone.cosInner);
    setFloat(*p, "cosOuter", cone.cosOuter);
    setInt(*p, "hardCone", cone.hard ? 1 : 0);
  }
  const glm::mat4 lightClipFromWorld = s.lightView.clipFromLight * s.lightView.lightFromWorld;
  setMat4(s.rsmProgram, "clipFromWorld", lightClipFromWorld);
  if (s.rsmRowsBottomUp) setFloat(s.rsmProgram, "clipYSign", 1.0f);
  setMat4(s.rsmProgram, "lightFromWorld", s.lightView.lightFromWorld);
  setFloat(s.rsmProgram, "tanHalfFov", s.lightView.tanHalfFov);
  setFloat(s.rsmProgram, "texelCrossSection", texelCrossSection);
  setIVec2(s.rsmProgram, "rsmSize", R, R);
  setInt(s.rsmProgram, "solidAngleTable", 6);
  setInt(s.rsmProgram, "baseColorTexture", 7);

  setMat4(s.gbufferProgram, "clipFromWorld", s.cameraView.clipFromCamera * s.cameraView.cameraFromWorld);
  setMat4(s.gbufferProgram, "cameraFromWorld", s.cameraView.cameraFromWorld);
  setMat4(s.gbufferProgram, "lightFromWorld", s.lightView.lightFromWorld);
  setMat4(s.gbufferProgram, "clipFromLight", s.lightView.clipFromLight);
  setInt(s.gbufferProgram, "rsmPositionDepth", 4);
  setInt(s.gbufferProgram, "rsmAlbedoMask", 5);
  setInt(s.gbufferProgram, "shadowKernel", params.shadowKernel);
  setFloat(s.gbufferProgram, "shadowBias", s.shadowBias);
  setInt(s.gbufferProgram, "baseColorTexture", 7);

  const Program& sp = s.samplingProgram;
  setMat4(sp, "lightFromWorld", s.lightView.lightFromWorld);
  setMat4(sp, "lightClipFromWorld", lightClipFromWorld);
  setIVec2(sp, "indirectSize", s.indirectWidth, s.indirectHeight);
  setIVec2(sp, "gbufferSize", W, H);
  setInt(sp, "paths", eo.paths);
  setInt(sp, "samplesPerPath", eo.samplesPerPath);
  setFloat(sp, "rmaxTexels", eo.rmax * static_cast<float>(R));
  setFloat(sp, "angleJitter", eo.angleJitter);
  setFloat(sp, "scaleJitter", eo.scaleJitter);
  glProgramUniform1ui(sp.id(), sp.uniform("seed"), eo.seed);
  setInt(sp, "kernelKind", eo.kernel.kind == KernelKind::Thesis ? 1 : 0);
  setInt(sp, "kernelDiscTerm", eo.kernel.discTerm ? 1 : 0);
  setFloat(sp, "kernelMinDistance", eo.kernel.minDistance);
  setInt(sp, "slots", eo.slots);
  const MlbSlotMap slotMap(eo.slots);
  const std::vector<float>& c = slotMap.signedSquaredTangents();
  if (!c.empty()) glProgramUniform1fv(sp.id(), sp.uniform("slotThresholds"), static_cast<GLsizei>(c.size()), c.data());

  // Blur taps as post_process.cpp computes them (float exp on the host).
  const BlurOptions& bo = params.blur;
  const int radius = bo.size / 2;
  const float sigma = std::max(0.5f, static_cast<float>(bo.size - 1) / 4.0f);
  std::vector<float> spatial(2 * radius + 1);
  for (int k = -radius; k <= radius; ++k)
    spatial[k + radius] = std::exp(-static_cast<float>(k * k) / (2.0f * sigma * sigma));
  const Program& bp = s.blurProgram;
  setInt(bp, "radius", radius);
  glProgramUniform1fv(bp.id(), bp.uniform("spatialWeights"), static_cast<GLsizei>(spatial.size()), spatial.data());
  setFloat(bp, "depthTolerance", bo.depthTolerance);
  const bool integral =
      std::floor(bo.normalExponent) == bo.normalExponent && bo.normalExponent >= 0.0f && bo.normalExponent <= 64.0f;
  setInt(bp, "normalExponent", integral ? static_cast<int>(bo.normalExponent) : -1);
  setFloat(bp, "normalExponentReal", bo.normalExponent);
  checkGlError("pipeline set-up");
}

GlPipeline::~GlPipeline() = default;

PassTimes GlPipeline::renderFrame() {
  State& s = *s_;
  const float zero[4] = {0, 0, 0, 0};
  const float farDepth = 1.0f;
  const int W = s.camera.width, H = s.camera.height;

  // Pass 1: RSM.
  s.stamps[0].record();
  s.rsmFbo->bind();
  for (int i = 0; i < 4; ++i) glClearBufferfv(GL_COLOR, i, zero);
  glClearBufferfv(GL_DEPTH, 0, &farDepth);
  s.rsmProgram.use();
  bindTexture(6, s.solidAngleTable);
  s.drawScene(s.rsmProgram, true, !s.rsmRowsBottomUp);
  s.stamps[1].record();

  // Pass 2: G-buffer (reads the RSM depth and mask for Algorithm 4).
  s.gbufferFbo->bind();
  for (int i = 0; i < 3; ++i) glClearBufferfv(GL_COLOR, i, zero);
  glClearBufferfv(GL_DEPTH, 0, &farDepth);
  s.gbufferProgram.use();
  bindTexture(4, s.rsmPositionDepth);
  bindTexture(5, s.rsmAlbedoMask);
  s.drawScene(s.gbufferProgram, true);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  s.stamps[2].record();

  // Pass 3: RSM sampling at the indirect resolution.
  s.samplingProgram.use();
  bindTexture(0, s.gPositionDepth);
  bindTexture(1, s.gNormalMask);
  bindTexture(2, s.rsmPositionDepth);
  bindTexture(3, s.rsmNormalArea);
  bindTexture(4, s.rsmFluxSolidAngle);
  bindTexture(5, s.rsmAlbedoMask);
  bindImage(0, s.indirectIrradianceDepth);
  bindImage(1, s.indirectNoVisMask);
  dispatch(s.indirectWidth, s.indirectHeight);
  s.stamps[3].record();

  // Pass 4: upsampling, the separable blur (horizontal, vertical), direct light and composition.
  s.upsampleProgram.use();
  bindTexture(0, s.indirectIrradianceDepth);
  bindTexture(1, s.indirectNoVisMask);
  bindTexture(2, s.gNormalMask);
  bindImage(0, s.upIrradiance);
  bindImage(1, s.upNoVis);
  dispatch(W, H);
  const Texture* blurredE = &s.upIrradiance;
  if (s.params.blur.enabled) {
    s.blurProgram.use();
    bindTexture(2, s.gPositionDepth);
    bindTexture(3, s.gNormalMask);
    setIVec2(s.blurProgram, "direction", 1, 0);
    bindTexture(0, s.upIrradiance);
    bindTexture(1, s.upNoVis);
    bindImage(0, s.tmpIrradiance);
    bindImage(1, s.tmpNoVis);
    dispatch(W, H);
    setIVec2(s.blurProgram, "direction", 0, 1);
    bindTexture(0, s.tmpIrradiance);
    bindTexture(1, s.tmpNoVis);
    bindImage(0, s.blurIrradiance);
    bindImage(1, s.blurNoVis);
    dispatch(W, H);
    blurredE = &s.blurIrradiance;
  }
  s.composeProgram.use();
  bindTexture(0, s.gPositionDepth);
  bindTexture(1, s.gAlbedoShadow);
  bindTexture(2, s.gNormalMask);
  bindTexture(3, *blurredE);
  bindImage(0, s.finalMask);
  bindImage(1, s.directRadiance);
  bindImage(2, s.indirectRadiance);
  bindImage(3, s.directIrradiance);
  dispatch(W, H);
  s.stamps[4].record();
  checkGlError("frame");

  PassTimes t;
  uint64_t ns[5];
  for (int i = 0; i < 5; ++i) ns[i] = s.stamps[i].nanoseconds();
  auto ms = [&](int i) { return static_cast<double>(ns[i + 1] - ns[i]) * 1e-6; };
  t.rsm = ms(0);
  t.gbuffer = ms(1);
  t.sampling = ms(2);
  t.post = ms(3);
  return t;
}

GoldenStages GlPipeline::readStages() const {
  const State& s = *s_;
  GoldenStages out;
  out.shadowBias = s.shadowBias;
  const bool fp16 = s.params.fp16;

  // Stage 1: the RSM, read back into rsmref's struct so that the contract's layout comes from rsmToImage.
  Rsm rsm;
  rsm.view = s.lightView;
  rsm.width = rsm.height = s.params.rsmSize;
  {
    std::vector<float> mask;
    readRgbAlpha(s.rsmPositionDepth, rsm.pWorld, &rsm.depth);
    readRgbAlpha(s.rsmNormalArea, rsm.nWorld, &rsm.area);
    readRgbAlpha(s.rsmFluxSolidAngle, rsm.flux, &rsm.solidAngle);
    readRgbAlpha(s.rsmAlbedoMask, rsm.albedo, &mask);
    rsm.valid = nonZero(mask);
    // Δω_p is a property of the texel, stored for every texel (buffers_io.h); the covered ones hold what the
    // shader wrote (the same table value, through the render target's precision).
    for (size_t i = 0; i < rsm.texelCount(); ++i)
      if (!rsm.valid[i]) rsm.solidAngle[i] = fp16 ? quantizeHalf(s.solidAngles[i]) : s.solidAngles[i];
  }
  out.rsm = rsmToImage(rsm);

  // Stage 2: the G-buffer.
  GBuffer g;
  g.width = s.camera.width;
  g.height = s.camera.height;
  g.cameraFromWorld = s.cameraView.cameraFromWorld;
  g.clipFromCamera = s.cameraView.clipFromCamera;
  g.znear = s.cameraView.znear;
  g.zfar = s.cameraView.zfar;
  {
    std::vector<float> mask;
    readRgbAlpha(s.gPositionDepth, g.pWorld, &g.depth);
    readRgbAlpha(s.gAlbedoShadow, g.albedo, &g.shadowDensity);
    readRgbAlpha(s.gNormalMask, g.nWorld, &mask);
    g.valid = nonZero(mask);
  }
  out.gbuffer = gbufferToImage(g);

  // Stage 3: the indirect buffer before upsampling.
  IndirectBuffer ind;
  ind.width = s.indirectWidth;
  ind.height = s.indirectHeight;
  {
    std::vector<float> mask;
    readRgbAlpha(s.indirectIrradianceDepth, ind.irradiance, &ind.depth);
    readRgbAlpha(s.indirectNoVisMask, ind.irradianceNoVis, &mask);
    ind.valid = nonZero(mask);
  }
  out.indirectRaw = indirectRawImage(ind);

  // Stage 4: upsampled and blurred.
  EstimateFrame frame;
  {
    readRgbAlpha(s.upIrradiance, frame.indirectRaw);
    if (s.params.blur.enabled) {
      readRgbAlpha(s.blurIrradiance, frame.indirect);
      readRgbAlpha(s.blurNoVis, frame.indirectNoVis);
    } else {
      frame.indirect = frame.indirectRaw;
      readRgbAlpha(s.upNoVis, frame.indirectNoVis);
    }
  }
  out.indirect = indirectImage(g, frame);

  // Stage 5: what the composition pass wrote.
  {
    namespace ch = channels;
    std::vector<std::string> names;
    for (const std::string& base : {ch::kFinal, ch::kRadianceDirect, ch::kRadianceIndirect, ch::kDirect})
      for (const std::string& c : ch::rgb(base)) names.push_back(c);
    names.push_back(ch::kMask);
    Image img(g.width, g.height, names);
    const auto fm = s.finalMask.readRgba(), ld = s.directRadiance.readRgba(), li = s.indirectRadiance.readRgba(),
               edir = s.directIrradiance.readRgba();
    const int nc = img.channelCount();
    for (size_t i = 0; i < g.pixelCount(); ++i) {
      float* px = &img.pixels[i * nc];
      for (int c = 0; c < 3; ++c) {
        px[c] = fm[4 * i + c];
        px[3 + c] = ld[4 * i + c];
        px[6 + c] = li[4 * i + c];
        px[9 + c] = edir[4 * i + c];
      }
      px[12] = fm[4 * i + 3];
    }
    img.matrices[ch::kAttrCameraFromWorld] = g.cameraFromWorld;
    img.matrices[ch::kAttrClipFromCamera] = g.clipFromCamera;
    out.final = std::move(img);
  }
  return out;
}

}  // namespace rsmref::gl
