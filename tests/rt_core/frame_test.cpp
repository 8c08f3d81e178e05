#include <osteon/rt_core/frame.hpp>

#include <gtest/gtest.h>

namespace {

TEST(Frame, IdentityIsPerfectlyOrthonormal) {
  osteon::Frame f;
  EXPECT_EQ(osteon::orthonormality_error(f), 0.0);
  EXPECT_EQ(f.orientation(), glm::dquat(1, 0, 0, 0));
}

TEST(Frame, LeftHandedFrameIsReported) {
  osteon::Frame f;
  f.z = -f.z;
  EXPECT_NEAR(osteon::orthonormality_error(f), 2.0, 1e-15);
}

TEST(Frame, TransformMapsLocalAxesToWorld) {
  osteon::Frame f;
  f.centre = {1.0, 2.0, 3.0};
  f.x = {0, 0, -1};
  f.y = {0, 1, 0};
  f.z = {1, 0, 0};
  ASSERT_LT(osteon::orthonormality_error(f), 1e-15);
  const glm::dvec4 p = f.transform() * glm::dvec4(1, 0, 0, 1);
  EXPECT_DOUBLE_EQ(p.x, 1.0);
  EXPECT_DOUBLE_EQ(p.y, 2.0);
  EXPECT_DOUBLE_EQ(p.z, 2.0);
  // orientation(): rotation by +90 deg about Y takes X to -Z.
  const glm::dquat q = f.orientation();
  const glm::dvec3 rx = q * glm::dvec3(1, 0, 0);
  EXPECT_NEAR(rx.z, -1.0, 1e-15);
  EXPECT_NEAR(q.w, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.y, std::sqrt(0.5), 1e-15);
}

}  // namespace
