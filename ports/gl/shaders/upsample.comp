// Pass 4a: bilinear upsampling of the indirect buffer to the G-buffer (docs/port-contract.md §9,
// common/estimate/post_process.cpp upsampleIndirect): invalid indirect pixels get weight 0, the rest are
// renormalised; pixels without a surface get 0.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2D indirectIrradianceDepth;
layout(binding = 1) uniform sampler2D indirectNoVisMask;
layout(binding = 2) uniform sampler2D gNormalMask;

layout(binding = 0) writeonly uniform image2D outIrradiance;  // .rgb E_ind (upsampled), .a unused
layout(binding = 1) writeonly uniform image2D outNoVis;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 G = textureSize(gNormalMask, 0);
  if (p.x >= G.x || p.y >= G.y) return;
  vec3 sumE = vec3(0.0), sumN = vec3(0.0);
  if (texelFetch(gNormalMask, p, 0).w != 0.0) {
    ivec2 I = textureSize(indirectIrradianceDepth, 0);
    float sx = float(I.x) / float(G.x), sy = float(I.y) / float(G.y);
    float fx = float(p.x) * sx, fy = float(p.y) * sy;
    int ix0 = min(int(fx), I.x - 1), iy0 = min(int(fy), I.y - 1);
    int ix1 = min(ix0 + 1, I.x - 1), iy1 = min(iy0 + 1, I.y - 1);
    float tx = fx - float(ix0), ty = fy - float(iy0);
    int xs[2] = int[2](ix0, ix1), ys[2] = int[2](iy0, iy1);
#ifdef RSMREF_FAULT_UPSAMPLE_WEIGHTS_SWAPPED
    float wx[2] = float[2](tx, 1.0 - tx), wy[2] = float[2](ty, 1.0 - ty);  // planted fault
#else
    float wx[2] = float[2](1.0 - tx, tx), wy[2] = float[2](1.0 - ty, ty);
#endif
    float wsum = 0.0;
    for (int b = 0; b < 2; ++b)
      for (int a = 0; a < 2; ++a) {
        ivec2 q = ivec2(xs[a], ys[b]);
        if (texelFetch(indirectNoVisMask, q, 0).w == 0.0) continue;
        float wt = wx[a] * wy[b];
        sumE += wt * texelFetch(indirectIrradianceDepth, q, 0).rgb;
        sumN += wt * texelFetch(indirectNoVisMask, q, 0).rgb;
        wsum += wt;
      }
    if (wsum > 0.0) {
      sumE /= wsum;
      sumN /= wsum;
    } else {
      sumE = sumN = vec3(0.0);
    }
  }
  imageStore(outIrradiance, p, vec4(sumE, 0.0));
  imageStore(outNoVis, p, vec4(sumN, 0.0));
}
