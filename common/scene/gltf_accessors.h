#pragma once
// Reading a tinygltf model for the glTF loader (gltf_loader.h): the model with its file name and warnings, and
// accessors whose every read is bounds-checked against its buffer view and buffer first. Internal to
// common/scene.
#include <cstdint>
#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace rsmref::gltf {

struct Loader {
  std::string file;
  const tinygltf::Model& model;
  std::vector<std::string>& warnings;

  [[noreturn]] void fail(const std::string& problem) const;

  // Start of the element data of a tightly or stride-packed run inside a buffer view, after checking that
  // offset + stride·(count-1) + elementSize fits in the view and the view in its buffer.
  const unsigned char* viewData(int viewIndex, size_t byteOffset, size_t count, size_t elementSize, size_t& stride,
                                const std::string& what) const;

  const tinygltf::Accessor& accessor(int index, const std::string& what) const;

  // Reads a float-valued attribute (count × components floats). allowNormalized: integer types are accepted when
  // normalized (TEXCOORD_0).
  std::vector<float> readFloats(int accessorIndex, int components, bool allowNormalized, const std::string& what) const;

  std::vector<uint32_t> readIndices(int accessorIndex, const std::string& what) const;

 private:
  void applySparse(const tinygltf::Accessor& a, std::vector<float>& out, int components, size_t cs,
                   const std::string& what) const;
};

}  // namespace rsmref::gltf
