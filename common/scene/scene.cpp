#include "common/scene/scene.h"

#include "common/scene/texture_lookup.h"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>

namespace rsmref {

void Bounds3::extend(const glm::vec3& p) {
  lower = glm::min(lower, p);
  upper = glm::max(upper, p);
}

glm::vec4 sampleBilinear(const Texture& texture, glm::vec2 uv) { return texture::bilinear<4>(texture, uv); }

glm::vec4 sampleNearest(const Texture& texture, glm::vec2 uv) { return texture::nearest<4>(texture, uv); }

glm::vec4 sampleTexture(const Texture& texture, glm::vec2 uv) { return texture::lookup<4>(texture, uv); }

glm::vec4 Scene::baseColor(uint32_t triangle, glm::vec2 uv) const { return texture::baseColor<4>(*this, triangle, uv); }

}  // namespace rsmref
