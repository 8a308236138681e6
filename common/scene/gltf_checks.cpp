#include "common/scene/gltf_checks.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <set>

#include "common/core/error.h"

namespace rsmref::gltf {

namespace fs = std::filesystem;
using nlohmann::json;

std::string firstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

std::string shownUri(const std::string& uri) {
  constexpr size_t kShown = 48;
  if (uri.size() <= kShown + 16) return uri;
  return uri.substr(0, kShown) + "... (" + std::to_string(uri.size()) + " characters)";
}

std::string shortenDataUris(const std::string& message) {
  std::string out;
  size_t at = 0;
  for (size_t d; (d = message.find("data:", at)) != std::string::npos;) {
    const size_t end = std::min(message.find_first_of(" \t\r\n\"'", d), message.size());
    out += message.substr(at, d - at) + shownUri(message.substr(d, end - d));
    at = end;
  }
  return out + message.substr(std::min(at, message.size()));
}

std::string countOf(size_t n, const char* noun) {
  return n == 0 ? std::string("no ") + noun : std::to_string(n) + " " + noun;
}

bool isInsideFolder(const fs::path& path, const fs::path& folder) {
  auto p = path.begin();
  for (auto f = folder.begin(); f != folder.end(); ++f, ++p) {
    if (f->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *f) return false;
  }
  return true;
}

namespace {

uint32_t readU32(const unsigned char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // GLB is little-endian, as is every platform we build on
}

}  // namespace

GlbChunks readGlbChunks(const std::string& path, const std::vector<unsigned char>& bytes) {
  if (bytes.size() < 20)
    throw InputError(path, "truncated GLB: " + std::to_string(bytes.size()) + " bytes, the header alone needs 20");
  const uint32_t version = readU32(&bytes[4]), length = readU32(&bytes[8]);
  if (version != 2) throw InputError(path, "GLB version " + std::to_string(version) + " is not supported (only 2)");
  if (length > bytes.size())
    throw InputError(path, "truncated GLB: the header declares " + std::to_string(length) + " bytes but the file has " +
                               std::to_string(bytes.size()));
  if (length < 20) throw InputError(path, "GLB header declares an impossible length " + std::to_string(length));
  const uint32_t jsonLength = readU32(&bytes[12]), jsonType = readU32(&bytes[16]);
  if (jsonType != 0x4E4F534Au) throw InputError(path, "GLB: the first chunk is not JSON");
  if (uint64_t(20) + jsonLength > length)
    throw InputError(path,
                     "truncated GLB: the JSON chunk (" + std::to_string(jsonLength) + " bytes) runs past the end");
  GlbChunks out;
  out.json.assign(reinterpret_cast<const char*>(&bytes[20]), jsonLength);
  const uint64_t next = (uint64_t(20) + jsonLength + 3) & ~uint64_t(3);
  if (next + 8 <= length) {
    const uint32_t binLength = readU32(&bytes[next]), binType = readU32(&bytes[next + 4]);
    if (binType == 0x004E4942u) {
      if (next + 8 + binLength > length)
        throw InputError(path,
                         "truncated GLB: the BIN chunk (" + std::to_string(binLength) + " bytes) runs past the end");
      out.binChunkSize = binLength;
    }
  }
  return out;
}

namespace {

// ---------------------------------------------------------------------------------------------------------------
// URI checks

// Refuses a file named by the glTF that resolves outside the scene's folder (a symbolic link inside the folder to
// a file or folder outside it). A missing file passes here; the caller reports it.
void requireInsideSceneFolder(const std::string& file, const std::string& what, const std::string& uri,
                              const fs::path& target, const fs::path& sceneDir) {
  std::error_code ec;
  const fs::path real = fs::canonical(target, ec);
  if (ec || isInsideFolder(real, sceneDir)) return;
  throw InputError(file, what + " URI '" + shownUri(uri) + "' resolves to " + real.string() +
                             ", outside the scene's folder " + sceneDir.string() +
                             " (through a symbolic link): only files inside it may be referenced");
}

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

std::string absolutePathProblem(const std::string& what, const std::string& uri) {
  return what + " URI '" + shownUri(uri) +
         "' is an absolute path: only paths relative to the scene's folder are allowed";
}

// Refuses a URI with a scheme (letters/digits/+/-/. followed by ':' before any '/'): a drive letter, a remote
// URL or any other scheme.
void refuseScheme(const std::string& file, const std::string& what, const std::string& uri) {
  const size_t colon = uri.find(':');
  const size_t slash = uri.find('/');
  if (colon == std::string::npos || !(slash == std::string::npos || colon < slash) || colon == 0) return;
  const std::string scheme = uri.substr(0, colon);
  const bool isScheme = std::all_of(scheme.begin(), scheme.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.';
  });
  if (!isScheme) return;
  if (scheme.size() == 1) throw InputError(file, absolutePathProblem(what, uri));
  std::string lower = scheme;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "http" || lower == "https" || lower == "ftp")
    throw InputError(file,
                     what + " URI '" + shownUri(uri) +
                         "' is remote: rsmref never downloads; fetch the file and refer to it by a relative path");
  throw InputError(file, what + " URI '" + shownUri(uri) + "' uses the scheme '" + scheme +
                             ":': only relative paths and data: URIs are allowed");
}

// Checks a buffer or image URI. Returns the decoded relative path ("" for a data: URI), or throws. baseDir is the
// scene's folder, resolved (fs::canonical): an existing file must resolve inside it.
std::string checkUri(const std::string& file, const std::string& what, const std::string& uri,
                     const fs::path& baseDir) {
  if (uri.rfind("data:", 0) == 0) return "";
  refuseScheme(file, what, uri);
  if (!uri.empty() && (uri[0] == '/' || uri[0] == '\\')) throw InputError(file, absolutePathProblem(what, uri));
  std::string decoded;
  if (!percentDecode(uri, decoded))
    throw InputError(file, what + " URI '" + shownUri(uri) + "' has a malformed percent-escape");
  if (decoded.empty()) throw InputError(file, what + " has an empty URI");
  if (decoded.find('\0') != std::string::npos)
    throw InputError(file, what + " URI '" + shownUri(uri) + "' contains a NUL character");
  if (decoded[0] == '/' || decoded[0] == '\\') throw InputError(file, absolutePathProblem(what, uri));
  const fs::path rel = fs::path(decoded).lexically_normal();
  if (rel.is_absolute() || (!rel.empty() && *rel.begin() == ".."))
    throw InputError(
        file, what + " URI '" + shownUri(uri) + "' escapes the scene's folder: only files inside it may be referenced");
  requireInsideSceneFolder(file, what, uri, baseDir / rel, baseDir);
  return decoded;
}

// ---------------------------------------------------------------------------------------------------------------
// JSON checks

bool isNonNegativeInteger(const json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<int64_t>() >= 0);
}

uint64_t sizeField(const std::string& file, const json& obj, const char* key, const std::string& what, bool required,
                   uint64_t fallback = 0) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) throw InputError(file, what + " has no '" + key + "'");
    return fallback;
  }
  if (!isNonNegativeInteger(*it) || it->get<uint64_t>() > (uint64_t(1) << 53))
    throw InputError(file, what + " '" + key + "' = " + it->dump() + " is not a valid size");
  return it->get<uint64_t>();
}

// An index field (obj[key] < count), or -1 where absent.
int64_t indexField(const std::string& file, const json& obj, const char* key, const std::string& what, size_t count) {
  auto it = obj.find(key);
  if (it == obj.end()) return -1;
  if (!isNonNegativeInteger(*it) || it->get<uint64_t>() >= count)
    throw InputError(file, what + " refers to " + key + " " + it->dump() +
                               (count == 0 ? ", but the file has none"
                                           : ", but the file has only " + std::to_string(count) + " (0.." +
                                                 std::to_string(count - 1) + ")"));
  return it->get<int64_t>();
}

// root[key] as an array of objects, or null where absent.
const json* objectArray(const std::string& file, const json& root, const char* key) {
  auto it = root.find(key);
  if (it == root.end()) return nullptr;
  if (!it->is_array()) throw InputError(file, std::string("'") + key + "' is not an array");
  for (size_t i = 0; i < it->size(); ++i)
    if (!(*it)[i].is_object())
      throw InputError(file, std::string(key) + "[" + std::to_string(i) + "] is not an object");
  return &*it;
}

std::string extensionAdvice(const std::string& name) {
  if (name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression" || name == "KHR_meshopt_compression")
    return "requires " + name +
           " (compressed geometry), which rsmref does not decode: decompress the file first, "
           "e.g. with `gltf-transform copy in.glb out.glb` (glTF-Transform writes uncompressed meshes)";
  if (name == "KHR_texture_basisu" || name == "EXT_texture_webp" || name == "EXT_texture_avif")
    return "requires " + name + " (a texture format rsmref does not decode): convert the textures to PNG/JPEG first";
  return "requires the extension " + name + ", which rsmref does not support";
}

void checkRequiredExtensions(const std::string& file, const json& root) {
  static const std::set<std::string> supported = {"KHR_lights_punctual", "KHR_materials_emissive_strength"};
  auto it = root.find("extensionsRequired");
  if (it == root.end()) return;
  if (!it->is_array()) throw InputError(file, "'extensionsRequired' is not an array");
  for (const auto& e : *it) {
    if (!e.is_string()) throw InputError(file, "'extensionsRequired' holds a non-string");
    if (!supported.count(e.get<std::string>())) throw InputError(file, extensionAdvice(e.get<std::string>()));
  }
}

// Where the JSON's files are: baseDir as spelled (for the messages), sceneDir resolved (for the URI checks).
struct Folders {
  const fs::path& baseDir;
  const fs::path& sceneDir;
};

// One buffer with a uri: a data: URI, or a file inside the scene's folder that holds its declared length.
void checkBufferFile(const std::string& file, const std::string& what, const json& uri, uint64_t length,
                     const Folders& dirs, std::vector<std::string>& inputFiles) {
  if (!uri.is_string()) throw InputError(file, what + " 'uri' is not a string");
  const std::string rel = checkUri(file, what, uri.get<std::string>(), dirs.sceneDir);
  if (rel.empty()) return;
  std::error_code ec;
  const fs::path p = dirs.baseDir / rel;
  if (!fs::is_regular_file(p, ec))
    throw InputError(file,
                     what + ": its file '" + rel + "' is missing (expected next to the glTF, at " + p.string() + ")");
  inputFiles.push_back(p.string());
  const uint64_t onDisk = fs::file_size(p, ec);
  if (!ec && onDisk < length)
    throw InputError(file, what + ": '" + rel + "' holds " + std::to_string(onDisk) + " bytes but " +
                               std::to_string(length) + " are declared (truncated file?)");
}

// The buffers' declared lengths, after checking each one's source.
std::vector<uint64_t> checkBuffers(const std::string& file, const json& root, const Folders& dirs, int64_t binChunkSize,
                                   std::vector<std::string>& inputFiles) {
  std::vector<uint64_t> bufferLengths;
  const json* buffers = objectArray(file, root, "buffers");
  if (!buffers) return bufferLengths;
  for (size_t i = 0; i < buffers->size(); ++i) {
    const json& b = (*buffers)[i];
    const std::string what = "buffer " + std::to_string(i);
    const uint64_t length = sizeField(file, b, "byteLength", what, true);
    bufferLengths.push_back(length);
    auto uri = b.find("uri");
    if (uri != b.end()) {
      checkBufferFile(file, what, *uri, length, dirs, inputFiles);
      continue;
    }
    if (binChunkSize < 0 || i != 0)
      throw InputError(file, what + " has no 'uri' (only the first buffer of a .glb may use the BIN chunk)");
    if (length > static_cast<uint64_t>(binChunkSize))
      throw InputError(file, what + " declares " + std::to_string(length) + " bytes but the GLB BIN chunk holds " +
                                 std::to_string(binChunkSize));
  }
  return bufferLengths;
}

// The number of buffer views, after checking that each lies inside its buffer.
size_t checkBufferViews(const std::string& file, const json& root, const std::vector<uint64_t>& bufferLengths) {
  const json* views = objectArray(file, root, "bufferViews");
  if (!views) return 0;
  for (size_t i = 0; i < views->size(); ++i) {
    const json& v = (*views)[i];
    const std::string what = "bufferView " + std::to_string(i);
    if (v.find("buffer") == v.end()) throw InputError(file, what + " has no 'buffer'");
    const int64_t b = indexField(file, v, "buffer", what, bufferLengths.size());
    const uint64_t offset = sizeField(file, v, "byteOffset", what, false, 0);
    const uint64_t length = sizeField(file, v, "byteLength", what, true);
    if (offset + length > bufferLengths[b])
      throw InputError(file, what + " (bytes " + std::to_string(offset) + ".." + std::to_string(offset + length) +
                                 ") runs past the end of buffer " + std::to_string(b) + " (" +
                                 std::to_string(bufferLengths[b]) + " bytes)");
  }
  return views->size();
}

void checkAccessors(const std::string& file, const json& root, size_t viewCount) {
  const json* accessors = objectArray(file, root, "accessors");
  if (!accessors) return;
  for (size_t i = 0; i < accessors->size(); ++i) {
    const json& a = (*accessors)[i];
    indexField(file, a, "bufferView", "accessor " + std::to_string(i), viewCount);
    sizeField(file, a, "count", "accessor " + std::to_string(i), true);
    sizeField(file, a, "byteOffset", "accessor " + std::to_string(i), false);
  }
}

void checkImages(const std::string& file, const json& root, size_t viewCount, const Folders& dirs,
                 std::vector<std::string>& warnings, std::vector<std::string>& inputFiles) {
  const json* images = objectArray(file, root, "images");
  if (!images) return;
  for (size_t i = 0; i < images->size(); ++i) {
    const json& im = (*images)[i];
    const std::string what = "image " + std::to_string(i);
    indexField(file, im, "bufferView", what, viewCount);
    auto uri = im.find("uri");
    if (uri == im.end()) continue;
    if (!uri->is_string()) throw InputError(file, what + " 'uri' is not a string");
    const std::string rel = checkUri(file, what, uri->get<std::string>(), dirs.sceneDir);
    std::error_code ec;
    if (!rel.empty() && !fs::is_regular_file(dirs.baseDir / rel, ec))
      warnings.push_back(what + ": file '" + rel + "' is missing");
    else if (!rel.empty())
      inputFiles.push_back((dirs.baseDir / rel).string());
  }
}

}  // namespace

void prevalidateJson(const std::string& file, const json& root, const fs::path& baseDir, const fs::path& sceneDir,
                     int64_t binChunkSize, std::vector<std::string>& warnings, std::vector<std::string>& inputFiles) {
  if (!root.is_object()) throw InputError(file, "the glTF JSON is not an object");
  checkRequiredExtensions(file, root);
  const Folders dirs{baseDir, sceneDir};
  const std::vector<uint64_t> bufferLengths = checkBuffers(file, root, dirs, binChunkSize, inputFiles);
  const size_t viewCount = checkBufferViews(file, root, bufferLengths);
  checkAccessors(file, root, viewCount);
  checkImages(file, root, viewCount, dirs, warnings, inputFiles);
}

}  // namespace rsmref::gltf
