// Pass 4b: one direction of the separable edge-aware blur (thesis 4.5; docs/port-contract.md §10,
// common/estimate/post_process.cpp edgeAwareBlur), run twice: horizontal, then vertical over its result.
//   w(p, q) = ((g_k · max(0, 1 − |d_q − d_p| · ρ_p)) · max(0, n_p · n_q)^e) · valid_q,  ρ_p = 1/(τ_d d_p)
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D srcIrradiance;
layout(binding = 1) uniform sampler2D srcNoVis;
layout(binding = 2) uniform sampler2D gPositionDepth;  // .w linear camera depth
layout(binding = 3) uniform sampler2D gNormalMask;

layout(binding = 0) writeonly uniform image2D dstIrradiance;
layout(binding = 1) writeonly uniform image2D dstNoVis;

uniform ivec2 direction;  // (1, 0) or (0, 1)
uniform int radius;
const int kMaxRadius = 64;
uniform float spatialWeights[2 * kMaxRadius + 1];  // g_k = exp(−k²/(2σ²)), float, from the host
uniform float depthTolerance;
uniform int normalExponent;        // e when integral (repeated squaring), else −1
uniform float normalExponentReal;  // e otherwise

float positivePart(float v) { return v > 0.0 ? v : 0.0; }

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 G = textureSize(gNormalMask, 0);
  if (p.x >= G.x || p.y >= G.y) return;
  vec4 nmP = texelFetch(gNormalMask, p, 0);
  if (nmP.w == 0.0) {
    imageStore(dstIrradiance, p, vec4(0.0));
    imageStore(dstNoVis, p, vec4(0.0));
    return;
  }
  float dP = texelFetch(gPositionDepth, p, 0).w;
  float invTol = 1.0 / (depthTolerance * dP);
  vec3 accE = vec3(0.0), accN = vec3(0.0);
  float wsum = 0.0;
  for (int k = -radius; k <= radius; ++k) {
    ivec2 q = p + k * direction;
    if (q.x < 0 || q.y < 0 || q.x >= G.x || q.y >= G.y) continue;
    vec4 nmQ = texelFetch(gNormalMask, q, 0);
    if (nmQ.w == 0.0) continue;
    float dd = texelFetch(gPositionDepth, q, 0).w - dP;
    float wk = spatialWeights[k + radius] * positivePart(1.0 - abs(dd) * invTol);
    float c = positivePart(nmP.x * nmQ.x + nmP.y * nmQ.y + nmP.z * nmQ.z);
    float base = 1.0;
    if (normalExponent >= 0) {
      for (int e = normalExponent; e > 0; e >>= 1) {
        if ((e & 1) != 0) base = base * c;
        if (e > 1) c = c * c;
      }
    } else {
      base = pow(c, normalExponentReal);
    }
    wk = wk * base;
    wsum += wk;
    accE += wk * texelFetch(srcIrradiance, q, 0).rgb;
    accN += wk * texelFetch(srcNoVis, q, 0).rgb;
  }
#ifdef RSMREF_FAULT_BLUR_UNNORMALIZED
  vec3 outE = accE, outN = accN;  // planted fault: the taps' weights not normalised
#else
  vec3 outE = wsum > 0.0 ? accE / wsum : vec3(0.0);
  vec3 outN = wsum > 0.0 ? accN / wsum : vec3(0.0);
#endif
  imageStore(dstIrradiance, p, vec4(outE, 0.0));
  imageStore(dstNoVis, p, vec4(outN, 0.0));
}
