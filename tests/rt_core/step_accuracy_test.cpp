// The fast path against the reference path (the ground truth): the trigonometry's error bound,
// 10,000 random poses on the 13- and 64-bone models, whole cycles through step(), rigidity, and
// outputs on demand (what is not requested is NaN, what is requested equals the reference).
#include "test_model.hpp"

#include <osteon/rt_core/fast_math.hpp>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <random>

namespace {
using osteon::PoseState;
using osteon::SkeletonModel;
using osteon::StepOptions;
using osteon::StepPath;

constexpr StepOptions kFast{StepPath::fast, osteon::kOutputWorldPose};
constexpr StepOptions kReference{StepPath::reference, osteon::kOutputWorldPose};

// The angle between two orientations, accurate for tiny angles: 2 asin |vec(a conj(b))|.
double angle_between(const glm::dquat& a, const glm::dquat& b) {
  const glm::dquat d = a * glm::conjugate(b);
  return 2.0 * std::asin(std::min(1.0, glm::length(glm::dvec3(d.x, d.y, d.z))));
}

// The skeleton's size: the diagonal of the rest centres' bounding box.
double skeleton_size(const SkeletonModel& m) {
  glm::dvec3 lo(1e300), hi(-1e300);
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    lo = glm::min(lo, m.rest_world_position[b]);
    hi = glm::max(hi, m.rest_world_position[b]);
  }
  return glm::length(hi - lo);
}

TEST(StepFastMath, SinCosWithinItsDocumentedBound) {
  constexpr int kPoints = 1 << 20;
  constexpr double kHalfPi = std::numbers::pi / 2.0;
  double worst_s = 0.0, worst_c = 0.0;
  for (int i = 0; i <= kPoints; ++i) {
    const float r = static_cast<float>(-kHalfPi + std::numbers::pi * i / kPoints);
    float s = 0.0f, c = 0.0f;
    osteon::sincos_halfpi_f(r, s, c);
    worst_s = std::max(worst_s, std::abs(static_cast<double>(s) - std::sin(static_cast<double>(r))));
    worst_c = std::max(worst_c, std::abs(static_cast<double>(c) - std::cos(static_cast<double>(r))));
  }
  std::printf("[fast sincos] worst |sin error| %.3g, |cos error| %.3g over %d points of [-pi/2, pi/2]\n", worst_s, worst_c,
              kPoints);
  EXPECT_LE(worst_s, 2.4e-7);
  EXPECT_LE(worst_c, 2.4e-7);
  float s = 1.0f, c = 0.0f;
  osteon::sincos_halfpi_f(0.0f, s, c);
  EXPECT_EQ(s, 0.0f);  // exact at rest: a joint at neutral is exactly the identity
  EXPECT_EQ(c, 1.0f);
}

TEST(StepFastMath, ReductionModuloPiKeepsTheRotation) {
  std::mt19937_64 g(17);
  std::uniform_real_distribution<double> u(-1e5, 1e5);
  for (int i = 0; i < 100'000; ++i) {
    const double x = i < 50'000 ? u(g) * 1e-4 : u(g);  // |x| up to 10 rad, then up to 1e5
    const double r = osteon::reduce_mod_pi(x);
    ASSERT_LE(std::abs(r), std::numbers::pi / 2.0 + 1e-15) << x;
    // (cos r, sin r) = +-(cos x, sin x): the same rotation.
    const double same = std::abs(std::cos(r) * std::cos(x) + std::sin(r) * std::sin(x));
    ASSERT_NEAR(same, 1.0, 1e-10) << x;
  }
  for (double bad : {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::quiet_NaN(), 1e300}) {
    EXPECT_TRUE(std::isfinite(osteon::reduce_mod_pi(bad)));
    EXPECT_LE(std::abs(osteon::reduce_mod_pi(bad)), std::numbers::pi / 2.0);
  }
}

struct Worst {
  double position = 0.0;     // relative to the skeleton's size
  double orientation = 0.0;  // rad
};

// Random DOF values: within the limits where they are finite, else in [-pi, pi]; one pose in
// ten far out (up to 20 rad), which the reduction modulo pi must bring back.
void random_dofs(const SkeletonModel& m, std::mt19937_64& g, PoseState& a, PoseState& b) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const bool far = u(g) < 0.1;
  for (std::size_t j = 0; j < m.joint_count; ++j) {
    const auto& d = m.joints[j];
    for (std::size_t k = 0; k < d.dofs; ++k) {
      const double lo = std::max(d.lower[k], far ? -20.0 : -std::numbers::pi);
      const double hi = std::min(d.upper[k], far ? 20.0 : std::numbers::pi);
      const double v = lo + (hi - lo) * u(g);
      a.dof[d.first_dof + k] = v;
      b.dof[d.first_dof + k] = v;
    }
  }
}

Worst compare(const SkeletonModel& m, const PoseState& fast, const PoseState& ref, double size) {
  Worst w;
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    w.position = std::max(w.position, glm::length(fast.bones[b].position - ref.bones[b].position) / size);
    w.orientation = std::max(w.orientation, angle_between(fast.bones[b].orientation, ref.bones[b].orientation));
  }
  return w;
}

void random_poses_match_the_reference(const SkeletonModel& m, const char* name, const osteon::FastStepVariant& variant);

void random_poses_match_the_reference(const SkeletonModel& m, const char* name) {
  for (const auto& variant : osteon::fast_step_variants()) {
    if (variant.supported) random_poses_match_the_reference(m, name, variant);
  }
}

void random_poses_match_the_reference(const SkeletonModel& m, const char* name, const osteon::FastStepVariant& variant) {
  SCOPED_TRACE(variant.name);
  auto fast = std::make_unique<PoseState>(m, kFast);
  auto ref = std::make_unique<PoseState>(m, kReference);
  const double size = skeleton_size(m);
  ASSERT_GT(size, 0.0);
  std::mt19937_64 g(2026);
  Worst worst;
  for (int pose = 0; pose < 10'000; ++pose) {
    random_dofs(m, g, *fast, *ref);
    variant.forward_kinematics(m, *fast);
    osteon::forward_kinematics_reference(m, *ref);
    const Worst w = compare(m, *fast, *ref, size);
    worst.position = std::max(worst.position, w.position);
    worst.orientation = std::max(worst.orientation, w.orientation);
    for (std::size_t b = 0; b < m.bone_count; ++b) {
      const auto& p = fast->bones[b];
      ASSERT_NEAR(glm::length(p.orientation), 1.0, 1e-15) << name << " " << m.bone_names[b];
      ASSERT_GE(p.orientation.w, 0.0);
      // Independent of the reference: the local rotation is the rest local rotation times
      // the joint's rotation (joint_rotation in double, within float's rounding).
      const int j = m.joint_of_bone[b];
      if (j >= 0) {
        const auto& d = m.joints[static_cast<std::size_t>(j)];
        const glm::dquat expect = m.rest_local_rotation[b] * osteon::joint_rotation(d, &fast->dof[d.first_dof]);
        ASSERT_LT(angle_between(fast->local_rotation[b], expect), 2e-6) << name << " " << m.bone_names[b];
      }
    }
  }
  std::printf("[fast (%s) vs reference] %s, 10,000 random poses: worst position error %.3g of the skeleton's size (%.3g), "
              "worst orientation error %.3g rad\n",
              variant.name, name, worst.position, size, worst.orientation);
  EXPECT_LE(worst.position, 1e-5);
  EXPECT_LE(worst.orientation, 1e-5);
  EXPECT_GT(worst.orientation, 0.0);  // really two different computations
}

TEST(StepAccuracy, FastPathMatchesTheReferenceOnTenThousandRandomPoses13Bones) {
  random_poses_match_the_reference(*osteon::test::builtin_model(0.01), "13 bones");
}

TEST(StepAccuracy, FastPathMatchesTheReferenceOnTenThousandRandomPoses64Bones) {
  random_poses_match_the_reference(*osteon::test::model64(), "64 bones");
}

// Whole cycles (readings, calibration, transmissions, limits, then the pose) on both paths.
TEST(StepAccuracy, WholeCyclesOnBothPathsAgree) {
  for (const auto& variant : osteon::fast_step_variants()) {
  if (!variant.supported) continue;
  SCOPED_TRACE(variant.name);
  for (const auto& m : {osteon::test::builtin_model(0.01), osteon::test::model64()}) {
    auto fast = std::make_unique<PoseState>(*m, StepOptions{StepPath::fast, osteon::kOutputAll});
    auto ref = std::make_unique<PoseState>(*m, StepOptions{StepPath::reference, osteon::kOutputAll});
    const double size = skeleton_size(*m);
    std::mt19937_64 g(7);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    std::vector<osteon::Reading> readings(m->channel_count);
    for (int cycle = 1; cycle <= 500; ++cycle) {
      const std::int64_t t = cycle * 1'000'000LL;
      for (std::size_t c = 0; c < m->channel_count; ++c)
        readings[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m->channels[c], u(g)), t};
      const auto sf = variant.step(*m, *fast, readings, t);
      const auto sr = osteon::step_reference(*m, *ref, readings, t);
      ASSERT_EQ(sf, sr);
      // The fast calibration rounds differently (radians per count precomputed, the filters'
      // coefficients rearranged): the DOF values agree to rounding.
      for (std::size_t i = 0; i < m->dof_count; ++i) ASSERT_NEAR(fast->dof[i], ref->dof[i], 1e-12);
      const Worst w = compare(*m, *fast, *ref, size);
      ASSERT_LE(w.position, 1e-5) << "cycle " << cycle;
      ASSERT_LE(w.orientation, 1e-5) << "cycle " << cycle;
      for (std::size_t b = 0; b < m->bone_count; ++b) {
        const auto& p = fast->bones[b];
        const auto& q = ref->bones[b];
        ASSERT_EQ(p.flags, q.flags);
        // The optional outputs are computed in double from the world pose on both paths.
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) ASSERT_NEAR(p.rotation[i][k], q.rotation[i][k], 2e-5);
        for (int i = 0; i < 4; ++i)
          for (int k = 0; k < 4; ++k) ASSERT_NEAR(p.skinning[i][k], q.skinning[i][k], 2e-5 * std::max(1.0, size));
        ASSERT_NEAR(glm::length(p.skin_real), 1.0, 1e-14);
        ASSERT_NEAR(glm::dot(p.skin_real, p.skin_dual), 0.0, 1e-14);
        // 1.5 rad steps at 1 kHz: ~1e3 rad/s; an orientation error e gives e / dt.
        ASSERT_LE(glm::length(p.angular_velocity - q.angular_velocity), 2.0 * 1e-5 / 1e-3) << "cycle " << cycle;
      }
    }
  }
  }
}

// The fast path's calibration against the reference's calibrate_reading, reading by reading, on
// every channel kind and filter: rollovers in both directions, two readings of one channel in a
// cycle, repeated and backward time stamps, fault flags, and absurd values (finite raw values
// that overflow the filter are a fault and leave the channel as it was). The bookkeeping (seen,
// faulted, rollovers, last raw value and time, the step's counters and status) is equal; the
// values agree to rounding.
// 9 channels on 3 ball joints: absolute, incremental (12 bits) and angle, each without a filter,
// with the low-pass and with the One Euro filter, with gears and directions.
std::unique_ptr<SkeletonModel> calibration_kinds_model() {
  std::vector<osteon::BoneRest> bones;
  osteon::RigConfig rig;
  rig.source = "calibration kinds";
  const osteon::ChannelKind kinds[] = {osteon::ChannelKind::absolute, osteon::ChannelKind::incremental,
                                       osteon::ChannelKind::angle};
  const osteon::FilterKind filters[] = {osteon::FilterKind::none, osteon::FilterKind::lowpass, osteon::FilterKind::one_euro};
  for (int b = 0; b < 4; ++b) {
    osteon::BoneRest r;
    r.name = "b" + std::to_string(b);
    if (b > 0) r.parent = "b" + std::to_string(b - 1);
    r.frame.centre = {0.0, 0.1 * b, 0.0};
    bones.push_back(r);
  }
  for (int k = 0; k < 3; ++k) {
    osteon::JointConfig j;
    j.bone = "b" + std::to_string(k + 1);
    j.type = osteon::JointType::ball;
    for (int f = 0; f < 3; ++f) {
      osteon::ChannelCalibration cal;
      cal.kind = kinds[k];
      cal.counts_per_rev = k == 0 ? 4096.0 : 2000.0;
      cal.counter_bits = 12;
      cal.gear_ratio = f == 1 ? 2.5 : 1.0;
      cal.direction = f == 2 ? -1.0 : 1.0;
      cal.zero_offset = k == 2 ? 0.25 : 1000.0 + 10.0 * f;
      cal.filter.kind = filters[f];
      cal.filter.cutoff_hz = 7.0;
      cal.filter.min_cutoff_hz = 1.5;
      cal.filter.beta = 0.4;
      cal.filter.d_cutoff_hz = 2.0;
      const std::string name = "c" + std::to_string(3 * k + f);
      rig.channels.push_back({name, cal});
      j.inputs.push_back({name, static_cast<std::size_t>(f), 1.0});
    }
    rig.joints.push_back(j);
  }
  auto built = osteon::build_skeleton_model(bones, rig);
  if (!built) throw std::runtime_error(built.error().message);
  return std::make_unique<SkeletonModel>(std::move(*built));
}

// Both paths' channel state, counters, DOFs and flags after a cycle: equal bookkeeping, values
// to rounding (the speed: a difference quotient, see below).
void expect_same_cycle(const SkeletonModel& m, const PoseState& fast, const PoseState& ref, double& worst_value,
                       double& worst_speed) {
  const auto& a = fast.counters;
  const auto& b = ref.counters;
  ASSERT_EQ(a.rejected_readings, b.rejected_readings);
  ASSERT_EQ(a.backward_readings, b.backward_readings);
  ASSERT_EQ(a.unknown_channel_readings, b.unknown_channel_readings);
  ASSERT_EQ(a.stale_channels, b.stale_channels);
  ASSERT_EQ(a.faulted_channels, b.faulted_channels);
  ASSERT_EQ(a.clamped_dofs, b.clamped_dofs);
  for (std::size_t bone = 0; bone < m.bone_count; ++bone) ASSERT_EQ(fast.bones[bone].flags, ref.bones[bone].flags);
  for (std::size_t c = 0; c < m.channel_count; ++c) {
    const auto& x = fast.channels[c];
    const auto& y = ref.channels[c];
    SCOPED_TRACE(testing::Message() << "channel " << m.channel_names[c]);
    ASSERT_EQ(x.seen, y.seen);
    ASSERT_EQ(x.faulted, y.faulted);
    ASSERT_EQ(x.rollovers, y.rollovers);
    ASSERT_EQ(x.last_raw, y.last_raw);
    ASSERT_EQ(x.last_ns, y.last_ns);
    const auto diff = [](double p, double q) { return std::abs(p - q) / std::max(1.0, std::abs(q)); };
    worst_value = std::max({worst_value, diff(x.unwrapped, y.unwrapped), diff(x.angle, y.angle), diff(x.filtered, y.filtered)});
    worst_speed = std::max(worst_speed, diff(x.speed, y.speed));
    // Values to 1e-12; the speed is a difference quotient over dt (down to 1 us here), so an
    // angle's last bit becomes 1e-10 rad/s of speed.
    ASSERT_LE(diff(x.unwrapped, y.unwrapped), 1e-12);
    ASSERT_LE(diff(x.angle, y.angle), 1e-12);
    ASSERT_LE(diff(x.filtered, y.filtered), 1e-12);
    ASSERT_LE(diff(x.speed, y.speed), 1e-8);
  }
  for (std::size_t i = 0; i < m.dof_count; ++i) ASSERT_NEAR(fast.dof[i], ref.dof[i], 1e-12);
}

TEST(StepAccuracy, FastCalibrationMatchesTheReferenceOnEveryKindAndFilter) {
  const auto model = calibration_kinds_model();
  const SkeletonModel& m = *model;
  ASSERT_EQ(m.channel_count, 9u);
  for (const auto& variant : osteon::fast_step_variants()) {
    if (!variant.supported) continue;
    SCOPED_TRACE(variant.name);
    auto fast = std::make_unique<PoseState>(m, kFast);
    auto ref = std::make_unique<PoseState>(m, kReference);
    std::mt19937_64 g(99);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<double> raw(m.channel_count, 0.0);
    std::uint64_t faults = 0, rollovers = 0, backward = 0;
    double worst_value = 0.0, worst_speed = 0.0;
    for (int cycle = 1; cycle <= 20'000; ++cycle) {
      const std::int64_t t = cycle * 1'000'000LL;
      std::vector<osteon::Reading> readings;
      for (std::size_t c = 0; c < m.channel_count; ++c) {
        const auto& cal = m.channels[c];
        const double span = cal.kind == osteon::ChannelKind::angle ? 0.2
                            : cal.kind == osteon::ChannelKind::incremental ? 4096.0
                                                                            : cal.counts_per_rev;
        const int n = u01(g) < 0.1 ? 2 : 1;  // now and then two readings of a channel in a cycle
        for (int i = 0; i < n; ++i) {
          raw[c] += (u01(g) - 0.5) * 0.3 * span;  // steps up to 0.15 turn: rollovers both ways
          if (cal.kind != osteon::ChannelKind::angle) raw[c] -= span * std::floor(raw[c] / span);
          osteon::Reading r{static_cast<std::uint16_t>(c), 0, raw[c], t - (n - 1 - i) * 1000};
          const double x = u01(g);
          if (x < 0.002) r.flags = osteon::kReadingFault;
          else if (x < 0.004) r.value = 1e306;  // overflows the speed estimate (a fault)...
          else if (x < 0.006) r.value = -1e200;  // ... or is taken, then unwound
          else if (x < 0.009) r.t_ns = t - 3'000'000;  // behind the channel's last reading
          else if (x < 0.012) r.t_ns = t - 1'000'000;  // the same time as the last cycle: dt 0
          readings.push_back(r);
        }
      }
      const auto sf = variant.step(m, *fast, readings, t);
      const auto sr = osteon::step_reference(m, *ref, readings, t);
      ASSERT_EQ(sf, sr) << "cycle " << cycle;
      expect_same_cycle(m, *fast, *ref, worst_value, worst_speed);
      if (HasFatalFailure()) {
        ADD_FAILURE() << "cycle " << cycle;
        return;
      }
      const auto& b = ref->counters;
      faults = b.rejected_readings;
      backward = b.backward_readings;
    }
    for (std::size_t c = 0; c < m.channel_count; ++c) rollovers += ref->channels[c].rollovers;
    std::printf("[fast (%s) calibration] 20,000 cycles of 9 channels: %llu rollovers, %llu rejected, %llu backward; "
                "worst relative difference %.3g (values), %.3g (speed)\n",
                variant.name, static_cast<unsigned long long>(rollovers), static_cast<unsigned long long>(faults),
                static_cast<unsigned long long>(backward), worst_value, worst_speed);
    EXPECT_GT(rollovers, 1000u);  // the cases really happened
    EXPECT_GT(faults, 20u);
    EXPECT_GT(backward, 50u);
  }
}

// Rigidity as the reference path's test has it (tests/rt_core/step_test.cpp), on the fast path
// and on the 64-bone model too: the chain is double, so bone lengths and the centres' positions
// in the parent frame stay exact to 1e-12 and orientations unit to 1e-14.
TEST(StepAccuracy, FastPathSkeletonStaysRigid) {
  for (const auto& m : {osteon::test::builtin_model(0.01), osteon::test::model64()}) {
    auto st = std::make_unique<PoseState>(*m, kFast);
    std::mt19937_64 g(11);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    std::vector<osteon::Reading> readings(m->channel_count);
    for (int cycle = 1; cycle <= 2000; ++cycle) {
      const std::int64_t t = cycle * 1'000'000LL;
      for (std::size_t c = 0; c < m->channel_count; ++c)
        readings[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m->channels[c], u(g)), t};
      osteon::step(*m, *st, readings, t);
      for (std::size_t b = 0; b < m->bone_count; ++b) {
        const int p = m->parent[b];
        const auto& pose = st->bones[b];
        ASSERT_NEAR(glm::length(pose.orientation), 1.0, 1e-14);
        if (p < 0) continue;
        const auto& pp = st->bones[static_cast<std::size_t>(p)];
        ASSERT_NEAR(glm::length(pose.position - pp.position), glm::length(m->rest_local_position[b]), 1e-12);
        const glm::dvec3 in_parent = glm::conjugate(pp.orientation) * (pose.position - pp.position);
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(in_parent[k], m->rest_local_position[b][k], 1e-12);
      }
    }
  }
}

TEST(StepOutputs, WhatIsNotRequestedIsNaNAndWhatIsRequestedEqualsAllOutputs) {
  auto m = osteon::test::builtin_model(0.01);
  std::vector<osteon::Reading> readings(m->channel_count);
  const osteon::PoseOutputs each[] = {osteon::kOutputMatrices, osteon::kOutputSkinningMatrix, osteon::kOutputDualQuaternion,
                                      osteon::kOutputAngularVelocity};
  for (StepPath path : {StepPath::fast, StepPath::reference}) {
    for (osteon::PoseOutputs outs : each) {
      auto one = std::make_unique<PoseState>(*m, StepOptions{path, outs});
      auto all = std::make_unique<PoseState>(*m, StepOptions{path, osteon::kOutputAll});
      for (int cycle = 1; cycle <= 3; ++cycle) {
        const std::int64_t t = cycle * 1'000'000LL;
        for (std::size_t c = 0; c < m->channel_count; ++c)
          readings[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m->channels[c], 0.1 * cycle), t};
        osteon::step(*m, *one, readings, t);
        osteon::step(*m, *all, readings, t);
      }
      for (std::size_t b = 0; b < m->bone_count; ++b) {
        const auto& p = one->bones[b];
        const auto& q = all->bones[b];
        EXPECT_EQ(p.position, q.position);
        EXPECT_EQ(p.orientation, q.orientation);
        const bool mat = (outs & osteon::kOutputMatrices) != 0, skin = (outs & osteon::kOutputSkinningMatrix) != 0,
                   dq = (outs & osteon::kOutputDualQuaternion) != 0, vel = (outs & osteon::kOutputAngularVelocity) != 0;
        EXPECT_EQ(mat, p.rotation == q.rotation && p.transform == q.transform) << int{outs};
        EXPECT_EQ(!mat, std::isnan(p.rotation[1][2]) && std::isnan(p.transform[3][0])) << int{outs};
        EXPECT_EQ(skin, p.skinning == q.skinning) << int{outs};
        EXPECT_EQ(!skin, std::isnan(p.skinning[3][1])) << int{outs};
        EXPECT_EQ(dq, p.skin_real == q.skin_real && p.skin_dual == q.skin_dual) << int{outs};
        EXPECT_EQ(!dq, std::isnan(p.skin_real.w) && std::isnan(p.skin_dual.z)) << int{outs};
        EXPECT_EQ(vel, p.angular_velocity == q.angular_velocity) << int{outs};
        EXPECT_EQ(!vel, std::isnan(p.angular_velocity.y)) << int{outs};
      }
    }
  }
  // configure() switches a state's path and outputs (and resets it).
  PoseState st(*m);
  EXPECT_EQ(st.options, (StepOptions{StepPath::fast, osteon::kOutputWorldPose}));
  st.configure(*m, {StepPath::reference, osteon::kOutputMatrices});
  EXPECT_EQ(st.options.path, StepPath::reference);
  EXPECT_FALSE(std::isnan(st.bones[0].rotation[0][0]));
  EXPECT_TRUE(std::isnan(st.bones[0].skinning[0][0]));
}

TEST(StepOutputs, NamesParse) {
  StepPath p = StepPath::fast;
  EXPECT_TRUE(osteon::parse_step_path("reference", p));
  EXPECT_EQ(p, StepPath::reference);
  EXPECT_STREQ(osteon::step_path_name(p), "reference");
  EXPECT_FALSE(osteon::parse_step_path("quick", p));
  osteon::PoseOutputs o = 0;
  EXPECT_TRUE(osteon::parse_pose_output("angular_velocity", o));
  EXPECT_EQ(o, osteon::kOutputAngularVelocity);
  EXPECT_FALSE(osteon::parse_pose_output("velocity", o));
}


// The overflow edges, where a finite raw value makes a result infinite: the fast path faults
// exactly where the reference does. An incremental channel's absurd first reading (its 2 pi
// (counts - zero) overflows in the reference, not its counts times radians per count) and a One
// Euro filter whose cutoff becomes infinite (the reference's coefficient is then 1).
TEST(StepAccuracy, FastCalibrationFaultsWhereTheReferenceDoes) {
  const auto model = calibration_kinds_model();
  const SkeletonModel& m = *model;
  const auto incremental = static_cast<std::uint16_t>(*m.channel_index("c3"));
  const auto euro = static_cast<std::uint16_t>(*m.channel_index("c8"));
  ASSERT_EQ(m.channels[incremental].kind, osteon::ChannelKind::incremental);
  ASSERT_EQ(m.channels[euro].filter.kind, osteon::FilterKind::one_euro);
  ASSERT_EQ(m.channels[euro].kind, osteon::ChannelKind::angle);
  const std::vector<std::vector<osteon::Reading>> script = {
      {{incremental, 0, 1e308, 1'000'000}, {euro, 0, 0.0, 1'000'000}},
      {{incremental, 0, -1.7e308, 2'000'000}},
      {{incremental, 0, 5.0, 3'000'000}},  // the first reading taken
      {{incremental, 0, 9.0, 4'000'000}, {euro, 0, 1.5e308, 1'001'000'000}},
      {{euro, 0, 0.5, 1'002'000'000}},
  };
  for (const auto& variant : osteon::fast_step_variants()) {
    if (!variant.supported) continue;
    SCOPED_TRACE(variant.name);
    auto fast = std::make_unique<PoseState>(m, kFast);
    auto ref = std::make_unique<PoseState>(m, kReference);
    double worst_value = 0.0, worst_speed = 0.0;
    for (std::size_t i = 0; i < script.size(); ++i) {
      const std::int64_t t = script[i].back().t_ns;
      ASSERT_EQ(variant.step(m, *fast, script[i], t), osteon::step_reference(m, *ref, script[i], t)) << "cycle " << i;
      expect_same_cycle(m, *fast, *ref, worst_value, worst_speed);
      if (HasFatalFailure()) {
        ADD_FAILURE() << "cycle " << i;
        return;
      }
    }
    // What happened, on the reference: two absurd first readings refused, then 5 taken as the
    // first; the One Euro channel took the huge value (its coefficient 1), and the reading after
    // it, whose speed overflows, was refused.
    EXPECT_EQ(ref->counters.rejected_readings, 3u);
    EXPECT_TRUE(ref->channels[incremental].seen);
    EXPECT_EQ(ref->channels[incremental].unwrapped, 9.0);
    EXPECT_EQ(ref->channels[euro].last_raw, 1.5e308);
    EXPECT_TRUE(ref->channels[euro].faulted);
  }
}

// The stages read the joints' limits, neutral values, stale policies and bones from their per-DOF
// copy (SkeletonModel::fast), on both paths: the copy mirrors the joints.
TEST(StepAccuracy, PerDofConstantsMirrorTheJoints) {
  for (const auto& m : {osteon::test::builtin_model(0.01), osteon::test::model64(), calibration_kinds_model()}) {
    std::size_t dofs = 0;
    for (std::size_t j = 0; j < m->joint_count; ++j) {
      const auto& d = m->joints[j];
      for (std::size_t k = 0; k < d.dofs; ++k, ++dofs) {
        const std::size_t i = d.first_dof + k;
        EXPECT_EQ(m->fast.dof_neutral[i], d.neutral[k]);
        EXPECT_EQ(m->fast.dof_lower[i], d.lower[k]);
        EXPECT_EQ(m->fast.dof_upper[i], d.upper[k]);
        EXPECT_EQ(m->fast.dof_bone[i], d.bone);
        EXPECT_EQ(m->fast.dof_hold[i] != 0, d.stale == osteon::StalePolicy::hold);
        EXPECT_EQ(m->fast.dof_return_time_ns[i], static_cast<double>(d.return_time_ns));
      }
    }
    EXPECT_EQ(dofs, m->dof_count);
  }
}

}  // namespace
