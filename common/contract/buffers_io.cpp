#include "common/contract/buffers_io.h"

#include <cmath>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/version.h"

namespace rsmref {
namespace {

namespace ch = channels;

std::vector<std::string> names(std::initializer_list<std::vector<std::string>> groups) {
  std::vector<std::string> out;
  for (const auto& g : groups) out.insert(out.end(), g.begin(), g.end());
  return out;
}
std::vector<std::string> v3(const std::array<std::string, 3>& a) { return {a[0], a[1], a[2]}; }

struct Writer {
  Image& image;
  void set(const std::string& name, const std::vector<float>& values) {
    const int c = image.requireChannel(name);
    const size_t nc = image.channels.size();
    for (size_t p = 0; p < values.size(); ++p) image.pixels[p * nc + c] = values[p];
  }
  void set3(const std::array<std::string, 3>& n, const std::vector<glm::vec3>& values) {
    const int c[3] = {image.requireChannel(n[0]), image.requireChannel(n[1]), image.requireChannel(n[2])};
    const size_t nc = image.channels.size();
    for (size_t p = 0; p < values.size(); ++p)
      for (int k = 0; k < 3; ++k) image.pixels[p * nc + c[k]] = values[p][k];
  }
  void mask(const std::vector<uint8_t>& valid) {
    std::vector<float> m(valid.size());
    for (size_t i = 0; i < m.size(); ++i) m[i] = valid[i] ? 1.0f : 0.0f;
    set(ch::kMask, m);
  }
};

struct Reader {
  const Image& image;
  const std::string& file;
  int require(const std::string& name) const {
    const int c = image.channelIndex(name);
    if (c < 0) throw InputError(file, "has no channel '" + name + "'");
    return c;
  }
  std::vector<float> get(const std::string& name) const {
    const int c = require(name);
    const size_t nc = image.channels.size(), n = static_cast<size_t>(image.width) * image.height;
    std::vector<float> out(n);
    for (size_t p = 0; p < n; ++p) out[p] = image.pixels[p * nc + c];
    return out;
  }
  std::vector<glm::vec3> get3(const std::array<std::string, 3>& names) const {
    const int c[3] = {require(names[0]), require(names[1]), require(names[2])};
    const size_t nc = image.channels.size(), n = static_cast<size_t>(image.width) * image.height;
    std::vector<glm::vec3> out(n);
    for (size_t p = 0; p < n; ++p)
      for (int k = 0; k < 3; ++k) out[p][k] = image.pixels[p * nc + c[k]];
    return out;
  }
  std::vector<uint8_t> mask() const {
    const std::vector<float> m = get(ch::kMask);
    std::vector<uint8_t> out(m.size());
    for (size_t i = 0; i < m.size(); ++i) out[i] = m[i] > 0.5f ? 1 : 0;
    return out;
  }
  glm::mat4 matrix(const std::string& name) const {
    const auto it = image.matrices.find(name);
    if (it == image.matrices.end()) throw InputError(file, "has no header matrix '" + name + "'");
    return it->second;
  }
};

}  // namespace

Image rsmToImage(const Rsm& rsm) {
  Image image(rsm.width, rsm.height,
              names({v3(ch::xyz(ch::kPosition)),
                     {ch::kDepth},
                     v3(ch::xyz(ch::kNormal)),
                     v3(ch::rgb(ch::kFlux)),
                     v3(ch::rgb(ch::kAlbedo)),
                     {ch::kArea, ch::kSolidAngle, ch::kMask}}));
  Writer w{image};
  w.set3(ch::xyz(ch::kPosition), rsm.pWorld);
  w.set(ch::kDepth, rsm.depth);
  w.set3(ch::xyz(ch::kNormal), rsm.nWorld);
  w.set3(ch::rgb(ch::kFlux), rsm.flux);
  w.set3(ch::rgb(ch::kAlbedo), rsm.albedo);
  w.set(ch::kArea, rsm.area);
  w.set(ch::kSolidAngle, rsm.solidAngle);
  w.mask(rsm.valid);
  image.matrices[ch::kAttrLightFromWorld] = rsm.view.lightFromWorld;
  image.matrices[ch::kAttrClipFromLight] = rsm.view.clipFromLight;
  image.strings[ch::kAttrVersion] = versionString();
  return image;
}

Image gbufferToImage(const GBuffer& g) {
  Image image(g.width, g.height,
              names({v3(ch::xyz(ch::kPosition)),
                     {ch::kDepth},
                     v3(ch::rgb(ch::kAlbedo)),
                     v3(ch::xyz(ch::kNormal)),
                     {ch::kShadowDensity, ch::kMask}}));
  Writer w{image};
  w.set3(ch::xyz(ch::kPosition), g.pWorld);
  w.set(ch::kDepth, g.depth);
  w.set3(ch::rgb(ch::kAlbedo), g.albedo);
  w.set3(ch::xyz(ch::kNormal), g.nWorld);
  w.set(ch::kShadowDensity, g.shadowDensity);
  w.mask(g.valid);
  image.matrices[ch::kAttrCameraFromWorld] = g.cameraFromWorld;
  image.matrices[ch::kAttrClipFromCamera] = g.clipFromCamera;
  image.strings[ch::kAttrVersion] = versionString();
  return image;
}

Image directToImage(const GBuffer& g, const std::vector<glm::vec3>& irradiance,
                    const std::vector<glm::vec3>& radiance) {
  Image image(g.width, g.height, names({v3(ch::rgb(ch::kDirect)), v3(ch::rgb(ch::kRadianceDirect)), {ch::kMask}}));
  Writer w{image};
  w.set3(ch::rgb(ch::kDirect), irradiance);
  w.set3(ch::rgb(ch::kRadianceDirect), radiance);
  w.mask(g.valid);
  image.matrices[ch::kAttrCameraFromWorld] = g.cameraFromWorld;
  image.matrices[ch::kAttrClipFromCamera] = g.clipFromCamera;
  image.strings[ch::kAttrVersion] = versionString();
  return image;
}

Rsm imageToRsm(const Image& image, const std::string& file) {
  const Reader r{image, file};
  Rsm rsm;
  rsm.width = image.width;
  rsm.height = image.height;
  rsm.pWorld = r.get3(ch::xyz(ch::kPosition));
  rsm.depth = r.get(ch::kDepth);
  rsm.nWorld = r.get3(ch::xyz(ch::kNormal));
  rsm.flux = r.get3(ch::rgb(ch::kFlux));
  rsm.albedo = r.get3(ch::rgb(ch::kAlbedo));
  rsm.area = r.get(ch::kArea);
  rsm.solidAngle = r.get(ch::kSolidAngle);
  rsm.valid = r.mask();
  LightView& v = rsm.view;
  v.width = image.width;
  v.height = image.height;
  v.lightFromWorld = r.matrix(ch::kAttrLightFromWorld);
  v.clipFromLight = r.matrix(ch::kAttrClipFromLight);
  const glm::mat4& p = v.clipFromLight;       // glm: p[column][row]
  if (p[2][3] == -1.0f && p[3][3] == 0.0f) {  // glm::perspective(fovy, 1, n, f)
    v.type = LightType::Spot;
    v.tanHalfFov = 1.0f / p[1][1];
    v.znear = p[3][2] / (p[2][2] - 1.0f);
    v.zfar = p[3][2] / (p[2][2] + 1.0f);
  } else if (p[2][3] == 0.0f && p[3][3] == 1.0f) {  // glm::ortho(−h, h, −h, h, n, f)
    v.type = LightType::Directional;
    v.orthoHalfExtent = 1.0f / p[0][0];
    v.znear = (p[3][2] + 1.0f) / p[2][2];
    v.zfar = (p[3][2] - 1.0f) / p[2][2];
  } else {
    throw InputError(file, "rsmref:clipFromLight is neither a perspective nor an orthographic OpenGL projection");
  }
  if (!std::isfinite(v.tanHalfFov) || !std::isfinite(v.orthoHalfExtent))
    throw InputError(file, "rsmref:clipFromLight is degenerate");
  return rsm;
}

GBuffer imageToGBuffer(const Image& image, const std::string& file) {
  const Reader r{image, file};
  GBuffer g;
  g.width = image.width;
  g.height = image.height;
  g.pWorld = r.get3(ch::xyz(ch::kPosition));
  g.depth = r.get(ch::kDepth);
  g.albedo = r.get3(ch::rgb(ch::kAlbedo));
  g.nWorld = r.get3(ch::xyz(ch::kNormal));
  g.shadowDensity = r.get(ch::kShadowDensity);
  g.valid = r.mask();
  g.cameraFromWorld = r.matrix(ch::kAttrCameraFromWorld);
  g.clipFromCamera = r.matrix(ch::kAttrClipFromCamera);
  const glm::mat4& p = g.clipFromCamera;
  if (p[2][3] == -1.0f && p[3][3] == 0.0f) {
    g.znear = p[3][2] / (p[2][2] - 1.0f);
    g.zfar = p[3][2] / (p[2][2] + 1.0f);
  }
  return g;
}

}  // namespace rsmref
