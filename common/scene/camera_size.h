#pragma once
// The largest camera width and height (the setup file's camera, --resolution): the G-buffer is rasterized at the
// camera's size, so the rasterizer's limit (kMaxRasterSize) is this one. One definition for every check.

namespace rsmref {

inline constexpr int kMaxCameraSize = 16384;

}  // namespace rsmref
