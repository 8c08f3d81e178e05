// The cycle: rest pose, joint round trips, rigidity, skinning outputs, velocity, long-run state,
// limits, stale and fault policies, transmissions.
#include "test_model.hpp"

#include <random>

namespace {
using osteon::test::builtin_model;
using osteon::test::raw_for;

struct Driver {
  const osteon::SkeletonModel& model;
  std::vector<osteon::Reading> readings;
  // Readings that put every channel at the calibrated angle `angles[c]` (radians).
  void set(const std::vector<double>& angles, std::int64_t t) {
    readings.clear();
    for (std::size_t c = 0; c < model.channel_count; ++c)
      readings.push_back({static_cast<std::uint16_t>(c), 0, raw_for(model.channels[c], angles[c]), t});
  }
};

void expect_pose_is_rest(const osteon::SkeletonModel& m, const osteon::PoseState& st, double tol) {
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    const auto& p = st.bones[b];
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.position[k], m.rest_world_position[b][k], tol) << m.bone_names[b];
    const glm::dmat3 r = glm::mat3_cast(m.rest_world_rotation[b]);
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.rotation[i][k], r[i][k], tol) << m.bone_names[b];
  }
}

TEST(Step, RestPoseEqualsTheFrames) {
  auto bones = osteon::test::builtin_bones(0.01);
  auto m = builtin_model(0.01);
  osteon::PoseState st(*m, {osteon::StepPath::fast, osteon::kOutputAll});  // fast path: exact at rest too
  Driver d{*m, {}};
  d.set(std::vector<double>(m->channel_count, 0.0), 1'000'000);
  EXPECT_EQ(osteon::step(*m, st, d.readings, 1'000'000), osteon::StepStatus::ok);
  for (const auto& b : bones) {
    const auto i = *m->bone_index(b.name);
    const auto& p = st.bones[i];
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(p.position[k], b.frame.centre[k], 1e-12) << b.name;
      EXPECT_NEAR(p.rotation[0][k], b.frame.x[k], 1e-12) << b.name << " x";  // columns = axes
      EXPECT_NEAR(p.rotation[1][k], b.frame.y[k], 1e-12) << b.name << " y";
      EXPECT_NEAR(p.rotation[2][k], b.frame.z[k], 1e-12) << b.name << " z";
    }
    EXPECT_NEAR(glm::length(p.orientation), 1.0, 1e-15);
    EXPECT_GE(p.orientation.w, 0.0);
    // At rest the skinning matrix is the identity.
    for (int i2 = 0; i2 < 4; ++i2)
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(p.skinning[i2][k], i2 == k ? 1.0 : 0.0, 1e-12);
    EXPECT_EQ(p.flags, 0);
  }
}

TEST(Step, BeforeAnyReadingEveryJointIsNeutralAndStale) {
  auto m = builtin_model();
  osteon::PoseState st(*m, {osteon::StepPath::fast, osteon::kOutputMatrices});
  EXPECT_EQ(osteon::step(*m, st, {}, 5), osteon::StepStatus::degraded);
  expect_pose_is_rest(*m, st, 1e-12);
  EXPECT_EQ(st.counters.stale_channels, m->channel_count);
  EXPECT_NE(st.bones[*m->bone_index("thigh_l")].flags & osteon::kBoneStale, 0);
}

// Joint rotation and its inverse, for every joint type and every Euler / Cardan sequence.
TEST(Step, JointAnglesRoundTripForEveryTypeAndSequence) {
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-1.2, 1.2), up(0.2, 2.9);
  for (int s = 0; s < 12; ++s) {
    osteon::JointDef d;
    d.type = osteon::JointType::ball;
    d.dofs = 3;
    const auto ax = osteon::sequence_axes(static_cast<osteon::EulerSequence>(s));
    for (int k = 0; k < 3; ++k) d.axes[static_cast<std::size_t>(k)] = ax[static_cast<std::size_t>(k)];
    d.neutral = {0.1, -0.2, 0.3};
    const bool proper = ax[0] == ax[2];
    for (int trial = 0; trial < 200; ++trial) {
      // Principal range: middle angle in (0, pi) for proper Euler, (-pi/2, pi/2) for Cardan.
      const double q[3] = {u(g) + 0.1, (proper ? up(g) : u(g)) - 0.2, u(g) + 0.3};
      const auto r = osteon::joint_rotation(d, q);
      const auto back = osteon::joint_angles(d, r);
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(back[static_cast<std::size_t>(k)], q[k], 1e-9) << "sequence " << s;
      // Independent check: the product of axis-angle rotations.
      glm::dquat ref(1, 0, 0, 0);
      for (int k = 0; k < 3; ++k)
        ref = ref * glm::angleAxis(q[k] - d.neutral[static_cast<std::size_t>(k)], d.axes[static_cast<std::size_t>(k)]);
      ASSERT_NEAR(std::abs(glm::dot(ref, r)), 1.0, 1e-12);
    }
  }
  osteon::JointDef hinge;
  hinge.axes[0] = glm::normalize(glm::dvec3(0.3, -0.4, 0.8));
  for (double a : {-3.0, -1.0, 0.0, 0.5, 3.1}) {
    const auto r = osteon::joint_rotation(hinge, &a);
    EXPECT_NEAR(osteon::joint_angles(hinge, r)[0], a, 1e-12);
  }
  osteon::JointDef uni;
  uni.type = osteon::JointType::universal;
  uni.dofs = 2;
  uni.axes[0] = {0, 0, 1};
  uni.axes[1] = {1, 0, 0};
  const double q2[2] = {0.7, -0.4};
  const auto back2 = osteon::joint_angles(uni, osteon::joint_rotation(uni, q2));
  EXPECT_NEAR(back2[0], 0.7, 1e-12);
  EXPECT_NEAR(back2[1], -0.4, 1e-12);
}

// On both paths: the reference to 1e-9 degrees, the fast path (float joint rotations) to 1e-4.
TEST(Step, AnglesSentAsEncoderCountsComeBackFromThePose) {
  for (const auto path : {osteon::StepPath::reference, osteon::StepPath::fast}) {
  const double tol = path == osteon::StepPath::reference ? 1e-9 : 1e-4;
  auto m = builtin_model(0.01);
  osteon::PoseState st(*m, {path, osteon::kOutputWorldPose});
  Driver d{*m, {}};
  std::vector<double> a(m->channel_count, 0.0);
  auto set = [&](const char* ch, double deg) { a[*m->channel_index(ch)] = deg * std::numbers::pi / 180.0; };
  set("hip_flexion_l", -40);
  set("hip_abduction_l", 10);
  set("hip_rotation_l", 5);
  set("knee_l", 60);
  set("elbow_r", 90);   // incremental 16-bit through a 3:1 gear
  set("pronation_r", -30);
  set("thoracic_a", 20);  // differential: flexion (a+b)/2 = 15, bending (a-b)/2 = 5
  set("thoracic_b", 10);
  d.set(a, 1000);
  osteon::step(*m, st, d.readings, 1000);
  auto angles = [&](const char* bone) {
    const auto b = *m->bone_index(bone);
    const auto& j = m->joints[static_cast<std::size_t>(m->joint_of_bone[b])];
    const glm::dquat joint = glm::conjugate(m->rest_local_rotation[b]) * st.local_rotation[b];
    auto q = osteon::joint_angles(j, joint);
    for (auto& x : q) x *= 180.0 / std::numbers::pi;
    return q;
  };
  auto hip = angles("thigh_l");
  EXPECT_NEAR(hip[0], -40, tol);
  EXPECT_NEAR(hip[1], 10, tol);
  EXPECT_NEAR(hip[2], 5, tol);
  EXPECT_NEAR(angles("shin_l")[0], 60, tol);
  EXPECT_NEAR(angles("forearm_r")[0], 90, tol);
  EXPECT_NEAR(angles("forearm_r")[1], -30, tol);
  EXPECT_NEAR(angles("chest")[0], 15, tol);
  EXPECT_NEAR(angles("chest")[1], 5, tol);
  }
}

// Both paths: the fast path's chain is double, so the same bounds hold.
TEST(Step, SkeletonStaysRigidOverAnyMotion) {
  for (const auto path : {osteon::StepPath::reference, osteon::StepPath::fast}) {
  auto m = builtin_model(0.01);
  osteon::PoseState st(*m, {path, osteon::kOutputWorldPose});
  Driver d{*m, {}};
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<double> len(m->bone_count, 0.0);
  for (std::size_t b = 0; b < m->bone_count; ++b) len[b] = glm::length(m->rest_local_position[b]);
  for (int cycle = 1; cycle <= 2000; ++cycle) {
    std::vector<double> a(m->channel_count);
    for (auto& x : a) x = u(g);
    d.set(a, cycle * 1'000'000);
    osteon::step(*m, st, d.readings, cycle * 1'000'000);
    for (std::size_t b = 0; b < m->bone_count; ++b) {
      const int p = m->parent[b];
      const auto& pose = st.bones[b];
      EXPECT_NEAR(glm::length(pose.orientation), 1.0, 1e-14);
      if (p < 0) continue;
      const auto& pp = st.bones[static_cast<std::size_t>(p)];
      // Bone length (centre to parent centre) and the centre's position in the parent frame.
      ASSERT_NEAR(glm::length(pose.position - pp.position), len[b], 1e-12);
      const glm::dvec3 in_parent = glm::conjugate(pp.orientation) * (pose.position - pp.position);
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(in_parent[k], m->rest_local_position[b][k], 1e-12);
    }
  }
  }
}

TEST(Step, OutputsAgreeWithEachOther) {
  for (const auto path : {osteon::StepPath::reference, osteon::StepPath::fast}) {
  auto m = builtin_model(0.01);
  osteon::PoseState st(*m, {path, osteon::kOutputAll});
  Driver d{*m, {}};
  std::vector<double> a(m->channel_count, 0.3);
  d.set(a, 1000);
  osteon::step(*m, st, d.readings, 1000);
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (std::size_t b = 0; b < m->bone_count; ++b) {
    const auto& p = st.bones[b];
    const glm::dmat3 r = glm::mat3_cast(p.orientation);
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(p.rotation[i][k], r[i][k], 1e-15);
        EXPECT_NEAR(p.transform[i][k], r[i][k], 1e-15);
      }
    // Skinning: a rest-pose point moves rigidly with the bone; the dual quaternion agrees.
    for (int t = 0; t < 5; ++t) {
      const glm::dvec3 x = m->rest_world_position[b] + glm::dvec3(u(g), u(g), u(g));
      const glm::dvec3 local = glm::conjugate(m->rest_world_rotation[b]) * (x - m->rest_world_position[b]);
      const glm::dvec3 expect = p.position + p.orientation * local;
      const glm::dvec3 by_matrix = glm::dvec3(p.skinning * glm::dvec4(x, 1.0));
      const glm::dquat t2 = 2.0 * p.skin_dual * glm::conjugate(p.skin_real);
      const glm::dvec3 by_dq = p.skin_real * x + glm::dvec3(t2.x, t2.y, t2.z);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(by_matrix[k], expect[k], 1e-13);
        EXPECT_NEAR(by_dq[k], expect[k], 1e-13);
      }
    }
    EXPECT_NEAR(glm::length(p.skin_real), 1.0, 1e-14);
    EXPECT_NEAR(glm::dot(p.skin_real, p.skin_dual), 0.0, 1e-14);  // a unit dual quaternion
  }
  }
}

// The reference path to 1e-6 rad/s; the fast path's orientations carry float rounding (about
// 1e-7 rad), which a difference over 1 ms turns into about 1e-4 rad/s: bound 5e-4.
TEST(Step, AngularVelocityOfAKneeTurningAtAConstantRate) {
  for (const auto path : {osteon::StepPath::reference, osteon::StepPath::fast}) {
  const double tol = path == osteon::StepPath::reference ? 1e-6 : 5e-4;
  auto m = builtin_model();
  osteon::PoseState st(*m, {path, osteon::kOutputAngularVelocity});
  Driver d{*m, {}};
  const auto knee = *m->channel_index("knee_l");
  const double rate = 2.0;  // rad/s
  for (int cycle = 0; cycle <= 100; ++cycle) {
    std::vector<double> a(m->channel_count, 0.0);
    a[knee] = 0.1 + rate * cycle * 1e-3;
    d.set(a, cycle * 1'000'000);
    osteon::step(*m, st, d.readings, cycle * 1'000'000);
  }
  const auto shin = *m->bone_index("shin_l");
  const auto thigh = *m->bone_index("thigh_l");
  // The knee axis is the shin's local x, which at rest is world -X (and the thigh is at rest).
  const glm::dvec3 axis_world = st.bones[thigh].orientation * (glm::conjugate(m->rest_world_rotation[thigh]) *
                                                               (m->rest_world_rotation[shin] * glm::dvec3(1, 0, 0)));
  const glm::dvec3 w = st.bones[shin].angular_velocity;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(w[k], rate * axis_world[k], tol) << osteon::step_path_name(path);
  EXPECT_NEAR(glm::length(st.bones[thigh].angular_velocity), 0.0, 1e-12);  // exact: the thigh does not move
  }
}

#ifdef OSTEON_SANITIZED
constexpr int kLongRunCycles = 100'000;  // sanitizer builds are ~50x slower; native runs do 1,000,000
#else
constexpr int kLongRunCycles = 1'000'000;
#endif

// The pose is recomputed from the joint angles every cycle, so the pose itself cannot drift;
// what does accumulate in PoseState is the channel state: each encoder's unwrapped count (a
// running sum of the steps between readings, rollovers included), its rollover count, and the
// One Euro filters' value and speed (lumbar_*). So: every encoder's zero is put next to its
// counter's wrap-around (a 12-bit absolute turn, the elbows' 16-bit incremental counter), the
// motion crosses it back and forth hundreds of times, and the run ends held still at angles
// away from rest, on the other side of each wrap from the start (an unwrapping error that a
// return to the start would undo, or a filter bias proportional to the angle, then shows).
// The end state must be what a fresh PoseState computes from the final reading alone (on the
// rig's own zero offsets, where that first reading is unambiguous), the filtered angles the
// analytic final angles, the unwrapped counts the true continuous counts, and the rollover
// counts the number of wrap-arounds the true counts crossed.
TEST(Step, LongRunThroughCounterRolloversAndFiltersEndsAtTheFromScratchPose) {
  auto m = builtin_model(0.01);
  const auto fresh_model = builtin_model(0.01);  // the rig's zero offsets, for the from-scratch pose
  const double deg = std::numbers::pi / 180.0;
  std::vector<double> centre(m->channel_count, 0.0), final_angle(m->channel_count, 0.0), modulus(m->channel_count, 0.0);
  std::size_t encoders = 0;
  for (std::size_t c = 0; c < m->channel_count; ++c) {
    auto& cal = m->channels[c];
    const double per_joint_turn = cal.counts_per_rev * cal.gear_ratio;
    switch (cal.kind) {
      case osteon::ChannelKind::absolute:  // the turn wraps 3.25 + c counts above the zero angle
        modulus[c] = cal.counts_per_rev;
        cal.zero_offset = cal.counts_per_rev - 3.25 - static_cast<double>(c);
        final_angle[c] = (15.0 + 0.5 * static_cast<double>(c)) * deg;
        break;
      case osteon::ChannelKind::incremental:  // the counter wraps at +60 degrees of the joint
        modulus[c] = std::ldexp(1.0, static_cast<int>(cal.counter_bits));
        cal.zero_offset = modulus[c] - per_joint_turn * 60.0 / 360.0;
        centre[c] = 60.0 * deg;
        final_angle[c] = 100.0 * deg;
        break;
      case osteon::ChannelKind::angle:
        final_angle[c] = 10.0 * deg;
        break;
    }
    if (cal.kind != osteon::ChannelKind::angle) ++encoders;
  }
  ASSERT_GE(encoders, 20u);
  // The true continuous count of channel c at angle a (what unwrapping must reconstruct).
  const auto true_count = [&](std::size_t c, double a) {
    const auto& cal = m->channels[c];
    return cal.zero_offset + a * cal.gear_ratio / (2.0 * std::numbers::pi) * cal.direction * cal.counts_per_rev;
  };
  // The reference path: this test is about the channel state (the pose is recomputed from the
  // DOFs every cycle on either path), and its pose bound (1e-10) is below float's rounding.
  osteon::PoseState st(*m, {osteon::StepPath::reference, osteon::kOutputAll});
  Driver d{*m, {}};
  std::vector<double> a(m->channel_count, 0.0), last_count(m->channel_count, 0.0);
  std::vector<std::uint64_t> crossings(m->channel_count, 0);
  constexpr int kHold = 5000;  // 5 s still at the end: One Euro at 1 Hz settles to e^-31 of its error
  std::int64_t t = 0;
  for (int cycle = 1; cycle <= kLongRunCycles; ++cycle) {
    t = static_cast<std::int64_t>(cycle) * 1'000'000;
    for (std::size_t c = 0; c < m->channel_count; ++c)  // starts at centre - 0.8 rad: below every wrap
      a[c] = cycle > kLongRunCycles - kHold ? final_angle[c]
                                            : centre[c] - 0.8 * std::cos(cycle * 1e-3 * (1.0 + 0.1 * static_cast<double>(c)));
    for (std::size_t c = 0; c < m->channel_count; ++c) {
      if (modulus[c] == 0.0) continue;
      const double n = true_count(c, a[c]);
      if (cycle > 1) crossings[c] += static_cast<std::uint64_t>(std::abs(std::floor(n / modulus[c]) - std::floor(last_count[c] / modulus[c])));
      last_count[c] = n;
    }
    d.set(a, t);
    osteon::step(*m, st, d.readings, t);
  }
  EXPECT_EQ(st.counters.cycles, static_cast<std::uint64_t>(kLongRunCycles));

  // From scratch: a fresh state, the final angles read once.
  osteon::PoseState fresh(*fresh_model, {osteon::StepPath::reference, osteon::kOutputAll});
  Driver fd{*fresh_model, {}};
  fd.set(final_angle, t);
  osteon::step(*fresh_model, fresh, fd.readings, t);

  // Tolerances: a correct run differs from the fresh one only by the rounding of a million
  // additions to the unwrapped counts and by the filters' residual after the hold (e^-31 of a
  // radian); measured (native build): 0 counts, 5e-15 rad, pose 6e-15. The bounds (1e-7 counts,
  // 1e-10 rad and m) leave room for other compilers and FPUs; the faults this catches are a whole
  // counter or turn (4096 counts and up), a filter bias, or a float-precision accumulation
  // (about 1e-5 counts and up).
  constexpr double kCountTol = 1e-7, kAngleTol = 1e-10, kPoseTol = 1e-10;
  double worst_count = 0, worst_angle = 0, worst_pose = 0;
  for (std::size_t c = 0; c < m->channel_count; ++c) {
    const auto& cs = st.channels[c];
    worst_angle = std::max(worst_angle, std::abs(cs.filtered - final_angle[c]));
    EXPECT_NEAR(cs.filtered, final_angle[c], kAngleTol) << m->channel_names[c];
    EXPECT_NEAR(cs.filtered, fresh.channels[c].filtered, kAngleTol) << m->channel_names[c];
    if (modulus[c] == 0.0) continue;
    worst_count = std::max(worst_count, std::abs(cs.unwrapped - true_count(c, final_angle[c])));
    EXPECT_NEAR(cs.unwrapped, true_count(c, final_angle[c]), kCountTol) << m->channel_names[c];
    EXPECT_EQ(cs.rollovers, crossings[c]) << m->channel_names[c];
    // At least once per 10,000 cycles (100 natively, 10 in the shorter sanitizer run; seen: 31 or
    // more per 100,000 cycles).
    EXPECT_GT(crossings[c], static_cast<unsigned>(kLongRunCycles / 10'000)) << m->channel_names[c]
        << ": the motion must cross the wrap-around";
  }
  for (std::size_t i = 0; i < m->dof_count; ++i) EXPECT_NEAR(st.dof[i], fresh.dof[i], kAngleTol) << "dof " << i;
  for (std::size_t b = 0; b < m->bone_count; ++b) {
    const auto& p = st.bones[b];
    const auto& q = fresh.bones[b];
    for (int k = 0; k < 3; ++k) {
      worst_pose = std::max(worst_pose, std::abs(p.position[k] - q.position[k]));
      EXPECT_NEAR(p.position[k], q.position[k], kPoseTol) << m->bone_names[b];
    }
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        worst_pose = std::max(worst_pose, std::abs(p.rotation[i][k] - q.rotation[i][k]));
        EXPECT_NEAR(p.rotation[i][k], q.rotation[i][k], kPoseTol) << m->bone_names[b];
      }
    EXPECT_LT(glm::length(p.angular_velocity), 1e-9) << m->bone_names[b] << ": held still";
    EXPECT_EQ(p.flags, q.flags) << m->bone_names[b];
  }
  // The end pose is away from rest, past the wrap: the right elbow at 100 degrees.
  const auto& elbow = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("forearm_r")])];
  EXPECT_NEAR(st.dof[elbow.first_dof], 100.0 * deg, kAngleTol);
  std::printf("[long run] %d cycles: worst |unwrapped - true| %.2e counts, |filtered - final| %.2e rad, |pose - fresh| %.2e\n",
              kLongRunCycles, worst_count, worst_angle, worst_pose);
}

TEST(Step, LimitsClampAndFlag) {
  auto m = builtin_model();
  osteon::PoseState st(*m);
  Driver d{*m, {}};
  std::vector<double> a(m->channel_count, 0.0);
  a[*m->channel_index("knee_r")] = 170.0 * std::numbers::pi / 180.0;  // limit 150
  d.set(a, 1000);
  EXPECT_EQ(osteon::step(*m, st, d.readings, 1000), osteon::StepStatus::degraded);
  const auto& j = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("shin_r")])];
  EXPECT_NEAR(st.dof[j.first_dof] * 180.0 / std::numbers::pi, 150.0, 1e-12);
  EXPECT_NE(st.bones[*m->bone_index("shin_r")].flags & osteon::kBoneClamped, 0);
  EXPECT_EQ(st.bones[*m->bone_index("shin_l")].flags, 0);
  EXPECT_EQ(st.counters.clamped_dofs, 1u);
}

TEST(Step, StaleChannelHoldsOrReturnsToNeutralAndRecovers) {
  auto m = builtin_model();
  osteon::PoseState st(*m);
  Driver d{*m, {}};
  const auto knee = *m->channel_index("knee_l");       // policy neutral, 500 ms
  const auto lumbar = *m->channel_index("lumbar_flexion");  // policy hold (and One Euro filtered)
  std::vector<double> a(m->channel_count, 0.0);
  a[knee] = 1.0;
  a[lumbar] = 0.4;
  std::int64_t t = 0;
  for (int i = 0; i < 3000; ++i) {  // 3 s at 1 kHz: the filter settles
    t += 1'000'000;
    d.set(a, t);
    osteon::step(*m, st, d.readings, t);
  }
  const auto kj = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("shin_l")])].first_dof;
  const auto lj = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("lower_spine")])].first_dof;
  EXPECT_NEAR(st.dof[kj], 1.0, 1e-12);
  EXPECT_NEAR(st.dof[lj], 0.4, 1e-6);
  // Every channel but those two keeps reporting; those two go silent.
  auto others = [&](std::int64_t now) {
    d.set(a, now);
    std::erase_if(d.readings, [&](const osteon::Reading& r) { return r.channel == knee || r.channel == lumbar; });
  };
  const std::int64_t silent_from = t;
  for (int i = 0; i < 40; ++i) {  // within the 50 ms timeout: still fresh
    t += 1'000'000;
    others(t);
    osteon::step(*m, st, d.readings, t);
  }
  EXPECT_EQ(st.bones[*m->bone_index("shin_l")].flags & osteon::kBoneStale, 0);
  t = silent_from + 50'000'000 + 1;  // stale now
  others(t);
  osteon::step(*m, st, d.readings, t);
  EXPECT_NE(st.bones[*m->bone_index("shin_l")].flags & osteon::kBoneStale, 0);
  EXPECT_NE(st.bones[*m->bone_index("lower_spine")].flags & osteon::kBoneStale, 0);
  const std::int64_t stale_at = t;
  t = stale_at + 250'000'000;  // half the return time
  others(t);
  osteon::step(*m, st, d.readings, t);
  EXPECT_NEAR(st.dof[kj], 0.5, 1e-9);   // neutral policy: halfway back to 0
  EXPECT_NEAR(st.dof[lj], 0.4, 1e-6);   // hold policy: unchanged
  t = stale_at + 600'000'000;
  others(t);
  osteon::step(*m, st, d.readings, t);
  EXPECT_NEAR(st.dof[kj], 0.0, 1e-12);  // back at neutral, and stays there
  // Recovery: readings again.
  a[knee] = 0.7;
  t += 1'000'000;
  d.set(a, t);
  osteon::step(*m, st, d.readings, t);
  EXPECT_NEAR(st.dof[kj], 0.7, 1e-12);
  EXPECT_EQ(st.bones[*m->bone_index("shin_l")].flags, 0);
}

TEST(Step, FaultedAndNonFiniteReadingsAreFlaggedAndHeld) {
  auto m = builtin_model();
  osteon::PoseState st(*m);
  Driver d{*m, {}};
  const auto knee = *m->channel_index("hips_flexion");  // a hold-policy joint
  std::vector<double> a(m->channel_count, 0.0);
  a[knee] = 0.3;
  d.set(a, 1000);
  osteon::step(*m, st, d.readings, 1000);
  const auto kj = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("hips")])].first_dof;
  a[knee] = 0.45;
  d.set(a, 2000);
  d.readings[knee].flags = osteon::kReadingFault;
  osteon::step(*m, st, d.readings, 2000);
  EXPECT_NEAR(st.dof[kj], 0.3, 1e-12);
  EXPECT_NE(st.bones[*m->bone_index("hips")].flags & osteon::kBoneFaulted, 0);
  d.set(a, 3000);
  d.readings[knee].value = std::numeric_limits<double>::quiet_NaN();
  osteon::step(*m, st, d.readings, 3000);
  EXPECT_NEAR(st.dof[kj], 0.3, 1e-12);
  EXPECT_EQ(st.counters.rejected_readings, 1u);
  for (std::size_t b = 0; b < m->bone_count; ++b)
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(st.bones[b].position[k]));
  d.set(a, 4000);
  osteon::step(*m, st, d.readings, 4000);
  EXPECT_NEAR(st.dof[kj], 0.45, 1e-12);
}

TEST(Step, UnknownChannelsAreCountedAndIgnored) {
  auto m = builtin_model();
  osteon::PoseState st(*m, {osteon::StepPath::fast, osteon::kOutputMatrices});
  const osteon::Reading r[] = {{static_cast<std::uint16_t>(m->channel_count), 0, 5.0, 1}, {9999, 0, 1.0, 1}};
  osteon::step(*m, st, r, 1);
  EXPECT_EQ(st.counters.unknown_channel_readings, 2u);
  expect_pose_is_rest(*m, st, 1e-12);
}

// A reading older than the channel's last one (a reordered frame that slipped through, a
// transport whose timestamps are the sender's): dropped and counted, the channel's time and
// value never move back.
TEST(Step, ReadingsOlderThanTheChannelsLastAreCountedAndNeverMoveItBack) {
  auto m = builtin_model();
  osteon::PoseState st(*m);
  Driver d{*m, {}};
  const auto hips = *m->channel_index("hips_flexion");  // no filter: the value is the reading's
  const auto kj = m->joints[static_cast<std::size_t>(m->joint_of_bone[*m->bone_index("hips")])].first_dof;
  std::vector<double> a(m->channel_count, 0.0);
  a[hips] = 0.3;
  d.set(a, 2'000'000);
  osteon::step(*m, st, d.readings, 2'000'000);
  ASSERT_NEAR(st.dof[kj], 0.3, 1e-12);
  a[hips] = 0.45;
  d.set(a, 1'000'000);  // every channel's reading stamped before its last one
  osteon::step(*m, st, d.readings, 3'000'000);
  EXPECT_EQ(st.channels[hips].last_ns, 2'000'000);
  EXPECT_NEAR(st.dof[kj], 0.3, 1e-12);
  EXPECT_EQ(st.counters.backward_readings, m->channel_count);
  // The same time again is not older: used (two readings of one instant).
  d.set(a, 2'000'000);
  osteon::step(*m, st, d.readings, 3'000'000);
  EXPECT_NEAR(st.dof[kj], 0.45, 1e-12);
  EXPECT_EQ(st.counters.backward_readings, m->channel_count);
  // A channel never seen accepts any time.
  osteon::PoseState fresh(*m);
  d.set(a, -5);
  osteon::step(*m, fresh, d.readings, 0);
  EXPECT_EQ(fresh.counters.backward_readings, 0u);
  EXPECT_EQ(fresh.channels[hips].last_ns, -5);
}

}  // namespace
