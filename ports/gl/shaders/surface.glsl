// The surface point of a fragment, as common/raster/rasterizer.cpp interpolateSurface and Scene::baseColor give
// it: interpolated position, normalised interpolated normal (the face normal when it vanishes), negated on a
// back face; albedo = baseColorFactor × baseColorTexture, alpha-mask discard.
in vec3 vPosition;
in vec3 vNormal;
in vec2 vTexcoord;
flat in vec3 vFaceNormal;

uniform vec4 baseColorFactor;
uniform bool hasBaseColorTexture;
uniform sampler2D baseColorTexture;
uniform ivec2 baseColorWrap;  // S, T: 0 repeat, 1 clamp to edge, 2 mirrored repeat
uniform bool baseColorNearest;  // the sampler's filter (common/scene/scene.h TextureFilter): NEAREST, else LINEAR
uniform bool alphaMask;
uniform float alphaCutoff;

// Non-negative representative of i mod n (GLSL leaves % undefined for negative operands).
int positiveModulo(int i, int n) {
  if (i < 0) i += n * ((n - 1 - i) / n);
  return i % n;
}
int wrapCoordinate(int i, int n, int mode) {
  if (mode == 1) return clamp(i, 0, n - 1);
  if (mode == 2) {
    int m = positiveModulo(i, 2 * n);
    return m < n ? m : 2 * n - 1 - m;
  }
  return positiveModulo(i, n);
}
// Bilinear filtering done in the shader with float weights, as common/scene/scene.cpp sampleBilinear does:
// texture units filter with 8-bit fixed-point weights (llvmpipe and NVIDIA alike), which moves a texel's
// albedo by up to 1/512 of the local contrast and, on ../shared/scenes/dabrovic-sponza, failed 1 % of the RSM's flux
// texels. Texel centres at (i + 0.5)/size; uv (0, 0) is the image's top-left corner (row 0 uploaded first).
vec4 sampleBilinear(vec2 uv) {
  ivec2 size = textureSize(baseColorTexture, 0);
  float x = uv.x * float(size.x) - 0.5, y = uv.y * float(size.y) - 0.5;
  float fx = floor(x), fy = floor(y);
  float tx = x - fx, ty = y - fy;
  int x0 = int(fx), y0 = int(fy);
  int xa = wrapCoordinate(x0, size.x, baseColorWrap.x), xb = wrapCoordinate(x0 + 1, size.x, baseColorWrap.x);
  int ya = wrapCoordinate(y0, size.y, baseColorWrap.y), yb = wrapCoordinate(y0 + 1, size.y, baseColorWrap.y);
  vec4 top = texelFetch(baseColorTexture, ivec2(xa, ya), 0) * (1.0 - tx) + texelFetch(baseColorTexture, ivec2(xb, ya), 0) * tx;
  vec4 bottom = texelFetch(baseColorTexture, ivec2(xa, yb), 0) * (1.0 - tx) + texelFetch(baseColorTexture, ivec2(xb, yb), 0) * tx;
  return top * (1.0 - ty) + bottom * ty;
}

// The texel uv falls in, as common/scene/scene.cpp sampleNearest (GL_NEAREST with the wrap modes).
vec4 sampleNearest(vec2 uv) {
  ivec2 size = textureSize(baseColorTexture, 0);
  int x = wrapCoordinate(int(floor(uv.x * float(size.x))), size.x, baseColorWrap.x);
  int y = wrapCoordinate(int(floor(uv.y * float(size.y))), size.y, baseColorWrap.y);
  return texelFetch(baseColorTexture, ivec2(x, y), 0);
}

struct Surface {
  vec3 pWorld;
  vec3 nWorld;
  vec3 albedo;
};

Surface surfaceOrDiscard() {
  vec4 base = baseColorFactor;
  if (hasBaseColorTexture) base *= baseColorNearest ? sampleNearest(vTexcoord) : sampleBilinear(vTexcoord);
  if (alphaMask && base.a < alphaCutoff) discard;
  Surface s;
  s.pWorld = vPosition;
  float len = length(vNormal);
  vec3 n = len > 0.0 ? vNormal / len : vFaceNormal;
  s.nWorld = gl_FrontFacing ? n : -n;
  s.albedo = base.rgb;
  return s;
}
