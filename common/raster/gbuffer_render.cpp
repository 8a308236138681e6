#include <glm/gtc/constants.hpp>

#include "common/raster/gbuffer_render.h"

#include <optional>

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "common/core/error.h"
#include "common/core/huge_pages.h"
#include "common/core/image.h"
#include "common/core/parallel.h"

#include <tbb/parallel_invoke.h>
#include "common/raster/rasterizer.h"
#include "common/scene/texture_lookup.h"
#include "common/raster/light_rsms.h"
#include "common/raster/shadow_density.h"
#include "common/raster/shadow_density_fast.h"
#include "common/raster/surface_lanes.h"

namespace rsmref {

float resolveShadowBias(const Scene& scene, const GBufferOptions& options) {
  if (options.shadowBias >= 0.0f) return options.shadowBias;
  const float diagonal = glm::length(scene.bounds.diagonal());
  return kDefaultShadowBiasFraction * (diagonal > 0.0f ? diagonal : 1.0f);
}

CameraView makeCameraView(const Scene& scene, const Camera& camera) {
  if (camera.width < 1 || camera.height < 1 || camera.width > kMaxRasterSize || camera.height > kMaxRasterSize)
    throw Error("camera resolution " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                " is outside 1.." + std::to_string(kMaxRasterSize));
  const double yfovDegrees = camera.yfov * (180.0 / glm::pi<double>());
  if (!(yfovDegrees > 0.0 && yfovDegrees <= kMaxCameraYfovDegrees + 1e-4))
    throw Error("camera vertical field of view " + std::to_string(yfovDegrees) + " degrees is not in (0, " +
                std::to_string(static_cast<int>(kMaxCameraYfovDegrees)) + "] degrees");
  glm::vec3 forward = camera.target - camera.eye;
  if (!(glm::length(forward) > 0.0f)) throw Error("camera eye and target coincide");
  forward = glm::normalize(forward);
  glm::vec3 up = camera.up;
  if (!(glm::length(glm::cross(forward, up)) > 1e-6f * glm::length(up))) {
    // up parallel to the view direction: the world axis least aligned with it.
    const glm::vec3 a = glm::abs(forward);
    up = (a.y <= a.x && a.y <= a.z) ? glm::vec3(0, 1, 0) : (a.z <= a.x ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0));
  }
  CameraView cv;
  cv.cameraFromWorld = glm::lookAt(camera.eye, camera.target, up);
  float far = camera.zfar, near = camera.znear;
  if (!(far > 0.0f) || !(near > 0.0f)) {
    const Bounds3 bounds = scene.bounds.empty() ? Bounds3{glm::vec3(-1.0f), glm::vec3(1.0f)} : scene.bounds;
    float minDepth = 1e30f, maxDepth = -1e30f;
    for (int c = 0; c < 8; ++c) {
      const glm::vec3 p((c & 1) ? bounds.upper.x : bounds.lower.x, (c & 2) ? bounds.upper.y : bounds.lower.y,
                        (c & 4) ? bounds.upper.z : bounds.lower.z);
      const float d = -(cv.cameraFromWorld * glm::vec4(p, 1.0f)).z;
      minDepth = std::min(minDepth, d);
      maxDepth = std::max(maxDepth, d);
    }
    if (!(far > 0.0f)) far = maxDepth > 0.0f ? 1.01f * maxDepth : 1.0f;
    if (!(near > 0.0f)) near = std::max(1e-4f * far, minDepth > 0.0f ? 0.99f * minDepth : 0.0f);
  }
  if (!(far > near)) throw Error("camera far plane must lie beyond the near plane");
  cv.znear = near;
  cv.zfar = far;
  cv.clipFromCamera =
      glm::perspective(camera.yfov, static_cast<float>(camera.width) / static_cast<float>(camera.height), near, far);
  return cv;
}

namespace {

// The G-buffer pass with Algorithm 4 from one RSM (rsm) or from a point light's cube (cube: the face each point
// falls in, by the plain definition, which alone has the cube-face edge rule).
void renderGBufferWith(const Scene& scene, const Camera& camera, const Rsm& rsm, const LightRsms* cube,
                       const GBufferOptions& options, GBuffer& g) {
  if (options.shadowKernel < 1 || options.shadowKernel > kMaxShadowKernel)
    throw Error("shadow kernel " + std::to_string(options.shadowKernel) + " is outside 1.." +
                std::to_string(kMaxShadowKernel));
  const CameraView cv = makeCameraView(scene, camera);
  const float bias = resolveShadowBias(scene, options);
  g.width = camera.width;
  g.height = camera.height;
  g.cameraFromWorld = cv.cameraFromWorld;
  g.clipFromCamera = cv.clipFromCamera;
  g.znear = cv.znear;
  g.zfar = cv.zfar;

  std::optional<ShadowMapLookup> shadowMap;
  if (!cube) shadowMap.emplace(rsm, options.shadowKernel, bias);
  // Every pixel is written below, so existing storage of the right size is reused as is.
  const size_t n = g.pixelCount();
  tbb::parallel_invoke([&] { resizeAdvisingHugePages(g.pWorld, n); }, [&] { resizeAdvisingHugePages(g.albedo, n); },
                       [&] { resizeAdvisingHugePages(g.nWorld, n); },
                       [&] {
                         resizeAdvisingHugePages(g.depth, n);
                         resizeAdvisingHugePages(g.shadowDensity, n);
                         resizeAdvisingHugePages(g.valid, n);
                       });
  const bool fp16 = options.fp16;

  auto resolve = [&](const PixelRow& r) {
    // Algorithm 4 for the row's surface pixels at once (ShadowMapLookup::densities), from the full-precision
    // positions, as the GPU fragment shader computes it before the RGBA16F store; only stored channels are
    // quantized.
    constexpr int kBatch = 32;
    glm::vec3 points[kBatch];
    size_t pixels[kBatch];
    int surfaces = 0;
    auto flush = [&] {
      if (surfaces == 0) return;
      float density[kBatch];
      if (shadowMap)
        shadowMap->densities(points, surfaces, density);
      else
        for (int j = 0; j < surfaces; ++j)
          density[j] = shadowDensity(rsmFor(*cube, points[j]), points[j], options.shadowKernel, bias);
      for (int j = 0; j < surfaces; ++j) g.shadowDensity[pixels[j]] = quantizeHalfIf(fp16, density[j]);
      surfaces = 0;
    };
    // The row's surface points first, with their texels prefetched, then the texture lookups and stores: the
    // lookups' cache misses overlap instead of stalling one pixel at a time.
    RowSurfaces surface;
    interpolateSurfaceRow(scene, r.triangle, r.barycentric, r.count, surface);
    for (int k = 0; k < r.count; ++k)
      if (r.triangle[k] != kNoTriangle) texture::prefetchBaseColor(scene, r.triangle[k], surface[k].uv);
    for (int k = 0; k < r.count; ++k) {
      const size_t i = g.index(r.x0 + k, r.y);
      const uint32_t tri = r.triangle[k];
      if (tri == kNoTriangle) {
        // One store each (a chained assignment would reload every channel from the one it just wrote).
        const glm::vec3 none(0.0f);
        g.pWorld[i] = none;
        g.albedo[i] = none;
        g.nWorld[i] = none;
        g.depth[i] = 0.0f;
        g.shadowDensity[i] = 0.0f;
        g.valid[i] = 0;
        continue;
      }
      const SurfacePoint& sp = surface[k];
      g.pWorld[i] = quantizeHalfIf(fp16, sp.pWorld);
      g.nWorld[i] = quantizeHalfIf(fp16, r.backFacing[k] ? -sp.nWorld : sp.nWorld);
      g.albedo[i] = quantizeHalfIf(fp16, texture::baseColor<3>(scene, tri, sp.uv));
      g.depth[i] = quantizeHalfIf(fp16, -(cv.cameraFromWorld * glm::vec4(sp.pWorld, 1.0f)).z);
      g.valid[i] = 1;
      points[surfaces] = sp.pWorld;
      pixels[surfaces] = i;
      if (++surfaces == kBatch) flush();
    }
    flush();
  };

  RasterView rv;
  rv.clipFromWorld = cv.clipFromCamera * cv.cameraFromWorld;
  if (options.pixelOffset != glm::vec2(0.0f)) {
    // The image moved by −offset, so that pixel centres see the offset positions (NDC y runs up, pixel y down).
    glm::mat4 shift(1.0f);
    shift[3][0] = -2.0f * options.pixelOffset.x / static_cast<float>(g.width);
    shift[3][1] = 2.0f * options.pixelOffset.y / static_cast<float>(g.height);
    rv.clipFromWorld = shift * rv.clipFromWorld;
  }
  rv.width = g.width;
  rv.height = g.height;
  rv.projection = Projection::Perspective;
  rv.cullBackFaces = options.cullBackFaces;
  RowLambdaSink<decltype(resolve)> sink(resolve);
  rasterize(scene, rv, sink);
}

}  // namespace

void renderGBuffer(const Scene& scene, const Camera& camera, const Rsm& rsm, const GBufferOptions& options,
                   GBuffer& g) {
  renderGBufferWith(scene, camera, rsm, nullptr, options, g);
}

GBuffer renderGBuffer(const Scene& scene, const Camera& camera, const LightRsms& light, const GBufferOptions& options) {
  if (light.rsms.empty()) throw Error("light '" + light.light.name + "' has no RSM");
  GBuffer g;
  renderGBufferWith(scene, camera, light.rsms[0], light.rsms.size() > 1 ? &light : nullptr, options, g);
  return g;
}

GBuffer renderGBuffer(const Scene& scene, const Camera& camera, const Rsm& rsm, const GBufferOptions& options) {
  GBuffer g;
  renderGBuffer(scene, camera, rsm, options, g);
  return g;
}

}  // namespace rsmref
