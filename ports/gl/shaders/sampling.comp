// Pass 3: RSM sampling with the micro linear buffer in its branch-minimal form (thesis 4.4, Algorithms 5 + 6),
// one invocation per indirect-buffer pixel. docs/port-contract.md §2–8 is the recipe, followed line by line;
// there is no transcendental operation: cos and sin of θ_j follow the exact recipe of §5 ("Path direction").
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D gPositionDepth;
layout(binding = 1) uniform sampler2D gNormalMask;
layout(binding = 2) uniform sampler2D rsmPositionDepth;
layout(binding = 3) uniform sampler2D rsmNormalArea;
layout(binding = 4) uniform sampler2D rsmFluxSolidAngle;
layout(binding = 5) uniform sampler2D rsmAlbedoMask;

layout(binding = 0) writeonly uniform image2D outIrradianceDepth;  // E_ind.RGB, depth
layout(binding = 1) writeonly uniform image2D outNoVisMask;        // E_ind_novis.RGB, mask

uniform mat4 lightFromWorld;
uniform mat4 lightClipFromWorld;  // clipFromLight · lightFromWorld, formed once on the host (§3)
uniform ivec2 indirectSize;
uniform ivec2 gbufferSize;
uniform int paths;
uniform int samplesPerPath;
uniform float rmaxTexels;  // R
uniform float angleJitter;
uniform float scaleJitter;
uniform uint seed;
uniform int kernelKind;
uniform bool kernelDiscTerm;
uniform float kernelMinDistance;
uniform int slots;                  // M ≤ kMaxSlots
const int kMaxSlots = 32;
uniform float slotThresholds[kMaxSlots - 1];  // c_k = float(tan φ_k · |tan φ_k|), k = 1..M−1 (§6)

// Light-eye-space position in glm's order ((M₀x + M₁y) + (M₂z + M₃)) without contraction (`precise`), so that
// it has the CPU's bits wherever the positions do: the slot recipe (§6) is exact only if its inputs are.
vec3 lightViewOf(vec3 p) {
  precise vec4 a = lightFromWorld[0] * p.x;
  precise vec4 b = lightFromWorld[1] * p.y;
  precise vec4 c = lightFromWorld[2] * p.z;
  precise vec4 l = (a + b) + (c + lightFromWorld[3]);
  return l.xyz;
}

// §6: idx = #{k : Δz|Δz| ≥ h² c_k}, without atan2 or sqrt; `precise` forbids contraction so the products round
// as the contract's float recipe does.
int slotOf(vec3 delta) {
  precise float h2 = delta.x * delta.x + delta.y * delta.y;
  precise float s = delta.z * abs(delta.z);
  int idx = 0;
  for (int k = 0; k < slots - 1; ++k) {
    precise float bound = h2 * slotThresholds[k];
    idx += (s >= bound) ? 1 : 0;
  }
  return idx;
}

// §5 "Path direction" (radial_pattern.h, pathCosSin): Cody–Waite reduction by π/2 and Cephes' polynomials, in
// float, in the recipe's order, without contraction (`precise`); the constants as bit patterns, so that no
// decimal-to-float conversion is involved.
void pathCosSin(float theta, out float cosTheta, out float sinTheta) {
  const float kTwoOverPi = uintBitsToFloat(0x3F22F983u), kA = uintBitsToFloat(0x3FC90000u),
              kB = uintBitsToFloat(0x39FDA000u), kC = uintBitsToFloat(0x33A22169u);
  const float kS1 = uintBitsToFloat(0xBE2AAAA3u), kS2 = uintBitsToFloat(0x3C08839Eu), kS3 = uintBitsToFloat(0xB94CA1F9u);
  const float kC1 = uintBitsToFloat(0x3D2AAAA5u), kC2 = uintBitsToFloat(0xBAB6061Au), kC3 = uintBitsToFloat(0x37CCF5CEu);
  precise float q = floor(theta * kTwoOverPi + 0.5);
  precise float r = ((theta - q * kA) - q * kB) - q * kC;
  precise float z = r * r;
  precise float sinR = ((((kS3 * z + kS2) * z + kS1) * z) * r) + r;
  precise float cosR = ((((kC3 * z + kC2) * z + kC1) * z) * z - 0.5 * z) + 1.0;
  int quadrant = int(q) & 3;
  if (quadrant == 0) { cosTheta = cosR; sinTheta = sinR; }
  else if (quadrant == 1) { cosTheta = -sinR; sinTheta = cosR; }
  else if (quadrant == 2) { cosTheta = -cosR; sinTheta = -sinR; }
  else { cosTheta = sinR; sinTheta = -cosR; }
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  if (pixel.x >= indirectSize.x || pixel.y >= indirectSize.y) return;
  // §2: the top-left G-buffer pixel of the block, integer arithmetic, texelFetch.
#ifdef RSMREF_FAULT_NORMALIZED_GBUFFER_LOOKUP
  // Planted fault: a normalised lookup at the indirect pixel's centre (nearest filtering picks a neighbour).
  vec2 uv = (vec2(pixel) + 0.5) / vec2(indirectSize);
  vec4 pd = textureLod(gPositionDepth, uv, 0.0);
  vec4 nm = textureLod(gNormalMask, uv, 0.0);
#else
  ivec2 g = ivec2((pixel.x * gbufferSize.x) / indirectSize.x, (pixel.y * gbufferSize.y) / indirectSize.y);
  vec4 pd = texelFetch(gPositionDepth, g, 0);
  vec4 nm = texelFetch(gNormalMask, g, 0);
#endif
  if (nm.w == 0.0) {
    imageStore(outIrradianceDepth, pixel, vec4(0.0));
    imageStore(outNoVisMask, pixel, vec4(0.0));
    return;
  }
  vec3 x = pd.xyz, n = nm.xyz;
  vec3 E = vec3(0.0), Enovis = vec3(0.0);
  vec4 clip = lightClipFromWorld * vec4(x, 1.0);
  if (clip.w > 0.0) {  // §3: behind a spot light there is no projection, E = 0
    ivec2 rsmSize = textureSize(rsmPositionDepth, 0);
    float s = (clip.x / clip.w + 1.0) * 0.5 * float(rsmSize.x);
    float t = (1.0 - clip.y / clip.w) * 0.5 * float(rsmSize.y);
#ifdef RSMREF_FAULT_HALF_TEXEL_OFFSET
    s -= 0.5;  // planted fault: texel centres taken at integer coordinates
    t -= 0.5;
#endif
    vec3 xLight = lightViewOf(x);
#ifdef RSMREF_FAULT_HASH_SWAPPED
    uint px = uint(pixel.y), py = uint(pixel.x);  // planted fault: the hash's arguments swapped
#else
    uint px = uint(pixel.x), py = uint(pixel.y);
#endif
    // §5, radial_pattern.h.
    float rotation = unitFloat(hash4(px, py, seed, 0u));
    float rScaled = rmaxTexels * (1.0 + scaleJitter * unitFloat(hash4(px, py, seed, 1u)));
    float invS = 1.0 / float(samplesPerPath);
    float sector = kTwoPi / float(paths);
    float buffers[kMaxSlots];
#ifdef RSMREF_FAULT_BUFFER_PER_PIXEL
    for (int m = 0; m < slots; ++m) buffers[m] = 1.0;  // planted fault: one buffer for all the pixel's paths
#endif
    for (int j = 0; j < paths; ++j) {
      float xiTheta = unitFloat(hash4(px, py, seed, 2u + 2u * uint(j)));
      float u = unitFloat(hash4(px, py, seed, 3u + 2u * uint(j)));
      float theta = sector * (float(j) + rotation + angleJitter * (xiTheta - 0.5));
      float cosTheta, sinTheta;
      pathCosSin(theta, cosTheta, sinTheta);
      float weightScale = (2.0 * sector) * (rScaled * rScaled);
      // Algorithm 5 line 3: one buffer per path, slots at 1, no predecessor.
#ifndef RSMREF_FAULT_BUFFER_PER_PIXEL
      for (int m = 0; m < slots; ++m) buffers[m] = 1.0;
#endif
      int idxPrev = -1;
      float nuPrev = 1.0;
      for (int k = 0; k < samplesPerPath; ++k) {
        float tn = (float(k) + u) * invS;
        float r = rScaled * (tn * tn);
        float w = weightScale * (tn * tn * tn) * invS;
        if (!(r <= rmaxTexels)) continue;
        float su = s + r * cosTheta, sv = t + r * sinTheta;
        if (!(su >= 0.0 && sv >= 0.0 && su < float(rsmSize.x) && sv < float(rsmSize.y))) continue;
        ivec2 texel = ivec2(int(su), int(sv));
        vec4 mask = texelFetch(rsmAlbedoMask, texel, 0);
        if (mask.w == 0.0) continue;
        vec3 pVpl = texelFetch(rsmPositionDepth, texel, 0).xyz;
        vec4 na = texelFetch(rsmNormalArea, texel, 0);
        vec3 flux = texelFetch(rsmFluxSolidAngle, texel, 0).xyz;
        float geometry = vplGeometryTerm(kernelKind, kernelDiscTerm, kernelMinDistance, x, n, pVpl, na.xyz, na.w);
        vec3 contribution = (w * geometry) * flux;
        Enovis += contribution;
        // Algorithm 6: look up, propagate on the same slot as the predecessor, decrement after the lookup.
#if defined(RSMREF_FAULT_WORLD_ELEVATION)
        // Planted fault: the elevation above the world's y-up horizon, not the light's eye-space xy-plane.
        vec3 dWorld = pVpl - x;
        int idx = slotOf(vec3(dWorld.x, dWorld.z, dWorld.y));
#elif defined(RSMREF_FAULT_LIGHT_EYE_SKIPPED)
        int idx = slotOf(pVpl - x);  // planted fault: world xyz taken as light-eye xyz
#else
        precise vec3 delta = lightViewOf(pVpl) - xLight;
        int idx = slotOf(delta);
#endif
#ifdef RSMREF_FAULT_SLOT_OFF_BY_ONE
        idx = min(idx + 1, slots - 1);  // planted fault
#endif
#ifdef RSMREF_FAULT_ALGORITHM_2
        bool same = false;  // planted fault: Algorithm 2, no propagation to the predecessor's slot
#else
        bool same = idx == idxPrev;
#endif
        float lookup = buffers[idx];
        float nu = same ? nuPrev : lookup;
        buffers[idx] = same ? lookup : lookup - 1.0;
        idxPrev = idx;
        nuPrev = nu;
        E += clamp(nu, 0.0, 1.0) * contribution;  // Algorithm 5 line 10
      }
    }
  }
  // With fp16 the images are RGBA16F (thesis Fig. 4.4), rounded to nearest as §12 says (common.glsl).
  imageStore(outIrradianceDepth, pixel, storeTarget(vec4(E, pd.w)));
  imageStore(outNoVisMask, pixel, storeTarget(vec4(Enovis, 1.0)));
}
