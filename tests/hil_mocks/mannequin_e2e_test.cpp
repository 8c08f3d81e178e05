// Mock mannequin -> transport -> decoder -> step -> pose, in process: the scripted joint angles
// come back within the encoder resolution over CAN, CAN FD, HID and GPIO quadrature, and every
// injected fault is detected, counted and survived. What runs is the library's pipeline
// (osteon::bridge: sources, decoders, remaps, Pipeline::cycle) built from the test mannequin
// configs (tests/data/mannequins), its transports simulated by hil_mocks' SimulatedMannequin.
#include "simulated_pipeline.hpp"

#include <osteon/firmware_bridge/quadrature.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/kernel_endpoints.hpp>
#include <osteon/anatomy/frames.hpp>
#include <osteon/rt_core/rig_config.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace {
using osteon::test::Layout;
using osteon::test::SimulatedPipeline;
constexpr std::int64_t kMs = 1'000'000;

// The parameter of the parameterized tests, as before the port (it is part of their ctest names):
// the transport; which test mannequin it means is each suite's (with or without the GPIO elbow).
enum class Transport { can, canfd, hid, mixed };

// What cycles [from, to) ms brought: the worst |decoded - script| / resolution over channels
// that were fresh at that cycle (lag_ns: how late values arrive, their timestamp being the
// arrival), and the readings that arrived, against one per channel of every transport whose
// link was up (expected) and of every transport (full).
struct RunResult {
  double worst = 0.0;
  std::uint64_t cycles = 0, readings = 0, expected = 0, full = 0;
};

RunResult run(SimulatedPipeline& b, int from, int to, std::int64_t lag_ns = 0) {
  RunResult r;
  for (int ms = from; ms < to; ++ms) {
    const std::int64_t t = ms * kMs;
    r.readings += b.cycle(t);
    r.expected += b.up_readings();
    r.full += b.full_readings();
    ++r.cycles;
    for (std::size_t c = 0; c < b.model().channel_count; ++c) {
      const auto& cs = b.state().channels[c];
      if (!cs.seen || t - cs.last_ns > 5 * kMs) continue;  // not fresh: compared elsewhere
      r.worst = std::max(r.worst, std::abs(b.decoded(c) - b.script(c, cs.last_ns - lag_ns)) / b.resolution(c));
    }
  }
  return r;
}

// Exact: the script within the encoder resolution (rounding to the nearest count) for what was
// fresh. Recovered: that, and every transport up and every one of its readings in, every cycle
// (a run where nothing decodes has nothing fresh to compare: the readings count catches it).
::testing::AssertionResult exact(const RunResult& r) {
  if (r.worst > 0.5 + 1e-9) return ::testing::AssertionFailure() << "off by " << r.worst << " encoder steps";
  return ::testing::AssertionSuccess();
}
::testing::AssertionResult recovered(const RunResult& r) {
  if (auto e = exact(r); !e) return e;
  if (r.cycles == 0) return ::testing::AssertionFailure() << "no cycle ran";
  if (r.expected != r.full)
    return ::testing::AssertionFailure() << "links not all up: " << r.expected << " of " << r.full << " readings' transports";
  if (r.readings != r.full)
    return ::testing::AssertionFailure() << r.readings << " readings in " << r.cycles << " cycles, expected " << r.full;
  return ::testing::AssertionSuccess();
}

void expect_pose_finite_and_rigid(const SimulatedPipeline& b) {
  const auto& m = b.model();
  for (std::size_t i = 0; i < m.bone_count; ++i) {
    const auto& p = b.state().bones[i];
    ASSERT_NEAR(glm::length(p.orientation), 1.0, 1e-12);
    const int parent = m.parent[i];
    if (parent >= 0) {
      ASSERT_NEAR(glm::length(p.position - b.state().bones[static_cast<std::size_t>(parent)].position),
                  glm::length(m.rest_local_position[i]), 1e-12);
    }
  }
}

std::uint64_t u(const nlohmann::json& j, const char* key) { return j.at(key).get<std::uint64_t>(); }

class MannequinEndToEnd : public ::testing::TestWithParam<Transport> {};

TEST_P(MannequinEndToEnd, ScriptedMotionComesBackWithinTheEncoderResolution) {
  // Classic CAN with the elbow on GPIO quadrature, CAN FD, HID.
  SimulatedPipeline b(GetParam() == Transport::can ? Layout::can_gpio : GetParam() == Transport::canfd ? Layout::canfd : Layout::hid);
  EXPECT_TRUE(recovered(run(b, 1, 3001)));  // 3 s of walking at 1 kHz, every reading in
  EXPECT_EQ(b.last_status(), osteon::StepStatus::ok);
  // The joints, not just the channels: the shin's knee DOF follows the knee script.
  const auto& m = b.model();
  const auto knee = b.channel("knee_l");
  const auto& j = m.joints[static_cast<std::size_t>(m.joint_of_bone[*m.bone_index("shin_l")])];
  EXPECT_NEAR(b.state().dof[j.first_dof], b.script(knee, 3000 * kMs), b.resolution(knee));
  expect_pose_finite_and_rigid(b);
  if (GetParam() == Transport::hid) {
    EXPECT_EQ(u(b.hid_stats(), "accepted"), 3000u);
  } else {
    const auto c = b.can_stats();
    EXPECT_EQ(u(c, "unknown_id"), 0u);
    EXPECT_EQ(u(c, "corrupted") + u(c, "repeated") + u(c, "skipped"), 0u);
    EXPECT_EQ(u(c, "decoded"), GetParam() == Transport::canfd ? 3000u : 3000u * 8u);
  }
  if (b.has("gpio")) {
    const auto q = b.quad_stats();
    EXPECT_EQ(u(q, "illegal"), 0u);
    EXPECT_GT(u(q, "counted"), 100u);  // the elbow really moved
    EXPECT_EQ(b.state().channels[b.channel("elbow_l")].angle == 0.0, false);
  }
}

INSTANTIATE_TEST_SUITE_P(Can, MannequinEndToEnd, ::testing::Values(Transport::can, Transport::canfd, Transport::hid),
                         [](const auto& p) {
                           return p.param == Transport::can ? std::string("ClassicCanAndGpio")
                                                            : (p.param == Transport::canfd ? std::string("CanFd") : std::string("Hid"));
                         });

TEST(MannequinFaultsCan, DroppedFramesAreCountedAndGoStaleOnlyPastTheTimeout) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 400);
  b.bus().link().drop_next(8 * 5);  // 5 cycles lost: each message's rolling counter sees the gap
  run(b, 400, 450);
  EXPECT_EQ(u(b.can_stats(), "skipped"), 8u * 5u);
  // 10 lost: a step of 11 is outside the forward window (1..7, integrity.hpp), so the first
  // two frames after the gap count as reordered, and the third in sequence resyncs the stream.
  b.bus().link().drop_next(8 * 10);
  run(b, 450, 500);
  EXPECT_EQ(u(b.can_stats(), "skipped"), 8u * 5u);
  EXPECT_EQ(u(b.can_stats(), "reordered"), 8u * 2u);
  EXPECT_EQ(u(b.can_stats(), "resyncs"), 8u);
  b.bus().link().drop_next(8 * 30);  // 30 ms lost: under the 50 ms timeout. (31 = 15 mod 16:
  run(b, 500, 530);                // reordered, then 0 a repeat, then 1 forward.)
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  run(b, 530, 600);
  EXPECT_EQ(u(b.can_stats(), "reordered"), 8u * 2u + 8u);
  EXPECT_EQ(u(b.can_stats(), "repeated"), 8u);
  EXPECT_EQ(u(b.can_stats(), "skipped"), 8u * 5u);
  b.bus().link().drop_next(8 * 80);  // 80 ms lost: stale, policies apply
  run(b, 600, 660);
  EXPECT_EQ(b.state().counters.stale_channels, b.model().channel_count);
  EXPECT_NE(b.state().bones[*b.model().bone_index("shin_l")].flags & osteon::kBoneStale, 0);
  expect_pose_finite_and_rigid(b);
  // The rest of the outage: the frames are lost as the mannequin sends them, so the cycles of
  // 660..680 must run for the 80 ms to end at 680 (skipping them left 20 ms of drops for after
  // 680, unnoticed while only fresh channels were compared).
  run(b, 660, 680);
  EXPECT_TRUE(recovered(run(b, 680, 800)));
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
}

TEST(MannequinFaultsCan, CorruptedDuplicatedAndFrozenFramesAreRejected) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 200);
  b.bus().link().corrupt_next(5, 13);
  run(b, 200, 210);
  EXPECT_EQ(u(b.can_stats(), "corrupted"), 5u);
  b.bus().link().duplicate_next(4);
  run(b, 210, 220);
  EXPECT_EQ(u(b.can_stats(), "repeated"), 4u);
  b.bus().link().freeze(true);  // a stuck bus gateway repeating its last frame
  run(b, 220, 240);
  b.bus().link().freeze(false);
  EXPECT_GE(u(b.can_stats(), "repeated"), 4u + 8u * 19u);
  EXPECT_TRUE(recovered(run(b, 240, 400)));  // nothing wrong was ever used
  expect_pose_finite_and_rigid(b);
}

TEST(MannequinFaultsCan, DelayedFramesArriveLateWithoutFaults) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 100);
  b.bus().link().delay(20 * kMs);
  run(b, 100, 130);  // the first frames are held back
  // Compared against the script at each value's own timestamp, the values stay exact.
  EXPECT_TRUE(recovered(run(b, 130, 400, 20 * kMs)));
  EXPECT_GT(b.bus().link().fault_counters().delayed, 0u);
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
}

TEST(MannequinFaultsCan, BusOffHoldsTheJointsAndTheyComeBack) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 300);
  b.bus().bus_off();
  run(b, 300, 500);
  EXPECT_EQ(b.bus().state(), osteon::LinkState::bus_off);
  EXPECT_EQ(b.state().counters.stale_channels, b.model().channel_count);
  EXPECT_EQ(b.last_status(), osteon::StepStatus::degraded);
  expect_pose_finite_and_rigid(b);
  b.bus().restart();
  EXPECT_TRUE(recovered(run(b, 500, 700)));
  EXPECT_EQ(b.last_status(), osteon::StepStatus::ok);
}

TEST(MannequinFaultsCan, EncoderStatusBitsFlagTheJointAndHoldIt) {
  SimulatedPipeline b(Layout::canfd);
  run(b, 1, 300);
  const std::string hip = "hips_rotation";
  const auto& j = b.model().joints[static_cast<std::size_t>(b.model().joint_of_bone[*b.model().bone_index("hips")])];
  const double held = b.state().dof[j.first_dof + 2];
  b.sim().set_status(hip, osteon::kJointMagnetRange);  // magnet out of range: value not trusted
  run(b, 300, 400);
  EXPECT_NE(b.state().bones[*b.model().bone_index("hips")].flags & osteon::kBoneFaulted, 0);
  EXPECT_DOUBLE_EQ(b.state().dof[j.first_dof + 2], held);  // hips hold (its policy)
  b.sim().set_status(hip, 0);
  run(b, 400, 500);
  EXPECT_EQ(b.state().bones[*b.model().bone_index("hips")].flags, 0);
}

TEST(MannequinFaultsCan, AnOutOfRangeCountIsClampedToTheJointLimitAndFlagged) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 100);
  const std::string knee = "knee_r";
  b.sim().force_count(knee, 2048 + 4096 * 170 / 360);  // 170 deg: the knee's limit is 150
  run(b, 100, 120);
  EXPECT_NE(b.state().bones[*b.model().bone_index("shin_r")].flags & osteon::kBoneClamped, 0);
  const auto& j = b.model().joints[static_cast<std::size_t>(b.model().joint_of_bone[*b.model().bone_index("shin_r")])];
  EXPECT_NEAR(b.state().dof[j.first_dof] * 180 / std::numbers::pi, 150.0, 1e-9);
  b.sim().force_count(knee, -1);
  run(b, 120, 140);
  EXPECT_EQ(b.state().bones[*b.model().bone_index("shin_r")].flags & osteon::kBoneClamped, 0);
}

TEST(MannequinFaultsHid, UnplugAndReplugAreSurvivedAndTheJointsComeBack) {
  SimulatedPipeline b(Layout::hid);
  run(b, 1, 300);
  b.hid().unplug();
  run(b, 300, 450);
  EXPECT_EQ(b.hid().state(), osteon::LinkState::down);
  EXPECT_EQ(b.state().counters.stale_channels, b.model().channel_count);
  expect_pose_finite_and_rigid(b);
  b.hid().replug();
  EXPECT_TRUE(recovered(run(b, 450, 700)));
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  EXPECT_GE(b.hid().counters().reconnects, 1u);
  EXPECT_GT(b.hid().link().fault_counters().lost_while_down, 100u);
}

TEST(MannequinFaultsHid, CorruptedReportsAreRejected) {
  SimulatedPipeline b(Layout::hid);
  run(b, 1, 100);
  b.hid().link().corrupt_next(3, 100);
  const RunResult r = run(b, 100, 200);
  EXPECT_TRUE(exact(r));  // nothing wrong was used
  EXPECT_EQ(r.readings, r.full - 3u * 30u);  // the 3 reports' joints, and only them, rejected
  EXPECT_EQ(u(b.hid_stats(), "corrupted"), 3u);
}

TEST(MannequinFaultsGpio, QuadratureGlitchesAreCountedAsIllegalTransitions) {
  SimulatedPipeline b(Layout::can_gpio);
  run(b, 1, 300);
  // A glitch that changes A and B in the same instant: a two-step jump the decoder cannot
  // attribute to a direction.
  const std::int64_t t = 300 * kMs + 10;
  b.lines().set_level(0, !b.lines().level(0), t);
  b.lines().set_level(1, !b.lines().level(1), t);
  run(b, 300, 301);
  EXPECT_EQ(u(b.quad_stats(), "illegal"), 1u);
  // And back, so that the mannequin's own edges stay in step with the lines.
  b.lines().set_level(0, !b.lines().level(0), t + 1000);
  b.lines().set_level(1, !b.lines().level(1), t + 1000);
  run(b, 301, 302);
  EXPECT_EQ(u(b.quad_stats(), "illegal"), 2u);
  expect_pose_finite_and_rigid(b);
}

}  // namespace

namespace {

// ---- The HIL scenarios (tests/hil, in a QEMU VM against the real kernel), in process ----

// CAN: unrelated traffic on the same bus (a classic id, an extended id whose low 11 bits are a
// mannequin id, a CAN FD frame) in every cycle, as cangen makes in the VM.
class HilScenarioCan : public ::testing::TestWithParam<Transport> {};
TEST_P(HilScenarioCan, UnrelatedTrafficNeitherLosesNorMisdecodesTheMannequinsFrames) {
  SimulatedPipeline b(GetParam() == Transport::canfd ? Layout::canfd : Layout::can);
  RunResult all;
  std::uint64_t flood = 0;
  for (int ms = 1; ms < 1001; ++ms) {
    osteon::CanFrame f;
    f.id = 0x321;
    f.len = 8;
    f.t_ns = ms * kMs;
    flood += b.bus().push(f);
    f.id = 0x10000100u | 0x80000000u;  // CAN_EFF_FLAG
    flood += b.bus().push(f);
    f.id = 0x555;
    f.len = 64;
    f.flags = osteon::kCanFd;
    flood += b.bus().push(f);
    const RunResult r = run(b, ms, ms + 1);
    all.worst = std::max(all.worst, r.worst);
    all.cycles += r.cycles;
    all.readings += r.readings;
    all.expected += r.expected;
    all.full += r.full;
  }
  EXPECT_EQ(flood, 3000u);
  EXPECT_TRUE(recovered(all));  // exact, and not one of the mannequin's readings lost
  const auto c = b.can_stats();
  EXPECT_EQ(u(c, "decoded"), GetParam() == Transport::canfd ? 1000u : 8000u);
  EXPECT_EQ(u(c, "unknown_id") + u(c, "short_frames"), flood);
  EXPECT_EQ(u(c, "corrupted") + u(c, "repeated") + u(c, "skipped"), 0u);
  EXPECT_EQ(b.last_status(), osteon::StepStatus::ok);
}
INSTANTIATE_TEST_SUITE_P(ClassicAndFd, HilScenarioCan, ::testing::Values(Transport::can, Transport::canfd));

// CAN: the interface goes down and up mid-run: reported, stale joints held (hold) or returned to
// neutral (neutral) per policy, and back.
TEST(HilScenarioCanLink, InterfaceDownHoldsTheStaleJointsPerPolicyAndRecovers) {
  SimulatedPipeline b(Layout::can);
  run(b, 1, 300);
  const auto before = b.state().dof;
  b.bus().interface_down();
  run(b, 300, 1000);  // longer than the neutral return time (500 ms)
  EXPECT_EQ(b.bus().state(), osteon::LinkState::down);
  EXPECT_EQ(b.state().counters.stale_channels, b.model().channel_count);
  int held = 0, neutral = 0;
  for (std::size_t j = 0; j < b.model().joint_count; ++j) {
    const auto& jd = b.model().joints[j];
    for (std::size_t d = 0; d < jd.dofs; ++d) {
      const std::size_t k = jd.first_dof + d;
      if (jd.stale == osteon::StalePolicy::hold) {
        EXPECT_NEAR(b.state().dof[k], before[k], 1e-12) << "joint " << j;
        ++held;
      } else {
        EXPECT_NEAR(b.state().dof[k], std::clamp(jd.neutral[d], jd.lower[d], jd.upper[d]), 1e-9) << "joint " << j;
        ++neutral;
      }
    }
  }
  EXPECT_GT(held, 0);
  EXPECT_GT(neutral, 0);
  expect_pose_finite_and_rigid(b);
  b.bus().interface_up();
  EXPECT_TRUE(recovered(run(b, 1000, 1300)));
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  EXPECT_EQ(b.last_status(), osteon::StepStatus::ok);
  EXPECT_GE(b.bus().counters().reconnects, 1u);
}

// Mixed: CAN FD, HID and a GPIO quadrature encoder at once, each with its own channels.
TEST(HilScenarioMixed, CanFdHidAndGpioAtOnceComeBackWithinTheEncoderResolution) {
  SimulatedPipeline b(Layout::mixed_gpio);
  EXPECT_TRUE(recovered(run(b, 1, 2001)));
  EXPECT_EQ(b.last_status(), osteon::StepStatus::ok);
  EXPECT_EQ(u(b.can_stats(), "decoded"), 2000u);
  EXPECT_EQ(u(b.hid_stats(), "accepted"), 2000u);
  const auto q = b.quad_stats();
  EXPECT_GT(u(q, "counted"), 0u);
  EXPECT_EQ(u(q, "illegal") + u(q, "missed_edges"), 0u);
  // Each channel from its own transport only: the mapping the simulation built from the config.
  for (std::size_t c = 0; c < b.model().channel_count; ++c)
    EXPECT_EQ(b.sim().transports_of(b.model().channel_names[c]).size(), 1u) << b.model().channel_names[c];
  EXPECT_EQ(b.sim().transports_of("hip_abduction_l"), std::vector<std::size_t>{0});
  EXPECT_EQ(b.sim().transports_of("hip_rotation_l"), std::vector<std::size_t>{1});
  EXPECT_EQ(b.sim().transports_of("elbow_l"), std::vector<std::size_t>{2});
  expect_pose_finite_and_rigid(b);
}

// GPIO: a motion that crosses the index several times (held poses, as in the VM): the x4 count
// and every index pulse come back; a one-line spike is two legal edges that cancel.
TEST(HilScenarioGpio, CountsIndexCaptureAndSpikesMatchTheMannequin) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  osteon::JointScript s;
  s.keys = {{0.0, 0.0}, {0.1, 0.0}, {0.2, 3 * kDeg}, {0.4, 3 * kDeg}, {0.5, 0.0}, {0.7, 0.0}, {0.8, -2 * kDeg},
            {1.0, -2 * kDeg}, {1.1, 1 * kDeg}, {1.3, 1 * kDeg}};
  osteon::SimulatedMannequinOptions o;
  o.scripts.resize(30);  // every other joint still
  o.scripts.back() = s;  // elbow_l, the last channel: the GPIO encoder (2000 counts per turn)
  SimulatedPipeline b(Layout::can_gpio, o);
  ASSERT_EQ(b.model().channel_names.back(), "elbow_l");
  for (int ms = 1; ms <= 1300; ++ms) {
    b.cycle(ms * kMs);
    if (ms == 350 || ms == 650) b.lines().glitch(0, ms * kMs + 10, 1000);  // in the next cycle's edges
  }
  const auto q = b.quad_stats();
  EXPECT_EQ(q.at("count").get<std::int64_t>(), b.sim().quadrature_count("elbow_l"));
  EXPECT_EQ(q.at("count").get<std::int64_t>(), std::llround(1 * kDeg / (2 * std::numbers::pi) * 2000.0));
  EXPECT_EQ(u(q, "index_pulses"), 2u);  // 3 -> 0 and -2 -> 1 reach count 0 (0 -> -2 leaves it)
  EXPECT_EQ(q.at("index_count").get<std::int64_t>() % 2000, 0);
  EXPECT_TRUE(q.at("homed").get<bool>());
  EXPECT_EQ(u(q, "illegal") + u(q, "missed_edges"), 0u);
  EXPECT_EQ(b.lines().link().fault_counters().glitches, 2u);
}

// The test mannequins (tests/data/mannequins) are the built-in rig with every encoder a 12-bit
// absolute one centred at 2048 and no filter (the GPIO layouts: elbow_l a 2000-count quadrature
// encoder, moved last), the rig the tests' former in-code bench built.
TEST(MannequinConfigs, AreTheBuiltinRigWithReferenceEncoders) {
  auto builtin = osteon::parse_rig_config(osteon::builtin_rig_text(), "<builtin rig>");
  ASSERT_TRUE(builtin);
  for (Layout l : {Layout::can, Layout::can_gpio, Layout::canfd, Layout::hid, Layout::mixed_gpio}) {
    SCOPED_TRACE(osteon::test::config_file(l));
    SimulatedPipeline b(l);
    const bool gpio = b.has("gpio");
    std::vector<std::string> want;
    for (const auto& c : builtin->channels)
      if (!gpio || c.name != "elbow_l") want.push_back(c.name);
    if (gpio) want.push_back("elbow_l");
    EXPECT_EQ(b.model().channel_names, want);
    for (std::size_t c = 0; c < b.model().channel_count; ++c) {
      const auto& cal = b.model().channels[c];
      const bool quad = gpio && b.model().channel_names[c] == "elbow_l";
      EXPECT_EQ(cal.kind, quad ? osteon::ChannelKind::incremental : osteon::ChannelKind::absolute);
      EXPECT_EQ(cal.counts_per_rev, quad ? 2000.0 : 4096.0);
      if (!quad) {
        EXPECT_EQ(cal.zero_offset, 2048.0);
      }
      EXPECT_EQ(cal.gear_ratio, 1.0);
      EXPECT_EQ(cal.direction, 1.0);
      EXPECT_EQ(cal.filter.kind, osteon::FilterKind::none);
      EXPECT_EQ(cal.stale_timeout_ns, 50 * kMs);
    }
    std::ifstream in(std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/data/mannequins" / osteon::test::config_file(l));
    std::ostringstream text;
    text << in.rdbuf();
    auto rig = osteon::parse_rig_config(text.str(), osteon::test::config_file(l));
    ASSERT_TRUE(rig);
    ASSERT_EQ(rig->joints.size(), builtin->joints.size());
    for (std::size_t j = 0; j < rig->joints.size(); ++j) {
      const auto &a = rig->joints[j], &e = builtin->joints[j];
      EXPECT_EQ(a.bone, e.bone);
      EXPECT_EQ(a.type, e.type);
      EXPECT_EQ(a.sequence, e.sequence);
      EXPECT_EQ(a.axes, e.axes);
      EXPECT_EQ(a.neutral, e.neutral);
      EXPECT_EQ(a.lower, e.lower);
      EXPECT_EQ(a.upper, e.upper);
      EXPECT_EQ(a.stale, e.stale);
      EXPECT_EQ(a.return_time_ns, e.return_time_ns);
      ASSERT_EQ(a.inputs.size(), e.inputs.size());
      for (std::size_t k = 0; k < a.inputs.size(); ++k) {
        EXPECT_EQ(a.inputs[k].channel, e.inputs[k].channel);
        EXPECT_EQ(a.inputs[k].dof, e.inputs[k].dof);
        EXPECT_EQ(a.inputs[k].gain, e.inputs[k].gain);
      }
    }
  }
}

TEST(MannequinKernelEndpoints, OpenFailsCleanlyWithoutUhidOrGpioSim) {
  // The build hosts have neither; the HIL VM has both and drives them for real.
  if (std::filesystem::exists("/dev/uhid") || std::filesystem::exists("/sys/kernel/config/gpio-sim"))
    GTEST_SKIP() << "this kernel has uhid or gpio-sim: the HIL suite covers them";
  auto u = osteon::UhidDevice::open({});
  ASSERT_FALSE(u);
  EXPECT_NE(u.error().message.find("/dev/uhid"), std::string::npos);
  auto g = osteon::GpioSimChip::create("osteon-test", 3);
  ASSERT_FALSE(g);
  EXPECT_NE(g.error().message.find("gpio-sim"), std::string::npos);
}

}  // namespace
