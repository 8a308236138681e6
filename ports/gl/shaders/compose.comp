// Pass 4c: direct light from the G-buffer and the composition (thesis 4.5; conventions.md §8,
// common/raster/direct.cpp and post_process.cpp composeEstimateImage): L = ρ/π · (E_dir + E_ind).
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D gPositionDepth;
layout(binding = 1) uniform sampler2D gAlbedoShadow;
layout(binding = 2) uniform sampler2D gNormalMask;
layout(binding = 3) uniform sampler2D indirectIrradiance;  // blurred E_ind

layout(binding = 0) writeonly uniform image2D outFinalMask;  // final.RGB, mask
layout(binding = 1) writeonly uniform image2D outDirectRadiance;
layout(binding = 2) writeonly uniform image2D outIndirectRadiance;
layout(binding = 3) writeonly uniform image2D outDirectIrradiance;

uniform bool spotLight;
uniform vec3 lightPosition;
uniform vec3 lightDirection;  // unit
uniform vec3 lightRadiant;    // I · color or E · color
uniform float cosInner, cosOuter;
uniform bool hardCone;

vec3 unshadowedDirectIrradiance(vec3 pWorld, vec3 nWorld) {
  if (!spotLight) return lightRadiant * max(0.0, dot(nWorld, -lightDirection));
  vec3 toLight = lightPosition - pWorld;
  float d2 = dot(toLight, toLight);
  if (!(d2 > 0.0)) return vec3(0.0);
  vec3 wLight = toLight / sqrt(d2);
  float cosX = max(0.0, dot(nWorld, wLight));
  float f = spotFalloff(dot(lightDirection, -wLight), cosInner, cosOuter, hardCone);
  return lightRadiant * (f * cosX / d2);
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 G = textureSize(gNormalMask, 0);
  if (p.x >= G.x || p.y >= G.y) return;
  vec4 nm = texelFetch(gNormalMask, p, 0);
  vec4 as = texelFetch(gAlbedoShadow, p, 0);
  bool valid = nm.w != 0.0;
  vec3 Edir = valid ? unshadowedDirectIrradiance(texelFetch(gPositionDepth, p, 0).xyz, nm.xyz) * (1.0 - as.w)
                    : vec3(0.0);
  vec3 rho = valid ? as.rgb * kInvPi : vec3(0.0);
  vec3 Lind = rho * texelFetch(indirectIrradiance, p, 0).rgb;
  vec3 Ldir = rho * Edir;
#ifdef RSMREF_FAULT_DIRECT_TWICE
  imageStore(outFinalMask, p, vec4(Lind + Ldir + Ldir, valid ? 1.0 : 0.0));  // planted fault
#else
  imageStore(outFinalMask, p, vec4(Lind + Ldir, valid ? 1.0 : 0.0));
#endif
  imageStore(outDirectRadiance, p, vec4(Ldir, 0.0));
  imageStore(outIndirectRadiance, p, vec4(Lind, 0.0));
  imageStore(outDirectIrradiance, p, vec4(Edir, 0.0));
}
