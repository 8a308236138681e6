// RSM and G-buffer geometry (thesis passes 1 and 2): world-space vertices, one clip transform.
layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inTexcoord;
layout(location = 3) in vec3 inFaceNormal;  // geometric normal (CCW front), for meshes without shading normals

uniform mat4 clipFromWorld;
uniform float clipYSign = -1.0;  // −1: row 0 = top (common.glsl); +1 only for the planted rsm-rows-flipped fault

out vec3 vPosition;
out vec3 vNormal;
out vec2 vTexcoord;
flat out vec3 vFaceNormal;

void main() {
  vPosition = inPosition;
  vNormal = inNormal;
  vTexcoord = inTexcoord;
  vFaceNormal = inFaceNormal;
  gl_Position = clipFromWorld * vec4(inPosition, 1.0);
  gl_Position.y = clipYSign * gl_Position.y;  // row 0 = top (common.glsl)
}
