#pragma once
// A deterministic tiled software rasterizer producing a visibility buffer (triangle id + perspective-correct
// barycentrics per pixel), the first half of both the RSM and the G-buffer pass (thesis 4.2, 4.3).
//
// Pipeline (docs/conventions.md, "Rasterizer"):
//  1. Vertices → clip space (clipFromWorld), with an outcode against the near and far planes and a guard band:
//     each shared vertex once (four per SSE2 step), or per triangle corner for meshes that share none (the loader
//     welds identical corners, so those are meshes without normals).
//  2. Per triangle (parallel over fixed chunks of triangles): trivial reject (also against single viewport
//     sides, before snapping: such triangles cover no pixel centre); homogeneous clipping against the
//     near plane, the far plane and the guard-band planes (the viewport edges themselves are never clipped
//     against: pixels are scissored by the bounding box, and the guard band keeps fixed-point coordinates
//     inside ±2^23); snapping to fixed point with 8 sub-pixel bits; back-face culling honouring
//     Material::doubleSided; edge functions with the top-left fill rule; binning into 32×32 tiles in triangle
//     order. With the accelerators (RasterView::lanes), triangles whose box is at most 2×2 pixels, or thin
//     compact ones (under one pixel of area, vertices within 64 pixels), that cover none of its centres are
//     dropped before their set-up record (they could write no fragment).
//  3. Per tile (parallel): for every binned triangle in triangle order, an incremental 64-bit edge-function
//     loop over its bounding box (four pixels per SSE2 step in 32-bit lanes where the edge functions fit in
//     32 bits over the box, which gives the same signs); the depth key is tested with '<' so ties keep the
//     earlier triangle; alpha masks (Material::alphaMode == Mask) discard fragments whose base-colour
//     alpha < alphaCutoff.
//  4. Per pixel: the winning triangle's barycentrics, perspective-correct (λ_i/w_i normalised).
//
// Files: raster_setup.{h,cpp} (steps 1 and 2), raster_tile.{h,cpp} (steps 3 and 4), each with its four-wide
// accelerator beside it in *_lanes.{h,cpp}; this file's rasterize() runs the steps over the scene.
//
// Depth key: −1/w for perspective views (w = −z_eye; 1/w is affine in screen space and has relative float
// precision at every distance), z_ndc for orthographic views; smaller is nearer. Results are bit-identical
// for any thread count.
#include <cstdint>
#include <new>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/geometric.hpp>

#include "common/scene/scene.h"
#include "common/scene/camera_size.h"

namespace rsmref {

enum class Projection { Perspective, Orthographic };

struct RasterView {
  glm::mat4 clipFromWorld{1.0f};  // OpenGL clip space: visible where −w ≤ x, y, z ≤ w
  int width = 0, height = 0;
  Projection projection = Projection::Perspective;
  bool cullBackFaces = true;   // cull back faces of single-sided materials (glTF: front = CCW in NDC)
  bool alphaTest = true;       // honour AlphaMode::Mask
  bool countCoverage = false;  // tests: count the fragments that cover each pixel centre (before the depth test)
  // The SSE accelerators (raster_setup_lanes.h, raster_tile_lanes.h); false runs the plain scalar path, which
  // gives the same bits (tests/test_raster_lanes.cpp), only slower.
  bool lanes = true;
  // With lanes, the AVX2 accelerators where the CPU has AVX2 (shared vertices eight at a time, the pre-filter over
  // eight triangles, the tile resolve's barycentrics four pixels at a time); false keeps the SSE2 ones alone. The
  // same bits either way (tests/test_raster_lanes.cpp compares all three paths).
  bool avx2 = true;
};

constexpr uint32_t kNoTriangle = 0xffffffffu;
constexpr int kMaxRasterSize = kMaxCameraSize;  // a G-buffer is the camera's size; an RSM's side the same limit

struct VisibilityBuffer {
  int width = 0, height = 0;
  std::vector<uint32_t> triangle;      // scene triangle index, kNoTriangle where nothing was rasterized
  std::vector<glm::vec3> barycentric;  // perspective-correct, for the triangle's vertices (i0, i1, i2)
  std::vector<uint8_t> backFacing;     // 1 where the visible side is the back face
  std::vector<uint32_t> coverage;      // fragments per pixel (only with countCoverage)

  size_t index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  size_t pixelCount() const { return static_cast<size_t>(width) * height; }
};

VisibilityBuffer rasterize(const Scene& scene, const RasterView& view);

// One row of a tile: pixels (x0 + k, y) for k < count (count ≤ the tile size, kMaxRowPixels).
constexpr int kMaxRowPixels = 32;
struct PixelRow {
  int y, x0, count;
  const uint32_t* triangle;
  const glm::vec3* barycentric;
  const uint8_t* backFacing;
};

// Receives every pixel exactly once, from the parallel task that owns its tile (pixels of different tiles
// arrive concurrently, so pixel() must only write that pixel's outputs); triangle == kNoTriangle where empty.
// The RSM and G-buffer passes resolve their attributes this way, with no intermediate visibility buffer.
class PixelSink {
 public:
  virtual ~PixelSink() = default;
  virtual void pixel(int x, int y, uint32_t triangle, const glm::vec3& barycentric, bool backFacing) = 0;
  // The rasterizer delivers a tile's pixels a row at a time through this; by default pixel() for each, in order.
  // A sink overrides it to batch work across the row's pixels.
  virtual void row(const PixelRow& r) {
    for (int k = 0; k < r.count; ++k) pixel(r.x0 + k, r.y, r.triangle[k], r.barycentric[k], r.backFacing[k] != 0);
  }
};
void rasterize(const Scene& scene, const RasterView& view, PixelSink& sink);  // countCoverage is ignored

// A PixelSink calling f(x, y, triangle, barycentric, backFacing) directly (one indirect call per pixel).
template <class F>
class LambdaSink final : public PixelSink {
 public:
  explicit LambdaSink(F& f) : f_(f) {}
  void pixel(int x, int y, uint32_t triangle, const glm::vec3& b, bool backFacing) override {
    f_(x, y, triangle, b, backFacing);
  }
  void row(const PixelRow& r) override {  // pixel()'s calls in the same order, without an indirect call each
    for (int k = 0; k < r.count; ++k) f_(r.x0 + k, r.y, r.triangle[k], r.barycentric[k], r.backFacing[k] != 0);
  }

 private:
  F& f_;
};

// A PixelSink calling f(const PixelRow&) once per tile row.
template <class F>
class RowLambdaSink final : public PixelSink {
 public:
  explicit RowLambdaSink(F& f) : f_(f) {}
  void pixel(int x, int y, uint32_t triangle, const glm::vec3& b, bool backFacing) override {
    const uint8_t back = backFacing ? 1 : 0;
    f_(PixelRow{y, x, 1, &triangle, &b, &back});
  }
  void row(const PixelRow& r) override { f_(r); }

 private:
  F& f_;
};

// Attributes of a scene triangle at barycentrics b for its vertices (i0, i1, i2).
struct SurfacePoint {
  glm::vec3 pWorld{0.0f};
  glm::vec3 nWorld{0.0f, 0.0f, 1.0f};  // interpolated shading normal, unit length
  glm::vec2 uv{0.0f};
};
SurfacePoint interpolateSurface(const Scene& scene, uint32_t triangle, const glm::vec3& b);
// interpolateSurface itself, inline, for the RSM and G-buffer resolves, which call it once per pixel: a call that
// returns the struct through memory costs about as much as its arithmetic.
inline SurfacePoint interpolateSurfaceInline(const Scene& scene, uint32_t triangle, const glm::vec3& b) {
  const uint32_t* idx = &scene.indices[static_cast<size_t>(triangle) * 3];
  SurfacePoint sp;
  sp.pWorld = b.x * scene.positions[idx[0]] + b.y * scene.positions[idx[1]] + b.z * scene.positions[idx[2]];
  float len = 0.0f;
  if (!scene.normals.empty()) {
    const glm::vec3 n = b.x * scene.normals[idx[0]] + b.y * scene.normals[idx[1]] + b.z * scene.normals[idx[2]];
    len = glm::length(n);
    if (len > 0.0f) sp.nWorld = n / len;
  }
  if (!(len > 0.0f)) {  // no usable shading normal: the geometric one (CCW front)
    const glm::vec3 g = glm::cross(scene.positions[idx[1]] - scene.positions[idx[0]],
                                   scene.positions[idx[2]] - scene.positions[idx[0]]);
    const float glen = glm::length(g);
    if (glen > 0.0f) sp.nWorld = g / glen;
  }
  if (!scene.texcoords.empty())
    sp.uv = b.x * scene.texcoords[idx[0]] + b.y * scene.texcoords[idx[1]] + b.z * scene.texcoords[idx[2]];
  return sp;
}

// The surface points of one PixelRow, for resolves that interpolate a row before they read its
// textures: storage left uninitialised (SurfacePoint's member defaults would clear 1 KiB per row), each entry
// constructed by set() before it is read.
class RowSurfaces {
 public:
  RowSurfaces() {}
  const SurfacePoint& set(int k, const SurfacePoint& sp) { return *new (&points_[k]) SurfacePoint(sp); }
  const SurfacePoint& operator[](int k) const { return points_[k]; }

 private:
  union {
    SurfacePoint points_[kMaxRowPixels];
  };
};

}  // namespace rsmref
