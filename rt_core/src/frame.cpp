#include <osteon/rt_core/frame.hpp>

#include <algorithm>
#include <cmath>

namespace osteon {

glm::dmat4 Frame::transform() const noexcept {
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(x, 0.0);
  m[1] = glm::dvec4(y, 0.0);
  m[2] = glm::dvec4(z, 0.0);
  m[3] = glm::dvec4(centre, 1.0);
  return m;
}

glm::dquat Frame::orientation() const noexcept {
  glm::dquat q = glm::quat_cast(rotation());
  if (q.w < 0.0) q = -q;
  return glm::normalize(q);
}

double orthonormality_error(const Frame& f) noexcept {
  double e = 0.0;
  e = std::max(e, std::abs(glm::dot(f.x, f.x) - 1.0));
  e = std::max(e, std::abs(glm::dot(f.y, f.y) - 1.0));
  e = std::max(e, std::abs(glm::dot(f.z, f.z) - 1.0));
  e = std::max(e, std::abs(glm::dot(f.x, f.y)));
  e = std::max(e, std::abs(glm::dot(f.y, f.z)));
  e = std::max(e, std::abs(glm::dot(f.z, f.x)));
  const glm::dvec3 d = glm::cross(f.x, f.y) - f.z;
  e = std::max({e, std::abs(d.x), std::abs(d.y), std::abs(d.z)});
  return e;
}

}  // namespace osteon
