#include "common/scene/gltf_loader.h"
#include "common/scene/scene_hash.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <new>
#include <set>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <nlohmann/json.hpp>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tiny_gltf.h>

#include "common/core/color.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/resources.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------------------------
// Small helpers

std::string firstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string line;
  while (std::getline(ss, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

bool readWholeFile(const std::string& path, std::vector<unsigned char>& out, std::string& problem) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    problem = "is a folder, not a glTF file";
    return false;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    problem = fs::exists(path, ec) ? "cannot be opened for reading" : "no such file";
    return false;
  }
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) {
    problem = "cannot be read";
    return false;
  }
  f.seekg(0, std::ios::beg);
  out.resize(static_cast<size_t>(size));
  if (size > 0 && !f.read(reinterpret_cast<char*>(out.data()), size)) {
    problem = "read error";
    return false;
  }
  return true;
}

// "3 accessors", "no accessors"
std::string countOf(size_t n, const char* noun) { return n == 0 ? std::string("no ") + noun : std::to_string(n) + " " + noun; }

uint32_t readU32(const unsigned char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // GLB is little-endian, as is every platform we build on
}

// ---------------------------------------------------------------------------------------------------------------
// URI checks, done on the JSON before tinygltf is allowed to open anything.

// Strict RFC 3986 percent-decoding; returns false on a malformed escape.
bool percentDecode(const std::string& uri, std::string& out) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  out.clear();
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      out += uri[i];
      continue;
    }
    if (i + 2 >= uri.size()) return false;
    const int hi = hex(uri[i + 1]), lo = hex(uri[i + 2]);
    if (hi < 0 || lo < 0) return false;
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return true;
}

// Checks a buffer or image URI. Returns the decoded relative path ("" for a data: URI), or throws.
std::string checkUri(const std::string& file, const std::string& what, const std::string& uri,
                     const fs::path& baseDir) {
  if (uri.rfind("data:", 0) == 0) return "";
  // A scheme is letters/digits/+/-/. followed by ':' before any '/'.
  const size_t colon = uri.find(':');
  const size_t slash = uri.find('/');
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash) && colon > 0) {
    const std::string scheme = uri.substr(0, colon);
    const bool isScheme = std::all_of(scheme.begin(), scheme.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.';
    });
    if (isScheme && scheme.size() == 1)
      throw InputError(file, what + " URI '" + uri + "' is an absolute path: only paths relative to the scene's folder are allowed");
    if (isScheme) {
      std::string lower = scheme;
      std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
      if (lower == "http" || lower == "https" || lower == "ftp")
        throw InputError(file, what + " URI '" + uri + "' is remote: rsmref never downloads; fetch the file and refer to it by a relative path");
      throw InputError(file, what + " URI '" + uri + "' uses the scheme '" + scheme +
                                 ":': only relative paths and data: URIs are allowed");
    }
  }
  if (!uri.empty() && (uri[0] == '/' || uri[0] == '\\'))
    throw InputError(file, what + " URI '" + uri + "' is an absolute path: only paths relative to the scene's folder are allowed");
  std::string decoded;
  if (!percentDecode(uri, decoded))
    throw InputError(file, what + " URI '" + uri + "' has a malformed percent-escape");
  if (decoded.empty()) throw InputError(file, what + " has an empty URI");
  if (decoded.find('\0') != std::string::npos)
    throw InputError(file, what + " URI '" + uri + "' contains a NUL character");
  if (decoded[0] == '/' || decoded[0] == '\\')
    throw InputError(file, what + " URI '" + uri + "' is an absolute path: only paths relative to the scene's folder are allowed");
  const fs::path rel = fs::path(decoded).lexically_normal();
  if (rel.is_absolute() || (!rel.empty() && *rel.begin() == ".."))
    throw InputError(file, what + " URI '" + uri + "' escapes the scene's folder: only files inside it may be referenced");
  (void)baseDir;
  return decoded;
}

bool isNonNegativeInteger(const json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<int64_t>() >= 0);
}

uint64_t sizeField(const std::string& file, const json& obj, const char* key, const std::string& what,
                   bool required, uint64_t fallback = 0) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) throw InputError(file, what + " has no '" + key + "'");
    return fallback;
  }
  if (!isNonNegativeInteger(*it) || it->get<uint64_t>() > (uint64_t(1) << 53))
    throw InputError(file, what + " '" + key + "' = " + it->dump() + " is not a valid size");
  return it->get<uint64_t>();
}

std::string extensionAdvice(const std::string& name) {
  if (name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression" || name == "KHR_meshopt_compression")
    return "requires " + name + " (compressed geometry), which rsmref does not decode: decompress the file first, "
           "e.g. with `gltf-transform copy in.glb out.glb` (glTF-Transform writes uncompressed meshes)";
  if (name == "KHR_texture_basisu" || name == "EXT_texture_webp" || name == "EXT_texture_avif")
    return "requires " + name + " (a texture format rsmref does not decode): convert the textures to PNG/JPEG first";
  return "requires the extension " + name + ", which rsmref does not support";
}

// Validates the glTF JSON before tinygltf sees it: sizes, index ranges and URIs. binChunkSize: the GLB BIN chunk's
// length, or -1 for a .gltf.
void prevalidateJson(const std::string& file, const json& root, const fs::path& baseDir, int64_t binChunkSize,
                     std::vector<std::string>& warnings, std::vector<std::string>& inputFiles) {
  if (!root.is_object()) throw InputError(file, "the glTF JSON is not an object");
  static const std::set<std::string> supported = {"KHR_lights_punctual", "KHR_materials_emissive_strength"};
  if (auto it = root.find("extensionsRequired"); it != root.end()) {
    if (!it->is_array()) throw InputError(file, "'extensionsRequired' is not an array");
    for (const auto& e : *it) {
      if (!e.is_string()) throw InputError(file, "'extensionsRequired' holds a non-string");
      if (!supported.count(e.get<std::string>())) throw InputError(file, extensionAdvice(e.get<std::string>()));
    }
  }
  auto array = [&](const char* key) -> const json* {
    auto it = root.find(key);
    if (it == root.end()) return nullptr;
    if (!it->is_array()) throw InputError(file, std::string("'") + key + "' is not an array");
    for (size_t i = 0; i < it->size(); ++i)
      if (!(*it)[i].is_object())
        throw InputError(file, std::string(key) + "[" + std::to_string(i) + "] is not an object");
    return &*it;
  };
  auto indexField = [&](const json& obj, const char* key, const std::string& what, size_t count) -> int64_t {
    auto it = obj.find(key);
    if (it == obj.end()) return -1;
    if (!isNonNegativeInteger(*it) || it->get<uint64_t>() >= count)
      throw InputError(file, what + " refers to " + key + " " + it->dump() +
                                 (count == 0 ? ", but the file has none"
                                             : ", but the file has only " + std::to_string(count) + " (0.." +
                                                   std::to_string(count - 1) + ")"));
    return it->get<int64_t>();
  };

  std::vector<uint64_t> bufferLengths;
  if (const json* buffers = array("buffers")) {
    for (size_t i = 0; i < buffers->size(); ++i) {
      const json& b = (*buffers)[i];
      const std::string what = "buffer " + std::to_string(i);
      const uint64_t length = sizeField(file, b, "byteLength", what, true);
      bufferLengths.push_back(length);
      auto uri = b.find("uri");
      if (uri == b.end()) {
        if (binChunkSize < 0 || i != 0)
          throw InputError(file, what + " has no 'uri' (only the first buffer of a .glb may use the BIN chunk)");
        if (length > static_cast<uint64_t>(binChunkSize))
          throw InputError(file, what + " declares " + std::to_string(length) + " bytes but the GLB BIN chunk holds " +
                                     std::to_string(binChunkSize));
        continue;
      }
      if (!uri->is_string()) throw InputError(file, what + " 'uri' is not a string");
      const std::string rel = checkUri(file, what, uri->get<std::string>(), baseDir);
      if (rel.empty()) continue;
      std::error_code ec;
      const fs::path p = baseDir / rel;
      if (!fs::is_regular_file(p, ec))
        throw InputError(file, what + ": its file '" + rel + "' is missing (expected next to the glTF, at " +
                                   p.string() + ")");
      inputFiles.push_back(p.string());
      const uint64_t onDisk = fs::file_size(p, ec);
      if (!ec && onDisk < length)
        throw InputError(file, what + ": '" + rel + "' holds " + std::to_string(onDisk) + " bytes but " +
                                   std::to_string(length) + " are declared (truncated file?)");
    }
  }
  size_t viewCount = 0;
  if (const json* views = array("bufferViews")) {
    viewCount = views->size();
    for (size_t i = 0; i < views->size(); ++i) {
      const json& v = (*views)[i];
      const std::string what = "bufferView " + std::to_string(i);
      if (v.find("buffer") == v.end()) throw InputError(file, what + " has no 'buffer'");
      const int64_t b = indexField(v, "buffer", what, bufferLengths.size());
      const uint64_t offset = sizeField(file, v, "byteOffset", what, false, 0);
      const uint64_t length = sizeField(file, v, "byteLength", what, true);
      if (offset + length > bufferLengths[b])
        throw InputError(file, what + " (bytes " + std::to_string(offset) + ".." + std::to_string(offset + length) +
                                   ") runs past the end of buffer " + std::to_string(b) + " (" +
                                   std::to_string(bufferLengths[b]) + " bytes)");
    }
  }
  if (const json* accessors = array("accessors")) {
    for (size_t i = 0; i < accessors->size(); ++i) {
      const json& a = (*accessors)[i];
      indexField(a, "bufferView", "accessor " + std::to_string(i), viewCount);
      sizeField(file, a, "count", "accessor " + std::to_string(i), true);
      sizeField(file, a, "byteOffset", "accessor " + std::to_string(i), false);
    }
  }
  if (const json* images = array("images")) {
    for (size_t i = 0; i < images->size(); ++i) {
      const json& im = (*images)[i];
      const std::string what = "image " + std::to_string(i);
      indexField(im, "bufferView", what, viewCount);
      auto uri = im.find("uri");
      if (uri == im.end()) continue;
      if (!uri->is_string()) throw InputError(file, what + " 'uri' is not a string");
      const std::string rel = checkUri(file, what, uri->get<std::string>(), baseDir);
      std::error_code ec;
      if (!rel.empty() && !fs::is_regular_file(baseDir / rel, ec))
        warnings.push_back(what + ": file '" + rel + "' is missing");
      else if (!rel.empty())
        inputFiles.push_back((baseDir / rel).string());
    }
  }
}

// ---------------------------------------------------------------------------------------------------------------
// tinygltf callbacks: no shell expansion, no writes, and images kept encoded so that only the base-colour
// textures are decoded, after the pixel budget is checked.

struct LoadContext {
  std::map<int, std::vector<unsigned char>> encodedImages;
};

bool fsFileExists(const std::string& path, void*) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}
std::string fsExpandFilePath(const std::string& path, void*) { return path; }
bool fsReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
  std::string problem;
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
// Accessors: every read is bounds-checked against its buffer view and buffer first.

int componentSize(int componentType) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

struct Loader {
  std::string file;
  const tinygltf::Model& model;
  std::vector<std::string>& warnings;

  [[noreturn]] void fail(const std::string& problem) const { throw InputError(file, problem); }

  // Start of the element data of a tightly or stride-packed run inside a buffer view, after checking that
  // offset + stride·(count-1) + elementSize fits in the view and the view in its buffer.
  const unsigned char* viewData(int viewIndex, size_t byteOffset, size_t count, size_t elementSize, size_t& stride,
                                const std::string& what) const {
    if (viewIndex < 0 || static_cast<size_t>(viewIndex) >= model.bufferViews.size())
      fail(what + " refers to bufferView " + std::to_string(viewIndex) + ", but the file has " +
           countOf(model.bufferViews.size(), "bufferViews"));
    const tinygltf::BufferView& view = model.bufferViews[viewIndex];
    if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model.buffers.size())
      fail("bufferView " + std::to_string(viewIndex) + " refers to a missing buffer " + std::to_string(view.buffer));
    const tinygltf::Buffer& buffer = model.buffers[view.buffer];
    if (view.byteOffset > buffer.data.size() || view.byteLength > buffer.data.size() - view.byteOffset)
      fail("bufferView " + std::to_string(viewIndex) + " runs past the end of buffer " + std::to_string(view.buffer) +
           " (" + std::to_string(buffer.data.size()) + " bytes loaded)");
    if (stride == 0) stride = view.byteStride != 0 ? view.byteStride : elementSize;
    if (stride < elementSize)
      fail(what + ": byteStride " + std::to_string(stride) + " is smaller than its element (" +
           std::to_string(elementSize) + " bytes)");
    if (count == 0) return nullptr;
    const unsigned __int128 end =
        static_cast<unsigned __int128>(byteOffset) + static_cast<unsigned __int128>(stride) * (count - 1) + elementSize;
    if (end > view.byteLength)
      fail(what + " reads past the end of bufferView " + std::to_string(viewIndex) + " (needs " +
           std::to_string(static_cast<uint64_t>(std::min<unsigned __int128>(end, UINT64_MAX))) + " bytes, the view has " +
           std::to_string(view.byteLength) + ")");
    return buffer.data.data() + view.byteOffset + byteOffset;
  }

  const tinygltf::Accessor& accessor(int index, const std::string& what) const {
    if (index < 0 || static_cast<size_t>(index) >= model.accessors.size())
      fail(what + " refers to accessor " + std::to_string(index) + ", but the file has " +
           countOf(model.accessors.size(), "accessors"));
    return model.accessors[index];
  }

  static double readComponent(const unsigned char* p, int componentType, bool normalized) {
    switch (componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const int8_t v = static_cast<int8_t>(p[0]);
        return normalized ? std::max(v / 127.0, -1.0) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : v;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? std::max(v / 32767.0, -1.0) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_INT: {
        int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      default: return 0.0;
    }
  }

  // Reads a float-valued attribute (count × components floats). allowNormalized: integer types are accepted when
  // normalized (TEXCOORD_0).
  std::vector<float> readFloats(int accessorIndex, int components, bool allowNormalized, const std::string& what) const {
    const tinygltf::Accessor& a = accessor(accessorIndex, what);
    const std::string aw = what + " (accessor " + std::to_string(accessorIndex) + ")";
    if (componentCount(a.type) != components)
      fail(aw + " has type with " + std::to_string(componentCount(a.type)) + " components, expected " +
           std::to_string(components));
    const bool isFloat = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    const bool okNormalized = allowNormalized && a.normalized &&
                              (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                               a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    if (!isFloat && !okNormalized)
      fail(aw + " has component type " + std::to_string(a.componentType) +
           (allowNormalized ? ", expected FLOAT or normalized UNSIGNED_BYTE/SHORT" : ", expected FLOAT"));
    const size_t cs = componentSize(a.componentType), es = cs * components;
    std::vector<float> out;
    out.resize(a.count * components, 0.0f);
    if (a.bufferView >= 0) {
      size_t stride = 0;
      const unsigned char* base = viewData(a.bufferView, a.byteOffset, a.count, es, stride, aw);
      for (size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < components; ++c)
          out[i * components + c] = static_cast<float>(readComponent(base + i * stride + c * cs, a.componentType, a.normalized));
    } else if (!a.sparse.isSparse) {
      warnings.push_back(aw + " has no bufferView: all zeros");
    }
    if (a.sparse.isSparse) applySparse(a, out, components, cs, aw);
    return out;
  }

  void applySparse(const tinygltf::Accessor& a, std::vector<float>& out, int components, size_t cs,
                   const std::string& what) const {
    const size_t n = static_cast<size_t>(std::max(0, a.sparse.count));
    if (n == 0) return;
    const int ict = a.sparse.indices.componentType;
    const size_t is = componentSize(ict);
    if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(what + ": sparse indices have an invalid component type");
    size_t istride = is, vstride = cs * components;
    const unsigned char* ip = viewData(a.sparse.indices.bufferView, a.sparse.indices.byteOffset, n, is, istride,
                                       what + " sparse indices");
    const unsigned char* vp = viewData(a.sparse.values.bufferView, a.sparse.values.byteOffset, n, vstride, vstride,
                                       what + " sparse values");
    for (size_t k = 0; k < n; ++k) {
      const uint64_t target = static_cast<uint64_t>(readComponent(ip + k * istride, ict, false));
      if (target >= a.count) fail(what + ": sparse index " + std::to_string(target) + " >= count " + std::to_string(a.count));
      for (int c = 0; c < components; ++c)
        out[target * components + c] =
            static_cast<float>(readComponent(vp + k * vstride + c * cs, a.componentType, a.normalized));
    }
  }

  std::vector<uint32_t> readIndices(int accessorIndex, const std::string& what) const {
    const tinygltf::Accessor& a = accessor(accessorIndex, what);
    const std::string aw = what + " (accessor " + std::to_string(accessorIndex) + ")";
    if (a.type != TINYGLTF_TYPE_SCALAR) fail(aw + " is not SCALAR");
    const int ct = a.componentType;
    if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(aw + " has component type " + std::to_string(ct) + ", expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
    if (a.sparse.isSparse) fail(aw + " is a sparse accessor, which is not supported for indices");
    if (a.bufferView < 0) fail(aw + " has no bufferView");
    const size_t cs = componentSize(ct);
    size_t stride = 0;
    const unsigned char* base = viewData(a.bufferView, a.byteOffset, a.count, cs, stride, aw);
    std::vector<uint32_t> out(a.count);
    for (size_t i = 0; i < a.count; ++i) {
      const unsigned char* p = base + i * stride;
      if (cs == 1) out[i] = p[0];
      else if (cs == 2) {
        uint16_t v;
        std::memcpy(&v, p, 2);
        out[i] = v;
      } else {
        std::memcpy(&out[i], p, 4);
      }
    }
    return out;
  }
};

// ---------------------------------------------------------------------------------------------------------------
// Node transforms

glm::dmat4 localTransform(const Loader& L, const tinygltf::Node& node, int index) {
  const std::string what = "node " + std::to_string(index);
  auto finite = [&](const std::vector<double>& v, const char* name) {
    for (double x : v)
      if (!std::isfinite(x)) L.fail(what + " has a non-finite " + std::string(name));
  };
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) L.fail(what + " 'matrix' does not have 16 numbers");
    finite(node.matrix, "matrix");
    return glm::make_mat4(node.matrix.data());  // column-major, as glTF stores it
  }
  glm::dmat4 m(1.0);
  if (!node.translation.empty()) {
    if (node.translation.size() != 3) L.fail(what + " 'translation' does not have 3 numbers");
    finite(node.translation, "translation");
    m = glm::translate(m, glm::dvec3(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (!node.rotation.empty()) {
    if (node.rotation.size() != 4) L.fail(what + " 'rotation' does not have 4 numbers");
    finite(node.rotation, "rotation");
    glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);  // glTF stores x,y,z,w
    const double len = glm::length(q);
    if (len < 1e-12) L.fail(what + " 'rotation' is a zero quaternion");
    if (std::abs(len - 1.0) > 1e-3) L.warnings.push_back(what + ": rotation quaternion is not unit length (normalised)");
    m = m * glm::mat4_cast(q / len);
  }
  if (!node.scale.empty()) {
    if (node.scale.size() != 3) L.fail(what + " 'scale' does not have 3 numbers");
    finite(node.scale, "scale");
    m = glm::scale(m, glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
  }
  return m;
}

// ---------------------------------------------------------------------------------------------------------------
// Textures

WrapMode wrapMode(int gl) {
  switch (gl) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return WrapMode::MirroredRepeat;
    default: return WrapMode::Repeat;
  }
}

std::string formatHint(const std::vector<unsigned char>& bytes, const std::string& mime, const std::string& uri) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG", 4) == 0) return "image.png";
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8) return "image.jpg";
  if (mime == "image/png") return "image.png";
  if (mime == "image/jpeg") return "image.jpg";
  const std::string ext = fs::path(uri).extension().string();
  return ext.empty() ? "image.png" : "image" + ext;
}

// Merges the vertices from `base` on whose position, normal and uv are the same bits into one (the first), and
// renumbers the indices from firstIndex on. Files often store a vertex per triangle corner (the dining room:
// 808,612 vertices, 143,692 distinct); every attribute read through an index is unchanged, so every output is
// the same bits, while the rasterizer transforms each distinct vertex once and the vertex arrays shrink.
void weldVertices(Scene& scene, uint32_t base, size_t firstIndex) {
  const size_t n = scene.positions.size() - base;
  if (n < 2) return;
  struct Key {
    glm::vec3 p, nrm;
    glm::vec2 uv;
  };
  auto keyOf = [&](size_t v) { return Key{scene.positions[v], scene.normals[v], scene.texcoords[v]}; };
  auto hashOf = [](const Key& k) {
    uint32_t w[8];
    std::memcpy(w, &k, sizeof w);
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (uint32_t x : w) h = (h ^ x) * 0xff51afd7ed558ccdull;
    return h ^ (h >> 29);
  };
  static_assert(sizeof(Key) == 32, "Key is compared as bytes");
  size_t capacity = 16;
  while (capacity < 2 * n) capacity *= 2;
  std::vector<uint32_t> table(capacity, UINT32_MAX);  // new vertex numbers (relative to base)
  std::vector<uint32_t> remap(n);
  uint32_t kept = 0;
  for (size_t v = 0; v < n; ++v) {
    const Key k = keyOf(base + v);
    size_t slot = hashOf(k) & (capacity - 1);
    while (true) {
      const uint32_t e = table[slot];
      if (e == UINT32_MAX) {
        // A new vertex: moved down to its new number (never above v, so nothing unread is overwritten).
        table[slot] = kept;
        scene.positions[base + kept] = k.p;
        scene.normals[base + kept] = k.nrm;
        scene.texcoords[base + kept] = k.uv;
        remap[v] = kept++;
        break;
      }
      const Key other = keyOf(base + e);
      if (std::memcmp(&other, &k, sizeof k) == 0) {
        remap[v] = e;
        break;
      }
      slot = (slot + 1) & (capacity - 1);
    }
  }
  scene.positions.resize(base + kept);
  scene.normals.resize(base + kept);
  scene.texcoords.resize(base + kept);
  for (size_t i = firstIndex; i < scene.indices.size(); ++i) scene.indices[i] = base + remap[scene.indices[i] - base];
}

// The 8-bit code value an 8-bit image's channel came from, given the float OpenImageIO converted it to.
int codeValueOf(float v) { return std::clamp(static_cast<int>(std::lround(v * 255.0f)), 0, 255); }

// Texture::codes and fromCode for an 8-bit image: each channel's code is the one its float came from (the colour
// table is decode's EOTF table; alpha keeps the float OpenImageIO gave for that code). Every texel is then
// checked to decode to exactly its float; if one does not, the texture keeps only its floats.
void packCodes(Texture& t, const std::vector<float>& raw, int nc, const std::array<float, 256>& colourFromCode) {
  const size_t pixels = t.texels.size();
  std::array<bool, 256> alphaSeen{};
  t.codes.resize(pixels);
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

// Decodes an encoded image to linear RGBA; colour channels through the sRGB EOTF, alpha kept linear.
Texture decodeTexture(const Loader& L, const std::vector<unsigned char>& bytes, const tinygltf::Image& image,
                      int imageIndex, int64_t& pixelBudgetLeft, int64_t pixelBudget) {
  const std::string what = "image " + std::to_string(imageIndex) + (image.uri.empty() ? "" : " ('" + image.uri + "')");
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0)
    if (const std::string problem = pngContainerProblem(bytes.data(), bytes.size()); !problem.empty()) L.fail(what + " " + problem);
  OIIO::Filesystem::IOMemReader reader(const_cast<unsigned char*>(bytes.data()), bytes.size());
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // PNG alpha must not be premultiplied into the colour
  OIIO::Filesystem::IOProxy* proxy = &reader;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
  auto in = OIIO::ImageInput::open(formatHint(bytes, image.mimeType, image.uri), &config, &reader);
  if (!in) L.fail(what + " cannot be decoded: " + firstLine(OIIO::geterror()));
  const OIIO::ImageSpec spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) L.fail(what + " has an invalid size");
  const int64_t pixels = int64_t(spec.width) * spec.height;
  if (pixels > pixelBudgetLeft)
    L.fail(what + " is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
           ", which exceeds the texture budget of " + std::to_string(pixelBudget) +
           " decoded pixels over all textures (raise it with --max-texture-pixels)");
  pixelBudgetLeft -= pixels;
  {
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
  const int nc = std::min(spec.nchannels, 4);
  std::vector<float> raw(static_cast<size_t>(pixels) * nc);
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, raw.data()))
    L.fail(what + " cannot be decoded: " + firstLine(in->geterror()));
  in->close();
  const bool eightBit = spec.format == OIIO::TypeDesc::UINT8;
  // For 8-bit images an exact table: each code value's EOTF evaluated in double.
  std::array<float, 256> lut{};
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(srgbToLinear(i / 255.0));
  auto decode = [&](float v) {
    if (eightBit) return lut[codeValueOf(v)];
    return static_cast<float>(srgbToLinear(std::clamp(static_cast<double>(v), 0.0, 1.0)));
  };
  Texture t;
  t.width = spec.width;
  t.height = spec.height;
  t.name = image.name.empty() ? image.uri : image.name;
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
  return t;
}

// ---------------------------------------------------------------------------------------------------------------

Scene buildScene(const std::string& file, const tinygltf::Model& model, const LoadContext& ctx, const LoadLimits& limits,
                 std::vector<std::string> warnings) {
  Loader L{file, model, warnings};
  Scene scene;
  scene.sourcePath = file;

  // Which nodes to draw: the default scene, or scene 0, or (no scenes at all) every root node.
  std::vector<int> roots;
  int sceneIndex = -1;
  if (!model.scenes.empty()) {
    sceneIndex = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (static_cast<size_t>(sceneIndex) >= model.scenes.size())
      L.fail("'scene' = " + std::to_string(sceneIndex) + " but the file has " + countOf(model.scenes.size(), "scenes"));
    roots = model.scenes[sceneIndex].nodes;
  } else if (!model.nodes.empty()) {
    std::vector<bool> isChild(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && static_cast<size_t>(c) < model.nodes.size()) isChild[c] = true;
    for (size_t i = 0; i < model.nodes.size(); ++i)
      if (!isChild[i]) roots.push_back(static_cast<int>(i));
    warnings.push_back("the file has no scenes: drawing every root node");
  }
  // A node may have at most one parent and appear in a scene at most once: anything else is a cycle or a DAG,
  // which glTF forbids (and which would make an unbounded or duplicated traversal).
  {
    std::vector<int> parent(model.nodes.size(), -1);
    for (size_t i = 0; i < model.nodes.size(); ++i)
      for (int c : model.nodes[i].children) {
        if (c < 0 || static_cast<size_t>(c) >= model.nodes.size())
          L.fail("node " + std::to_string(i) + " has child " + std::to_string(c) + ", but the file has " +
                 countOf(model.nodes.size(), "nodes"));
        if (static_cast<size_t>(c) == i) L.fail("node cycle: node " + std::to_string(i) + " is its own child");
        if (parent[c] >= 0)
          L.fail("node " + std::to_string(c) + " is used twice (child of nodes " + std::to_string(parent[c]) + " and " +
                 std::to_string(i) + "); a glTF node may have only one parent");
        parent[c] = static_cast<int>(i);
      }
    for (size_t i = 0; i < model.nodes.size(); ++i) {  // walk up from each node: a cycle never reaches a root
      size_t steps = 0;
      for (int p = parent[i]; p >= 0; p = parent[p])
        if (++steps > model.nodes.size()) L.fail("node cycle through node " + std::to_string(i));
    }
    std::set<int> seen;
    for (int r : roots) {
      if (r < 0 || static_cast<size_t>(r) >= model.nodes.size())
        L.fail("scene " + std::to_string(sceneIndex) + " refers to node " + std::to_string(r) + ", but the file has " +
               countOf(model.nodes.size(), "nodes"));
      if (parent[r] >= 0)
        L.fail("node " + std::to_string(r) + " is a scene root and also a child of node " + std::to_string(parent[r]));
      if (!seen.insert(r).second) L.fail("node " + std::to_string(r) + " is listed twice in scene " + std::to_string(sceneIndex));
    }
  }

  // Flatten the hierarchy (explicit stack: a crafted deep chain must not overflow the call stack).
  struct Instance {
    int node;
    glm::dmat4 worldFromNode;
  };
  std::vector<Instance> instances;
  {
    std::vector<Instance> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, glm::dmat4(1.0)});
    while (!stack.empty()) {
      Instance cur = stack.back();
      stack.pop_back();
      cur.worldFromNode = cur.worldFromNode * localTransform(L, model.nodes[cur.node], cur.node);
      instances.push_back(cur);
      const auto& children = model.nodes[cur.node].children;
      for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back({*it, cur.worldFromNode});
    }
  }

  // Triangle budget, from the declared counts, before any vertex is read.
  {
    uint64_t triangles = 0, vertices = 0, vertexTotal = 0;
    for (const Instance& inst : instances) {
      const int m = model.nodes[inst.node].mesh;
      if (m < 0) continue;
      if (static_cast<size_t>(m) >= model.meshes.size())
        L.fail("node " + std::to_string(inst.node) + " refers to mesh " + std::to_string(m) + ", but the file has " +
               countOf(model.meshes.size(), "meshes"));
      for (const auto& prim : model.meshes[m].primitives) {
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
        uint64_t n = 0;
        if (prim.indices >= 0) n = L.accessor(prim.indices, "mesh " + std::to_string(m) + " indices").count;
        else if (auto it = prim.attributes.find("POSITION"); it != prim.attributes.end())
          n = L.accessor(it->second, "mesh " + std::to_string(m) + " POSITION").count;
        triangles += n / 3;
        // Every attribute is read whole, so its declared count is budgeted too (an accessor without a bufferView
        // is all zeros and costs nothing in the file).
        for (const auto& [name, acc] : prim.attributes)
          if (name == "POSITION" || name == "NORMAL" || name == "TEXCOORD_0")
            vertices = std::max<uint64_t>(vertices, L.accessor(acc, "mesh " + std::to_string(m) + " " + name).count);
        vertexTotal += vertices;
        vertices = 0;
      }
    }
    if (triangles > static_cast<uint64_t>(limits.maxTriangles))
      L.fail("the scene has " + std::to_string(triangles) + " triangles, more than the triangle budget of " +
             std::to_string(limits.maxTriangles) + " (raise it with --max-triangles)");
    if (vertexTotal > 3 * static_cast<uint64_t>(limits.maxTriangles))
      L.fail("the scene's accessors declare " + std::to_string(vertexTotal) + " vertices, more than the budget of 3 x " +
             std::to_string(limits.maxTriangles) + " (raise it with --max-triangles)");
  }

  // Materials and their base-colour textures.
  int64_t pixelBudgetLeft = limits.maxTexturePixels;
  std::map<std::array<int, 3>, int> textureSlots;  // (image, wrapS, wrapT) -> Scene::textures index
  for (size_t mi = 0; mi < model.materials.size(); ++mi) {
    const tinygltf::Material& gm = model.materials[mi];
    const std::string what = "material " + std::to_string(mi) + (gm.name.empty() ? "" : " '" + gm.name + "'");
    Material m;
    m.name = gm.name.empty() ? "material" + std::to_string(mi) : gm.name;
    const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
    if (f.size() != 4) L.fail(what + ": baseColorFactor does not have 4 numbers");
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(f[c])) L.fail(what + ": baseColorFactor is not finite");
      m.baseColorFactor[c] = static_cast<float>(f[c]);
    }
    if (f[0] < 0 || f[1] < 0 || f[2] < 0 || f[0] > 1 || f[1] > 1 || f[2] > 1)
      warnings.push_back(what + ": baseColorFactor outside [0, 1] (albedo > 1 does not conserve energy)");
    if (gm.alphaMode == "MASK") m.alphaMode = AlphaMode::Mask;
    else if (gm.alphaMode == "BLEND") {
      m.alphaMode = AlphaMode::Blend;
      warnings.push_back(what + ": alphaMode BLEND is treated as opaque");
    } else if (gm.alphaMode != "OPAQUE" && !gm.alphaMode.empty())
      L.fail(what + ": unknown alphaMode '" + gm.alphaMode + "'");
    if (!std::isfinite(gm.alphaCutoff) || gm.alphaCutoff < 0) L.fail(what + ": alphaCutoff must be a finite number >= 0");
    m.alphaCutoff = static_cast<float>(gm.alphaCutoff);
    m.doubleSided = gm.doubleSided;
    const auto& bct = gm.pbrMetallicRoughness.baseColorTexture;
    if (bct.index >= 0) {
      if (static_cast<size_t>(bct.index) >= model.textures.size())
        L.fail(what + " refers to texture " + std::to_string(bct.index) + ", but the file has " +
               countOf(model.textures.size(), "textures"));
      if (bct.texCoord != 0) warnings.push_back(what + ": baseColorTexture uses TEXCOORD_" + std::to_string(bct.texCoord) + "; TEXCOORD_0 is used instead");
      if (bct.extensions.count("KHR_texture_transform")) warnings.push_back(what + ": KHR_texture_transform is ignored");
      const tinygltf::Texture& gt = model.textures[bct.index];
      if (gt.source < 0) {
        warnings.push_back(what + ": texture " + std::to_string(bct.index) + " has no image source: ignored");
      } else {
        if (static_cast<size_t>(gt.source) >= model.images.size())
          L.fail("texture " + std::to_string(bct.index) + " refers to image " + std::to_string(gt.source) +
                 ", but the file has " + countOf(model.images.size(), "images"));
        int ws = TINYGLTF_TEXTURE_WRAP_REPEAT, wt = TINYGLTF_TEXTURE_WRAP_REPEAT;
        if (gt.sampler >= 0) {
          if (static_cast<size_t>(gt.sampler) >= model.samplers.size())
            L.fail("texture " + std::to_string(bct.index) + " refers to sampler " + std::to_string(gt.sampler) +
                   ", but the file has " + countOf(model.samplers.size(), "samplers"));
          ws = model.samplers[gt.sampler].wrapS;
          wt = model.samplers[gt.sampler].wrapT;
        }
        const std::array<int, 3> key{gt.source, ws, wt};
        auto slot = textureSlots.find(key);
        if (slot == textureSlots.end()) {
          const tinygltf::Image& image = model.images[gt.source];
          auto enc = ctx.encodedImages.find(gt.source);
          if (enc == ctx.encodedImages.end() || enc->second.empty())
            L.fail("image " + std::to_string(gt.source) + (image.uri.empty() ? "" : " ('" + image.uri + "')") +
                   " used by " + what + " could not be read (missing or empty file)");
          // The same image under another sampler reuses the decoded texels.
          int sameImage = -1;
          for (const auto& [k, v] : textureSlots)
            if (k[0] == gt.source) sameImage = v;
          Texture t = sameImage >= 0 ? scene.textures[sameImage]
                                     : decodeTexture(L, enc->second, image, gt.source, pixelBudgetLeft, limits.maxTexturePixels);
          t.wrapS = wrapMode(ws);
          t.wrapT = wrapMode(wt);
          scene.textures.push_back(std::move(t));
          slot = textureSlots.emplace(key, static_cast<int>(scene.textures.size() - 1)).first;
        }
        m.baseColorTexture = slot->second;
      }
    }
    scene.materials.push_back(std::move(m));
  }
  int defaultMaterial = -1;
  auto materialIndex = [&](int gltfMaterial, const std::string& what) -> uint32_t {
    if (gltfMaterial >= 0) {
      if (static_cast<size_t>(gltfMaterial) >= model.materials.size())
        L.fail(what + " refers to material " + std::to_string(gltfMaterial) + ", but the file has " +
               countOf(model.materials.size(), "materials"));
      return static_cast<uint32_t>(gltfMaterial);
    }
    if (defaultMaterial < 0) {
      Material m;
      m.name = "default";  // glTF's default material: white, opaque, single-sided
      scene.materials.push_back(m);
      defaultMaterial = static_cast<int>(scene.materials.size() - 1);
    }
    return static_cast<uint32_t>(defaultMaterial);
  };

  // Geometry, lights and cameras per node instance.
  std::set<std::pair<int, int>> warnedModes;
  size_t degenerate = 0;
  bool warnedSkin = false, warnedMorph = false;
  for (const Instance& inst : instances) {
    const tinygltf::Node& node = model.nodes[inst.node];
    const glm::dmat4& M = inst.worldFromNode;
    const glm::dmat3 M3(M);
    const double det = glm::determinant(M3);
    const glm::dmat3 normalFromLocal = std::abs(det) > 0 ? glm::transpose(glm::inverse(M3)) : glm::dmat3(1.0);
    const std::string nodeWhat = "node " + std::to_string(inst.node) + (node.name.empty() ? "" : " '" + node.name + "'");

    if (node.mesh >= 0) {
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      if (node.skin >= 0 && !warnedSkin) {
        warnings.push_back(nodeWhat + ": skinning is ignored (the bind pose is drawn)");
        warnedSkin = true;
      }
      if (std::abs(det) == 0.0) warnings.push_back(nodeWhat + ": its transform is singular (the mesh collapses)");
      for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
        const tinygltf::Primitive& prim = mesh.primitives[pi];
        const std::string what = "mesh " + std::to_string(node.mesh) + " primitive " + std::to_string(pi);
        const int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES) {
          if (warnedModes.insert({node.mesh, mode}).second) {
            static const char* names[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP", "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
            warnings.push_back(what + ": mode " + (mode >= 0 && mode <= 6 ? names[mode] : std::to_string(mode)) +
                               " is not supported (only TRIANGLES): skipped");
          }
          continue;
        }
        if (!prim.targets.empty() && !warnedMorph) {
          warnings.push_back(what + ": morph targets are ignored (the base shape is drawn)");
          warnedMorph = true;
        }
        auto posIt = prim.attributes.find("POSITION");
        if (posIt == prim.attributes.end()) {
          warnings.push_back(what + " has no POSITION: skipped");
          continue;
        }
        const size_t declared = L.accessor(posIt->second, what + " POSITION").count;
        for (const char* name : {"NORMAL", "TEXCOORD_0"})
          if (auto it = prim.attributes.find(name); it != prim.attributes.end() &&
                                                    L.accessor(it->second, what + " " + name).count != declared)
            L.fail(what + ": " + name + " has " + std::to_string(L.accessor(it->second, what).count) +
                   " elements but POSITION has " + std::to_string(declared));
        const std::vector<float> pos = L.readFloats(posIt->second, 3, false, what + " POSITION");
        const size_t vertexCount = pos.size() / 3;
        for (float v : pos)
          if (!std::isfinite(v)) L.fail(what + " POSITION holds a non-finite value (NaN or Inf)");
        std::vector<float> nrm, uv;
        if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) {
          nrm = L.readFloats(it->second, 3, false, what + " NORMAL");
          if (nrm.size() / 3 != vertexCount) L.fail(what + ": NORMAL count differs from POSITION count");
        }
        if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
          uv = L.readFloats(it->second, 2, true, what + " TEXCOORD_0");
          if (uv.size() / 2 != vertexCount) L.fail(what + ": TEXCOORD_0 count differs from POSITION count");
          for (float v : uv)
            if (!std::isfinite(v)) L.fail(what + " TEXCOORD_0 holds a non-finite value");
        }
        std::vector<uint32_t> idx;
        if (prim.indices >= 0) {
          idx = L.readIndices(prim.indices, what + " indices");
          if (idx.size() % 3 != 0)
            L.fail(what + ": " + std::to_string(idx.size()) + " indices is not a multiple of 3 (TRIANGLES)");
          for (size_t k = 0; k < idx.size(); ++k)
            if (idx[k] >= vertexCount)
              L.fail(what + ": index " + std::to_string(idx[k]) + " at position " + std::to_string(k) +
                     " is out of range (" + std::to_string(vertexCount) + " vertices)");
        } else {
          if (vertexCount % 3 != 0)
            L.fail(what + ": " + std::to_string(vertexCount) + " vertices (non-indexed) is not a multiple of 3 (TRIANGLES)");
          idx.resize(vertexCount);
          for (size_t k = 0; k < vertexCount; ++k) idx[k] = static_cast<uint32_t>(k);
        }
        const uint32_t material = materialIndex(prim.material, what);
        if (scene.positions.size() + (nrm.empty() ? idx.size() : vertexCount) > UINT32_MAX)
          L.fail("the scene has more than 2^32 vertices");

        auto worldPos = [&](uint32_t v) {
          const glm::dvec4 p = M * glm::dvec4(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0);
          for (int c = 0; c < 3; ++c)
            if (!(std::fabs(p[c]) <= kMaxWorldCoordinate)) {
              char at[96];
              std::snprintf(at, sizeof at, "(%g, %g, %g)", p.x, p.y, p.z);
              L.fail(what + ": a vertex lies at " + at + " after its node transforms, beyond the +-1e16 rsmref "
                            "can trace (the scene's units or a node's scale are wrong)");
            }
          return glm::vec3(p);
        };
        auto worldUv = [&](uint32_t v) { return uv.empty() ? glm::vec2(0.0f) : glm::vec2(uv[2 * v], uv[2 * v + 1]); };
        const bool flip = det < 0;  // a mirroring transform reverses the winding; flip it back
        const size_t triangles = idx.size() / 3;
        if (!nrm.empty()) {
          const uint32_t base = static_cast<uint32_t>(scene.positions.size());
          const size_t firstIndex = scene.indices.size();
          for (uint32_t v = 0; v < vertexCount; ++v) {
            const glm::vec3 p = worldPos(v);
            glm::dvec3 n = normalFromLocal * glm::dvec3(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
            const double len = glm::length(n);
            scene.positions.push_back(p);
            scene.normals.push_back(std::isfinite(len) && len > 0 ? glm::vec3(n / len) : glm::vec3(0.0f));
            scene.texcoords.push_back(worldUv(v));
          }
          for (size_t t = 0; t < triangles; ++t) {
            uint32_t a = base + idx[3 * t], b = base + idx[3 * t + 1], c = base + idx[3 * t + 2];
            if (flip) std::swap(b, c);
            scene.indices.insert(scene.indices.end(), {a, b, c});
            scene.triangleMaterial.push_back(material);
            // A zero or non-finite normal in the file: fall back to the face normal.
            const glm::vec3 face = glm::cross(scene.positions[b] - scene.positions[a], scene.positions[c] - scene.positions[a]);
            const float fl = glm::length(face);
            for (uint32_t v : {a, b, c})
              if (scene.normals[v] == glm::vec3(0.0f)) scene.normals[v] = fl > 0 ? face / fl : glm::vec3(0, 0, 1);
          }
          weldVertices(scene, base, firstIndex);
        } else {
          // No NORMAL: the glTF spec asks for flat normals, so every triangle gets its own three vertices.
          for (size_t t = 0; t < triangles; ++t) {
            uint32_t ia = idx[3 * t], ib = idx[3 * t + 1], ic = idx[3 * t + 2];
            if (flip) std::swap(ib, ic);
            const glm::vec3 pa = worldPos(ia), pb = worldPos(ib), pc = worldPos(ic);
            const glm::vec3 face = glm::cross(pb - pa, pc - pa);
            const float fl = glm::length(face);
            if (!(fl > 0)) ++degenerate;
            const glm::vec3 n = fl > 0 ? face / fl : glm::vec3(0, 0, 1);
            const uint32_t base = static_cast<uint32_t>(scene.positions.size());
            for (uint32_t v : {ia, ib, ic}) {
              scene.positions.push_back(v == ia ? pa : v == ib ? pb : pc);
              scene.normals.push_back(n);
              scene.texcoords.push_back(worldUv(v));
            }
            scene.indices.insert(scene.indices.end(), {base, base + 1, base + 2});
            scene.triangleMaterial.push_back(material);
          }
        }
      }
    }

    if (node.camera >= 0) {
      if (static_cast<size_t>(node.camera) >= model.cameras.size())
        L.fail(nodeWhat + " refers to camera " + std::to_string(node.camera) + ", but the file has " +
               countOf(model.cameras.size(), "cameras"));
      const tinygltf::Camera& gc = model.cameras[node.camera];
      if (gc.type != "perspective") {
        warnings.push_back("camera " + std::to_string(node.camera) + ": type '" + gc.type + "' is not supported (only perspective): skipped");
      } else {
        const auto& pc = gc.perspective;
        if (!std::isfinite(pc.yfov) || pc.yfov <= 0 || pc.yfov >= M_PI)
          L.fail("camera " + std::to_string(node.camera) + ": yfov " + std::to_string(pc.yfov) + " is not in (0, pi)");
        if (!std::isfinite(pc.aspectRatio) || pc.aspectRatio < 0)
          L.fail("camera " + std::to_string(node.camera) + ": aspectRatio is not a positive number");
        if (!std::isfinite(pc.znear) || pc.znear < 0 || !std::isfinite(pc.zfar) || pc.zfar < 0 ||
            (pc.zfar > 0 && pc.zfar <= pc.znear))
          L.fail("camera " + std::to_string(node.camera) + ": znear/zfar are invalid");
        Camera c;
        c.name = gc.name.empty() ? "camera" + std::to_string(node.camera) : gc.name;
        const glm::dvec3 eye = glm::dvec3(M * glm::dvec4(0, 0, 0, 1));
        const glm::dvec3 forward = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));
        const glm::dvec3 up = glm::dvec3(M * glm::dvec4(0, 1, 0, 0));
        if (!(glm::length(forward) > 0) || !(glm::length(up) > 0))
          L.fail(nodeWhat + ": the camera's transform is singular");
        c.eye = glm::vec3(eye);
        c.target = glm::vec3(eye + glm::normalize(forward));
        c.up = glm::vec3(glm::normalize(up));
        c.yfov = static_cast<float>(pc.yfov);
        // Long side 512 pixels at the file's aspect ratio (square when absent).
        const double aspect = pc.aspectRatio > 0 ? pc.aspectRatio : 1.0;
        if (aspect >= 1) {
          c.width = 512;
          c.height = std::max(1, static_cast<int>(std::lround(512 / aspect)));
        } else {
          c.height = 512;
          c.width = std::max(1, static_cast<int>(std::lround(512 * aspect)));
        }
        c.znear = static_cast<float>(pc.znear);
        c.zfar = static_cast<float>(pc.zfar);
        scene.cameras.push_back(c);
      }
    }

    if (auto ext = node.extensions.find("KHR_lights_punctual"); ext != node.extensions.end()) {
      const tinygltf::Value& v = ext->second;
      if (!v.IsObject() || !v.Has("light") || !v.Get("light").IsNumber())
        L.fail(nodeWhat + ": KHR_lights_punctual has no light index");
      const int li = v.Get("light").GetNumberAsInt();
      if (li < 0 || static_cast<size_t>(li) >= model.lights.size())
        L.fail(nodeWhat + " refers to light " + std::to_string(li) + ", but the file has " + countOf(model.lights.size(), "lights"));
      const tinygltf::Light& gl = model.lights[li];
      const std::string what = "light " + std::to_string(li) + (gl.name.empty() ? "" : " '" + gl.name + "'");
      if (gl.type != "spot" && gl.type != "directional") {
        warnings.push_back(what + ": type '" + gl.type + "' is not supported (an RSM needs a spot or directional light): skipped");
      } else {
        Light l;
        l.name = gl.name.empty() ? "light" + std::to_string(li) : gl.name;
        l.type = gl.type == "spot" ? LightType::Spot : LightType::Directional;
        if (!gl.color.empty()) {
          if (gl.color.size() != 3) L.fail(what + ": color does not have 3 numbers");
          for (int c = 0; c < 3; ++c) {
            if (!std::isfinite(gl.color[c]) || gl.color[c] < 0) L.fail(what + ": color must be finite and >= 0");
            l.color[c] = static_cast<float>(gl.color[c]);
          }
        }
        if (!std::isfinite(gl.intensity) || gl.intensity < 0) L.fail(what + ": intensity must be finite and >= 0");
        l.intensity = static_cast<float>(gl.intensity);  // read radiometrically: W/sr (spot) or W/m² (directional)
        const glm::dvec3 dir = glm::dvec3(M * glm::dvec4(0, 0, -1, 0));  // lights shine down their local -Z
        if (!(glm::length(dir) > 0) || !std::isfinite(glm::length(dir))) L.fail(nodeWhat + ": the light's transform is singular");
        l.direction = glm::vec3(glm::normalize(dir));
        l.position = glm::vec3(M * glm::dvec4(0, 0, 0, 1));
        if (l.type == LightType::Spot) {
          const double inner = gl.spot.innerConeAngle, outer = gl.spot.outerConeAngle;
          if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= 0 || inner > outer ||
              outer > M_PI / 2 + 1e-9)
            L.fail(what + ": cone angles must satisfy 0 <= innerConeAngle <= outerConeAngle <= pi/2 (got " +
                   std::to_string(inner) + ", " + std::to_string(outer) + ")");
          l.innerConeAngle = static_cast<float>(inner);
          l.outerConeAngle = static_cast<float>(outer);
        }
        if (gl.range > 0) warnings.push_back(what + ": range is ignored (physical inverse-square falloff)");
        scene.lights.push_back(l);
      }
    }
  }
  if (degenerate > 0) warnings.push_back(std::to_string(degenerate) + " degenerate (zero-area) triangles");

  // Real scenes converted from Mitsuba carry their sun only in scenes[0].extras (../shared/scenes/README.md).
  if (scene.lights.empty() && sceneIndex >= 0) {
    const tinygltf::Value& extras = model.scenes[sceneIndex].extras;
    if (extras.IsObject() && extras.Has("mitsuba_emitters") && extras.Get("mitsuba_emitters").IsArray()) {
      const tinygltf::Value& emitters = extras.Get("mitsuba_emitters");
      for (size_t i = 0; i < emitters.ArrayLen(); ++i) {
        const tinygltf::Value& e = emitters.Get(static_cast<int>(i));
        if (!e.IsObject() || !e.Has("type") || !e.Get("type").IsString() || e.Get("type").Get<std::string>() != "sunsky")
          continue;
        const tinygltf::Value& d = e.Get("sunDirection");
        if (!d.IsArray() || d.ArrayLen() != 3) continue;
        glm::dvec3 towardsSun;
        bool ok = true;
        for (int c = 0; c < 3; ++c) {
          ok = ok && d.Get(c).IsNumber();
          towardsSun[c] = d.Get(c).GetNumberAsDouble();
        }
        if (!ok || !(glm::length(towardsSun) > 0) || !std::isfinite(glm::length(towardsSun))) continue;
        Light l;
        l.name = "sun (scenes[" + std::to_string(sceneIndex) + "].extras.mitsuba_emitters)";
        l.type = LightType::Directional;
        l.direction = glm::vec3(-glm::normalize(towardsSun));  // Mitsuba gives the direction towards the sun
        l.intensity = 1.0f;
        scene.lights.push_back(l);
        warnings.push_back("no KHR_lights_punctual light: using the Mitsuba sun direction from scenes[" +
                           std::to_string(sceneIndex) + "].extras as a directional light of 1 W/m² (set the intensity in a setup file)");
        break;
      }
    }
  }

  if (scene.materials.empty()) {
    Material m;
    m.name = "default";
    scene.materials.push_back(m);
  }
  for (const glm::vec3& p : scene.positions) scene.bounds.extend(p);
  if (scene.indices.empty()) warnings.push_back("the scene has no triangles");
  scene.warnings = std::move(warnings);
  return scene;
}

}  // namespace

Scene loadGltf(const std::string& path, const LoadLimits& limits) {
  std::vector<unsigned char> bytes;
  std::string problem;
  if (!readWholeFile(path, bytes, problem)) throw InputError(path, problem);
  if (bytes.empty()) throw InputError(path, "empty file");
  if (bytes.size() > 0xFFFFFFF0ull) throw InputError(path, "larger than 4 GiB, which tinygltf cannot read");

  const fs::path baseDir = fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  const bool isGlb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".glb" && !isGlb) throw InputError(path, "not a GLB file (it does not start with the 'glTF' magic)");

  std::string jsonText;
  int64_t binChunkSize = -1;
  if (isGlb) {
    // GLB container (glTF 2.0 spec, section 4.4): 12-byte header, a JSON chunk, an optional BIN chunk.
    if (bytes.size() < 20) throw InputError(path, "truncated GLB: " + std::to_string(bytes.size()) + " bytes, the header alone needs 20");
    const uint32_t version = readU32(&bytes[4]), length = readU32(&bytes[8]);
    if (version != 2) throw InputError(path, "GLB version " + std::to_string(version) + " is not supported (only 2)");
    if (length > bytes.size())
      throw InputError(path, "truncated GLB: the header declares " + std::to_string(length) + " bytes but the file has " +
                                 std::to_string(bytes.size()));
    if (length < 20) throw InputError(path, "GLB header declares an impossible length " + std::to_string(length));
    const uint32_t jsonLength = readU32(&bytes[12]), jsonType = readU32(&bytes[16]);
    if (jsonType != 0x4E4F534Au) throw InputError(path, "GLB: the first chunk is not JSON");
    if (uint64_t(20) + jsonLength > length)
      throw InputError(path, "truncated GLB: the JSON chunk (" + std::to_string(jsonLength) + " bytes) runs past the end");
    jsonText.assign(reinterpret_cast<const char*>(&bytes[20]), jsonLength);
    const uint64_t next = (uint64_t(20) + jsonLength + 3) & ~uint64_t(3);
    if (next + 8 <= length) {
      const uint32_t binLength = readU32(&bytes[next]), binType = readU32(&bytes[next + 4]);
      if (binType == 0x004E4942u) {
        if (next + 8 + binLength > length)
          throw InputError(path, "truncated GLB: the BIN chunk (" + std::to_string(binLength) + " bytes) runs past the end");
        binChunkSize = binLength;
      }
    }
    if (binChunkSize < 0) binChunkSize = 0;
  } else {
    jsonText.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }

  std::vector<std::string> warnings, inputFiles{path};
  {
    json root;
    try {
      root = json::parse(jsonText);
    } catch (const json::exception& e) {
      std::string what = e.what();
      if (what.rfind("[json.exception.", 0) == 0 && what.find("] ") != std::string::npos) what = what.substr(what.find("] ") + 2);
      throw InputError(path, "not valid glTF JSON: " + firstLine(what));
    }
    prevalidateJson(path, root, baseDir, isGlb ? binChunkSize : -1, warnings, inputFiles);
  }

  tinygltf::Model model;
  LoadContext ctx;
  std::string err, warn;
  bool ok = false;
  try {
    tinygltf::TinyGLTF gltf;
    tinygltf::FsCallbacks callbacks{&fsFileExists, &fsExpandFilePath, &fsReadWholeFile, &fsWriteWholeFile, nullptr};
    gltf.SetFsCallbacks(callbacks);
    gltf.SetImageLoader(&keepEncodedImage, &ctx);
    const std::string base = baseDir.string();
    if (isGlb)
      ok = gltf.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), base);
    else
      ok = gltf.LoadASCIIFromString(&model, &err, &warn, jsonText.data(), static_cast<unsigned int>(jsonText.size()), base);
  } catch (const std::bad_alloc&) {
    throw InputError(path, "tinygltf ran out of memory parsing the file (malformed?)");
  } catch (const std::exception& e) {
    throw InputError(path, "tinygltf failed: " + firstLine(e.what()));
  }
  if (!ok) throw InputError(path, firstLine(err.empty() ? std::string("tinygltf could not parse the file") : err));
  for (const std::string& w : lines(warn)) warnings.push_back("tinygltf: " + w);
  for (const std::string& e : lines(err)) warnings.push_back("tinygltf: " + e);
  for (const std::string& used : model.extensionsUsed)
    if (used != "KHR_lights_punctual" && used != "KHR_materials_emissive_strength")
      warnings.push_back("extension " + used + " is used by the file but ignored");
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
