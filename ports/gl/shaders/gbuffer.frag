// Pass 2: the G-buffer (thesis 4.3, Fig. 4.3): position + linear camera depth, albedo + shadow density
// (Algorithm 4, common/raster/shadow_density.h), normal + mask.
#include "surface.glsl"

uniform mat4 cameraFromWorld;
uniform mat4 lightFromWorld;
uniform mat4 clipFromLight;
uniform sampler2D rsmPositionDepth;  // .w = linear light depth
uniform sampler2D rsmAlbedoMask;     // .w = mask
uniform int shadowKernel;
uniform float shadowBias;

layout(location = 0) out vec4 outPositionDepth;
layout(location = 1) out vec4 outAlbedoShadow;
layout(location = 2) out vec4 outNormalMask;

// Algorithm 4 as a density (0 lit … 1 shadowed), with the deviations shadow_density.h lists: lit when
// RSM.depth + zBias ≥ d_x, an empty RSM texel is lit, samples outside the RSM are not lit (denominator k²).
float shadowDensity(vec3 pWorld) {
  vec4 pLight = lightFromWorld * vec4(pWorld, 1.0);
  vec4 clip = clipFromLight * pLight;
  if (!(clip.w > 0.0)) return 1.0;
  float pointDepth = -pLight.z;
  ivec2 size = textureSize(rsmPositionDepth, 0);
  float u = (clip.x / clip.w * 0.5 + 0.5) * float(size.x);
  float v = (0.5 - clip.y / clip.w * 0.5) * float(size.y);
  if (isinf(u) || isnan(u) || isinf(v) || isnan(v)) return 1.0;
  int lo = -(shadowKernel / 2);
  int lit = 0;
  for (int j = lo; j < lo + shadowKernel; ++j) {
    float sy = floor(v + float(j));
    if (!(sy >= 0.0 && sy < float(size.y))) continue;
    for (int i = lo; i < lo + shadowKernel; ++i) {
      float sx = floor(u + float(i));
      if (!(sx >= 0.0 && sx < float(size.x))) continue;
      ivec2 t = ivec2(int(sx), int(sy));
      bool empty = texelFetch(rsmAlbedoMask, t, 0).w == 0.0;
#ifdef RSMREF_FAULT_SHADOW_BIAS_IGNORED
      if (empty || texelFetch(rsmPositionDepth, t, 0).w >= pointDepth) ++lit;  // planted fault: no bias
#else
      if (empty || texelFetch(rsmPositionDepth, t, 0).w + shadowBias >= pointDepth) ++lit;
#endif
    }
  }
  return 1.0 - float(lit) / float(shadowKernel * shadowKernel);
}

void main() {
  Surface s = surfaceOrDiscard();
  float depth = -(cameraFromWorld * vec4(s.pWorld, 1.0)).z;
  outPositionDepth = storeTarget(vec4(s.pWorld, depth));
  outAlbedoShadow = storeTarget(vec4(s.albedo, shadowDensity(s.pWorld)));
  outNormalMask = storeTarget(vec4(s.nWorld, 1.0));
}
