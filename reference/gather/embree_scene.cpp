#include "reference/gather/embree_scene.h"

#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "common/core/error.h"
#include "common/core/parallel.h"

namespace rsmref {

namespace {

void embreeError(void*, RTCError code, const char* message) {
  // Errors are checked after each call (rtcGetDeviceError); this only keeps Embree from printing.
  (void)code;
  (void)message;
}

void checkDevice(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE) throw Error(std::string("Embree: ") + what + " failed (error " + std::to_string(e) + ")");
}

// Occlusion filter for alpha-masked materials: a hit on a texel whose alpha is below the cutoff is no hit.
void alphaMaskFilter(const RTCFilterFunctionNArguments* args) {
  const Scene& scene = *static_cast<const Scene*>(args->geometryUserPtr);
  for (unsigned int i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned int primID = RTCHitN_primID(args->hit, args->N, i);
    const Material& m = scene.materials[scene.triangleMaterial[primID]];
    if (m.alphaMode != AlphaMode::Mask) continue;
    const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
    const uint32_t* tri = &scene.indices[3 * static_cast<size_t>(primID)];
    // Embree's barycentrics: p = (1 − u − v)·v0 + u·v1 + v·v2.
    const glm::vec2 uv =
        (1.0f - u - v) * scene.texcoords[tri[0]] + u * scene.texcoords[tri[1]] + v * scene.texcoords[tri[2]];
    if (scene.baseColor(primID, uv).a < m.alphaCutoff) args->valid[i] = 0;
  }
}

}  // namespace

EmbreeScene::EmbreeScene(const Scene& scene, RTCBuildQuality quality) : scene_(scene) {
  enableFlushDenormals();
  if (scene.indices.size() % 3 != 0 || scene.triangleMaterial.size() != scene.triangleCount())
    throw Error("scene '" + scene.sourcePath + "': index and material arrays do not match");
  for (uint32_t i : scene.indices)
    if (i >= scene.positions.size()) throw Error("scene '" + scene.sourcePath + "': vertex index out of range");
  for (const Material& m : scene.materials) hasAlphaMask_ = hasAlphaMask_ || m.alphaMode == AlphaMode::Mask;
  if (hasAlphaMask_ && scene.texcoords.size() != scene.positions.size())
    throw Error("scene '" + scene.sourcePath + "': alpha-masked materials need one texcoord per vertex");
  sceneScale_ = glm::length(scene.bounds.diagonal());
  if (!(sceneScale_ > 0.0f) || !std::isfinite(sceneScale_)) sceneScale_ = 1.0f;

  device_ = rtcNewDevice("verbose=0");
  if (!device_) throw Error("Embree: could not create a device");
  rtcSetDeviceErrorFunction(device_, embreeError, nullptr);
  if (hasAlphaMask_ && !rtcGetDeviceProperty(device_, RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED)) {
    rtcReleaseDevice(device_);
    throw Error("Embree was built without filter functions: cannot honour alpha-masked materials");
  }
  hitsBackFaces_ = rtcGetDeviceProperty(device_, RTC_DEVICE_PROPERTY_BACKFACE_CULLING_ENABLED) == 0;
  rtcScene_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(rtcScene_, quality);
  rtcSetSceneFlags(rtcScene_, RTC_SCENE_FLAG_NONE);
  if (scene.triangleCount() > 0) {
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, quality);
    // Embree-allocated buffers rather than shared ones: Embree may read 16 bytes at the last vertex with SSE
    // loads, and its own buffers carry that padding, which a std::vector<glm::vec3> does not promise.
    float* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                  sizeof(float) * 3, scene.positions.size()));
    unsigned* tris = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                    sizeof(unsigned) * 3, scene.triangleCount()));
    checkDevice(device_, "allocating geometry buffers");
    for (size_t i = 0; i < scene.positions.size(); ++i) {
      vertices[3 * i + 0] = scene.positions[i].x;
      vertices[3 * i + 1] = scene.positions[i].y;
      vertices[3 * i + 2] = scene.positions[i].z;
    }
    for (size_t i = 0; i < scene.indices.size(); ++i) tris[i] = scene.indices[i];
    if (hasAlphaMask_) {
      rtcSetGeometryUserData(geom, const_cast<Scene*>(&scene));
      rtcSetGeometryOccludedFilterFunction(geom, alphaMaskFilter);
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(rtcScene_, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(rtcScene_);
  checkDevice(device_, "building the BVH");
}

EmbreeScene::~EmbreeScene() {
  if (rtcScene_) rtcReleaseScene(rtcScene_);
  if (device_) rtcReleaseDevice(device_);
}

const TriangleTree& EmbreeScene::triangleTree() const {
  std::call_once(treeOnce_, [this] { tree_ = std::make_unique<TriangleTree>(scene_); });
  return *tree_;
}

bool EmbreeScene::occluded(const glm::vec3& origin, const glm::vec3& direction, float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  ray.org_x = origin.x;
  ray.org_y = origin.y;
  ray.org_z = origin.z;
  ray.dir_x = direction.x;
  ray.dir_y = direction.y;
  ray.dir_z = direction.z;
  ray.tnear = 0.0f;
  ray.tfar = tfar;
  ray.time = 0.0f;
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(rtcScene_, &context, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar = −inf on a hit
}

}  // namespace rsmref
