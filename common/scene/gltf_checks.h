#pragma once
// The glTF loader's checks before tinygltf is allowed to open anything (gltf_loader.h): the GLB container, the
// JSON's sizes and index ranges, and every buffer and image URI (no absolute, remote or escaping paths, no
// symbolic link out of the scene's folder). Each throws InputError(file, problem). Internal to common/scene.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rsmref::gltf {

// Files a glTF may name, and the glTF itself: regular files (never a device or a FIFO) of at most 4 GiB, which is
// what tinygltf can read.
constexpr uint64_t kMaxGltfFileBytes = 0xFFFFFFF0ull;

// The first line of s, without trailing spaces or carriage returns.
std::string firstLine(const std::string& s);

// A data: URI shortened for a message ("data:application/octet-stream;base64,AAAA… (83886120 characters)"):
// the whole of one may be many megabytes.
std::string shownUri(const std::string& uri);

// A message of tinygltf's with every data: URI in it shortened (it quotes a URI it failed to decode whole).
std::string shortenDataUris(const std::string& message);

// "3 accessors", "no accessors"
std::string countOf(size_t n, const char* noun);

// True when path (resolved, symbolic links followed) lies inside folder (resolved).
bool isInsideFolder(const std::filesystem::path& path, const std::filesystem::path& folder);

// A GLB file's JSON chunk and the length of its BIN chunk (0 where it has none), after checking the container
// (glTF 2.0 spec, section 4.4: a 12-byte header, a JSON chunk, an optional BIN chunk).
struct GlbChunks {
  std::string json;
  int64_t binChunkSize = 0;
};
GlbChunks readGlbChunks(const std::string& file, const std::vector<unsigned char>& bytes);

// Validates the glTF JSON before tinygltf sees it: sizes, index ranges and URIs. binChunkSize: the GLB BIN chunk's
// length, or -1 for a .gltf. Appends the files the glTF names to inputFiles, and warnings for missing images.
void prevalidateJson(const std::string& file, const nlohmann::json& root, const std::filesystem::path& baseDir,
                     const std::filesystem::path& sceneDir, int64_t binChunkSize, std::vector<std::string>& warnings,
                     std::vector<std::string>& inputFiles);

}  // namespace rsmref::gltf
