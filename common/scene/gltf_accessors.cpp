#include "common/scene/gltf_accessors.h"

#include <algorithm>
#include <cstring>

#include "common/core/error.h"
#include "common/scene/gltf_checks.h"

namespace rsmref::gltf {
namespace {

int componentSize(int componentType) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

double readComponent(const unsigned char* p, int componentType, bool normalized) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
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
    default:
      return 0.0;
  }
}

}  // namespace

void Loader::fail(const std::string& problem) const { throw InputError(file, problem); }

const unsigned char* Loader::viewData(int viewIndex, size_t byteOffset, size_t count, size_t elementSize,
                                      size_t& stride, const std::string& what) const {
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

const tinygltf::Accessor& Loader::accessor(int index, const std::string& what) const {
  if (index < 0 || static_cast<size_t>(index) >= model.accessors.size())
    fail(what + " refers to accessor " + std::to_string(index) + ", but the file has " +
         countOf(model.accessors.size(), "accessors"));
  return model.accessors[index];
}

std::vector<float> Loader::readFloats(int accessorIndex, int components, bool allowNormalized,
                                      const std::string& what) const {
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
        out[i * components + c] =
            static_cast<float>(readComponent(base + i * stride + c * cs, a.componentType, a.normalized));
  } else if (!a.sparse.isSparse) {
    warnings.push_back(aw + " has no bufferView: all zeros");
  }
  if (a.sparse.isSparse) applySparse(a, out, components, cs, aw);
  return out;
}

void Loader::applySparse(const tinygltf::Accessor& a, std::vector<float>& out, int components, size_t cs,
                         const std::string& what) const {
  const size_t n = static_cast<size_t>(std::max(0, a.sparse.count));
  if (n == 0) return;
  const int ict = a.sparse.indices.componentType;
  const size_t is = componentSize(ict);
  if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    fail(what + ": sparse indices have an invalid component type");
  size_t istride = is, vstride = cs * components;
  const unsigned char* ip =
      viewData(a.sparse.indices.bufferView, a.sparse.indices.byteOffset, n, is, istride, what + " sparse indices");
  const unsigned char* vp =
      viewData(a.sparse.values.bufferView, a.sparse.values.byteOffset, n, vstride, vstride, what + " sparse values");
  for (size_t k = 0; k < n; ++k) {
    const uint64_t target = static_cast<uint64_t>(readComponent(ip + k * istride, ict, false));
    if (target >= a.count)
      fail(what + ": sparse index " + std::to_string(target) + " >= count " + std::to_string(a.count));
    for (int c = 0; c < components; ++c)
      out[target * components + c] =
          static_cast<float>(readComponent(vp + k * vstride + c * cs, a.componentType, a.normalized));
  }
}

std::vector<uint32_t> Loader::readIndices(int accessorIndex, const std::string& what) const {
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
    if (cs == 1)
      out[i] = p[0];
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

}  // namespace rsmref::gltf
