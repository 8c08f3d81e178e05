#pragma once
// A bone's local coordinate system, the hand-off from load time (osteon::anatomy) to the
// real-time core. Plain data, no allocation.
#include <osteon/rt_core/glm_config.hpp>

namespace osteon {

// A right-handed orthonormal frame in the anatomy's world frame and units.
// Columns of rotation() are x, y, z; centre is the bone's rotation centre.
struct Frame {
  glm::dvec3 centre{0.0};
  glm::dvec3 x{1.0, 0.0, 0.0};
  glm::dvec3 y{0.0, 1.0, 0.0};
  glm::dvec3 z{0.0, 0.0, 1.0};

  // noexcept, no allocation: the 3x3 rotation whose columns are x, y, z.
  [[nodiscard]] glm::dmat3 rotation() const noexcept { return glm::dmat3(x, y, z); }
  // noexcept, no allocation: the 4x4 rigid transform local -> world.
  [[nodiscard]] glm::dmat4 transform() const noexcept;
  // noexcept, no allocation: the rotation as a unit quaternion (w >= 0).
  [[nodiscard]] glm::dquat orientation() const noexcept;
};

// Largest deviation from orthonormality and right-handedness: max over |x.x-1|, |y.y-1|,
// |z.z-1|, |x.y|, |y.z|, |z.x| and |x cross y - z| (component-wise). 0 for a perfect frame.
[[nodiscard]] double orthonormality_error(const Frame& f) noexcept;

}  // namespace osteon
