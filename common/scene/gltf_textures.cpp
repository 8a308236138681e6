#include "common/scene/gltf_textures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "common/core/color.h"
#include "common/core/error.h"
#include "common/core/huge_pages.h"
#include "common/core/image.h"
#include "common/core/resources.h"
#include "common/scene/gltf_checks.h"

namespace rsmref::gltf {
namespace {

namespace fs = std::filesystem;

WrapMode wrapMode(int gl) {
  switch (gl) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return WrapMode::MirroredRepeat;
    default:
      return WrapMode::Repeat;
  }
}

bool nearestBase(int glFilter) {
  return glFilter == TINYGLTF_TEXTURE_FILTER_NEAREST || glFilter == TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST ||
         glFilter == TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR;
}

// The one filter of a sampler (scene.h, TextureFilter): its magFilter, or without one its minFilter's base
// filter (mipmaps aside). A minFilter of the other kind cannot be honoured without mipmaps: a warning says so.
TextureFilter samplerFilter(const Loader& L, const tinygltf::Sampler& s, int index) {
  if (s.magFilter < 0) return nearestBase(s.minFilter) ? TextureFilter::Nearest : TextureFilter::Linear;
  const TextureFilter f =
      s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST ? TextureFilter::Nearest : TextureFilter::Linear;
  if (s.minFilter >= 0 && nearestBase(s.minFilter) != (f == TextureFilter::Nearest))
    L.warnings.push_back("sampler " + std::to_string(index) + ": minFilter " + std::to_string(s.minFilter) +
                         " differs from magFilter " + std::to_string(s.magFilter) +
                         ": rsmref has no mipmaps and samples every lookup with the magFilter");
  return f;
}

std::string formatHint(const std::vector<unsigned char>& bytes, const std::string& mime, const std::string& uri) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG", 4) == 0) return "image.png";
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8) return "image.jpg";
  if (mime == "image/png") return "image.png";
  if (mime == "image/jpeg") return "image.jpg";
  const std::string ext = fs::path(uri).extension().string();
  return ext.empty() ? "image.png" : "image" + ext;
}

// The 8-bit code value an 8-bit image's channel came from, given the float OpenImageIO converted it to.
int codeValueOf(float v) { return std::clamp(static_cast<int>(std::lround(v * 255.0f)), 0, 255); }

// Texture::codes and fromCode for an 8-bit image: each channel's code is the one its float came from (the colour
// table is decode's EOTF table; alpha keeps the float OpenImageIO gave for that code). Every texel is then
// checked to decode to exactly its float; if one does not, the texture keeps only its floats.
void packCodes(Texture& t, const std::vector<float>& raw, int nc, const std::array<float, 256>& colourFromCode) {
  const size_t pixels = t.texels.size();
  std::array<bool, 256> alphaSeen{};
  resizeAdvisingHugePages(t.codes, pixels);  // looked up at random: huge pages spare the TLB misses
  auto code = [](float v) { return static_cast<uint32_t>(codeValueOf(v)); };
  for (int c = 0; c < 3; ++c) t.fromCode[c] = colourFromCode;
  t.fromCode[3][255] = 1.0f;  // images without alpha
  alphaSeen[255] = nc == 1 || nc == 3;
  for (size_t i = 0; i < pixels; ++i) {
    const float* p = &raw[i * nc];
    const uint32_t r = code(p[0]), g = nc >= 3 ? code(p[1]) : r, b = nc >= 3 ? code(p[2]) : r;
    uint32_t a = 255;
    if (nc == 2 || nc == 4) {
      const float alpha = p[nc - 1];
      a = code(alpha);
      if (!alphaSeen[a]) {
        alphaSeen[a] = true;
        t.fromCode[3][a] = alpha;
      }
    }
    t.codes[i] = r | g << 8 | b << 16 | a << 24;
  }
  for (size_t i = 0; i < pixels; ++i) {
    const uint32_t c = t.codes[i];
    const glm::vec4 decoded(t.fromCode[0][c & 255u], t.fromCode[1][(c >> 8) & 255u], t.fromCode[2][(c >> 16) & 255u],
                            t.fromCode[3][c >> 24]);
    if (std::memcmp(&decoded, &t.texels[i], sizeof decoded) != 0) {
      t.codes = {};
      return;
    }
  }
}

// Refuses an image over what is left of the pixel budget or over the memory limit, before it is decoded.
void requireTextureBudget(const Loader& L, const std::string& what, const OIIO::ImageSpec& spec,
                          int64_t& pixelBudgetLeft, int64_t pixelBudget) {
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) L.fail(what + " has an invalid size");
  const int64_t pixels = int64_t(spec.width) * spec.height;
  if (pixels > pixelBudgetLeft)
    L.fail(what + " is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
           ", which exceeds the texture budget of " + std::to_string(pixelBudget) +
           " decoded pixels over all textures (raise it with --max-texture-pixels)");
  pixelBudgetLeft -= pixels;
  MemoryEstimate m;
  m.add(what + " decoded", double(pixels) * std::min(spec.nchannels, 4), 8);
  m.add(what + " code values", double(pixels), sizeof(uint32_t));
  m.add("OpenImageIO's conversion buffer", 1, imageReadBufferBytes(spec.width, std::min(spec.nchannels, 4)));
  try {
    m.require("decoding " + what);
  } catch (const Error& e) {
    L.fail(e.what());
  }
}

// Linear RGBA texels from nc decoded channels: colour through the sRGB EOTF (for 8-bit images an exact table, each
// code value's EOTF evaluated in double), alpha kept linear; then the 8-bit code values where they are exact.
void fillTexels(Texture& t, const std::vector<float>& raw, int nc, bool eightBit) {
  std::array<float, 256> lut{};
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(srgbToLinear(i / 255.0));
  auto decode = [&](float v) {
    if (eightBit) return lut[codeValueOf(v)];
    return static_cast<float>(srgbToLinear(std::clamp(static_cast<double>(v), 0.0, 1.0)));
  };
  const int64_t pixels = int64_t(t.width) * t.height;
  t.texels.resize(static_cast<size_t>(pixels));
  for (int64_t i = 0; i < pixels; ++i) {
    const float* p = &raw[static_cast<size_t>(i) * nc];
    glm::vec4 c(1.0f);
    if (nc == 1 || nc == 2) {
      c = glm::vec4(glm::vec3(decode(p[0])), nc == 2 ? p[1] : 1.0f);
    } else {
      c = glm::vec4(decode(p[0]), decode(p[1]), decode(p[2]), nc == 4 ? p[3] : 1.0f);
    }
    t.texels[static_cast<size_t>(i)] = c;
  }
  if (eightBit) packCodes(t, raw, nc, lut);
}

// Decodes an encoded image to linear RGBA; colour channels through the sRGB EOTF, alpha kept linear.
Texture decodeTexture(const Loader& L, const std::vector<unsigned char>& bytes, const tinygltf::Image& image,
                      int imageIndex, int64_t& pixelBudgetLeft, int64_t pixelBudget) {
  const std::string what =
      "image " + std::to_string(imageIndex) + (image.uri.empty() ? "" : " ('" + shownUri(image.uri) + "')");
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0)
    if (const std::string problem = pngContainerProblem(bytes.data(), bytes.size()); !problem.empty())
      L.fail(what + " " + problem);
  OIIO::Filesystem::IOMemReader reader(const_cast<unsigned char*>(bytes.data()), bytes.size());
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // PNG alpha must not be premultiplied into the colour
  OIIO::Filesystem::IOProxy* proxy = &reader;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
  auto in = OIIO::ImageInput::open(formatHint(bytes, image.mimeType, image.uri), &config, &reader);
  if (!in) L.fail(what + " cannot be decoded: " + firstLine(OIIO::geterror()));
  const OIIO::ImageSpec spec = in->spec();
  requireTextureBudget(L, what, spec, pixelBudgetLeft, pixelBudget);
  const int nc = std::min(spec.nchannels, 4);
  std::vector<float> raw(static_cast<size_t>(int64_t(spec.width) * spec.height) * nc);
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, raw.data()))
    L.fail(what + " cannot be decoded: " + firstLine(in->geterror()));
  in->close();
  Texture t;
  t.width = spec.width;
  t.height = spec.height;
  t.name = image.name.empty() ? shownUri(image.uri) : image.name;
  fillTexels(t, raw, nc, spec.format == OIIO::TypeDesc::UINT8);
  return t;
}

// The textures decoded so far: (image, wrapS, wrapT, filter) -> Scene::textures index, and the pixel budget left.
struct TextureSlots {
  std::map<std::array<int, 4>, int> slots;
  int64_t pixelBudgetLeft;
  int64_t pixelBudget;
};

// The Scene::textures index of glTF texture `index` (image and sampler checked), decoding its image once per
// (image, wrap modes, filter); -1 (with a warning) for a texture without an image.
int textureSlot(const Loader& L, const EncodedImages& images, int index, const std::string& what, TextureSlots& ts,
                Scene& scene) {
  const tinygltf::Model& model = L.model;
  const tinygltf::Texture& gt = model.textures[index];
  if (gt.source < 0) {
    L.warnings.push_back(what + ": texture " + std::to_string(index) + " has no image source: ignored");
    return -1;
  }
  if (static_cast<size_t>(gt.source) >= model.images.size())
    L.fail("texture " + std::to_string(index) + " refers to image " + std::to_string(gt.source) +
           ", but the file has " + countOf(model.images.size(), "images"));
  int ws = TINYGLTF_TEXTURE_WRAP_REPEAT, wt = TINYGLTF_TEXTURE_WRAP_REPEAT;
  TextureFilter filter = TextureFilter::Linear;
  if (gt.sampler >= 0) {
    if (static_cast<size_t>(gt.sampler) >= model.samplers.size())
      L.fail("texture " + std::to_string(index) + " refers to sampler " + std::to_string(gt.sampler) +
             ", but the file has " + countOf(model.samplers.size(), "samplers"));
    ws = model.samplers[gt.sampler].wrapS;
    wt = model.samplers[gt.sampler].wrapT;
    filter = samplerFilter(L, model.samplers[gt.sampler], gt.sampler);
  }
  const std::array<int, 4> key{gt.source, ws, wt, static_cast<int>(filter)};
  if (auto slot = ts.slots.find(key); slot != ts.slots.end()) return slot->second;
  const tinygltf::Image& image = model.images[gt.source];
  auto enc = images.find(gt.source);
  if (enc == images.end() || enc->second.empty())
    L.fail("image " + std::to_string(gt.source) + (image.uri.empty() ? "" : " ('" + shownUri(image.uri) + "')") +
           " used by " + what + " could not be read (missing or empty file)");
  // The same image under another sampler reuses the decoded texels.
  int sameImage = -1;
  for (const auto& [k, v] : ts.slots)
    if (k[0] == gt.source) sameImage = v;
  Texture t = sameImage >= 0 ? scene.textures[sameImage]
                             : decodeTexture(L, enc->second, image, gt.source, ts.pixelBudgetLeft, ts.pixelBudget);
  t.wrapS = wrapMode(ws);
  t.wrapT = wrapMode(wt);
  t.filter = filter;
  scene.textures.push_back(std::move(t));
  return ts.slots.emplace(key, static_cast<int>(scene.textures.size() - 1)).first->second;
}

// A material's factor, alpha mode and cutoff, and double-sidedness (not its texture).
Material readMaterialFactors(const Loader& L, const tinygltf::Material& gm, size_t mi, const std::string& what) {
  Material m;
  m.name = gm.name.empty() ? "material" + std::to_string(mi) : gm.name;
  const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
  if (f.size() != 4) L.fail(what + ": baseColorFactor does not have 4 numbers");
  for (int c = 0; c < 4; ++c) {
    if (!std::isfinite(f[c])) L.fail(what + ": baseColorFactor is not finite");
    m.baseColorFactor[c] = static_cast<float>(f[c]);
  }
  if (f[0] < 0 || f[1] < 0 || f[2] < 0 || f[0] > 1 || f[1] > 1 || f[2] > 1)
    L.warnings.push_back(what + ": baseColorFactor outside [0, 1] (albedo > 1 does not conserve energy)");
  if (gm.alphaMode == "MASK")
    m.alphaMode = AlphaMode::Mask;
  else if (gm.alphaMode == "BLEND") {
    m.alphaMode = AlphaMode::Blend;
    L.warnings.push_back(what + ": alphaMode BLEND is treated as opaque");
  } else if (gm.alphaMode != "OPAQUE" && !gm.alphaMode.empty())
    L.fail(what + ": unknown alphaMode '" + gm.alphaMode + "'");
  if (!std::isfinite(gm.alphaCutoff) || gm.alphaCutoff < 0) L.fail(what + ": alphaCutoff must be a finite number >= 0");
  m.alphaCutoff = static_cast<float>(gm.alphaCutoff);
  m.doubleSided = gm.doubleSided;
  return m;
}

}  // namespace

void readMaterials(const Loader& L, const EncodedImages& images, int64_t maxTexturePixels, Scene& scene) {
  const tinygltf::Model& model = L.model;
  TextureSlots ts{{}, maxTexturePixels, maxTexturePixels};
  for (size_t mi = 0; mi < model.materials.size(); ++mi) {
    const tinygltf::Material& gm = model.materials[mi];
    const std::string what = "material " + std::to_string(mi) + (gm.name.empty() ? "" : " '" + gm.name + "'");
    Material m = readMaterialFactors(L, gm, mi, what);
    const auto& bct = gm.pbrMetallicRoughness.baseColorTexture;
    if (bct.index >= 0) {
      if (static_cast<size_t>(bct.index) >= model.textures.size())
        L.fail(what + " refers to texture " + std::to_string(bct.index) + ", but the file has " +
               countOf(model.textures.size(), "textures"));
      if (bct.texCoord != 0)
        L.warnings.push_back(what + ": baseColorTexture uses TEXCOORD_" + std::to_string(bct.texCoord) +
                             "; TEXCOORD_0 is used instead");
      if (bct.extensions.count("KHR_texture_transform"))
        L.warnings.push_back(what + ": KHR_texture_transform is ignored");
      if (const int slot = textureSlot(L, images, bct.index, what, ts, scene); slot >= 0) m.baseColorTexture = slot;
    }
    scene.materials.push_back(std::move(m));
  }
}

}  // namespace rsmref::gltf
