// Mock mannequin -> transport -> decoder -> step -> pose, in process: the scripted joint angles
// come back within the encoder resolution over CAN, CAN FD, HID and GPIO quadrature, and every
// injected fault is detected, counted and survived.
#include "mannequin_bench.hpp"

#include <osteon/hil_mocks/kernel_endpoints.hpp>

namespace {
using osteon::test::MannequinBench;
using osteon::test::Transport;
constexpr std::int64_t kMs = 1'000'000;

// Runs cycles [from, to) ms; returns the worst |decoded - script| / resolution over channels
// that were fresh at that cycle. lag_ns: how late values arrive (their timestamp is the arrival).
double run(MannequinBench& b, int from, int to, std::int64_t lag_ns = 0) {
  double worst = 0.0;
  for (int ms = from; ms < to; ++ms) {
    const std::int64_t t = ms * kMs;
    b.cycle(t);
    for (std::size_t c = 0; c < b.model->channel_count; ++c) {
      const auto& cs = b.state->channels[c];
      if (!cs.seen || t - cs.last_ns > 5 * kMs) continue;  // not fresh: compared elsewhere
      worst = std::max(worst, std::abs(b.decoded(c) - b.script(c, cs.last_ns - lag_ns)) / b.resolution(c));
    }
  }
  return worst;
}

void expect_pose_finite_and_rigid(const MannequinBench& b) {
  for (std::size_t i = 0; i < b.model->bone_count; ++i) {
    const auto& p = b.state->bones[i];
    ASSERT_NEAR(glm::length(p.orientation), 1.0, 1e-12);
    const int parent = b.model->parent[i];
    if (parent >= 0) {
      ASSERT_NEAR(glm::length(p.position - b.state->bones[static_cast<std::size_t>(parent)].position),
                  glm::length(b.model->rest_local_position[i]), 1e-12);
    }
  }
}

class MannequinEndToEnd : public ::testing::TestWithParam<Transport> {};

TEST_P(MannequinEndToEnd, ScriptedMotionComesBackWithinTheEncoderResolution) {
  MannequinBench b(GetParam(), GetParam() == Transport::can);
  const double worst = run(b, 1, 3001);  // 3 s of walking at 1 kHz
  EXPECT_LE(worst, 0.5 + 1e-9) << "in encoder steps";  // rounding to the nearest count
  EXPECT_EQ(b.last_status, osteon::StepStatus::ok);
  // The joints, not just the channels: the shin's knee DOF follows the knee script.
  const auto knee = *b.model->channel_index("knee_l");
  const auto& j = b.model->joints[static_cast<std::size_t>(b.model->joint_of_bone[*b.model->bone_index("shin_l")])];
  EXPECT_NEAR(b.state->dof[j.first_dof], b.script(knee, 3000 * kMs), b.resolution(knee));
  expect_pose_finite_and_rigid(b);
  if (GetParam() == Transport::hid) {
    EXPECT_EQ(b.hid_decoder->counters().integrity.accepted, 3000u);
  } else {
    const auto& c = b.can->counters();
    EXPECT_EQ(c.unknown_id, 0u);
    EXPECT_EQ(c.integrity.corrupted + c.integrity.repeated + c.integrity.skipped, 0u);
    EXPECT_EQ(c.decoded, GetParam() == Transport::canfd ? 3000u : 3000u * 8u);
  }
  if (b.gpio_elbow) {
    EXPECT_EQ(b.quad->counters().illegal, 0u);
    EXPECT_GT(b.quad->counters().counted, 100u);  // the elbow really moved
    EXPECT_EQ(b.state->channels[b.elbow].angle == 0.0, false);
  }
}

INSTANTIATE_TEST_SUITE_P(Can, MannequinEndToEnd, ::testing::Values(Transport::can, Transport::canfd, Transport::hid),
                         [](const auto& p) {
                           return p.param == Transport::can ? std::string("ClassicCanAndGpio")
                                                            : (p.param == Transport::canfd ? std::string("CanFd") : std::string("Hid"));
                         });

TEST(MannequinFaultsCan, DroppedFramesAreCountedAndGoStaleOnlyPastTheTimeout) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 400);
  b.bus.link().drop_next(8 * 10);  // 10 cycles lost: each message's rolling counter sees the gap
  run(b, 400, 500);
  EXPECT_EQ(b.can->counters().integrity.skipped, 8u * 10u);
  b.bus.link().drop_next(8 * 30);  // 30 ms lost: under the 50 ms timeout. (A 4-bit counter
  run(b, 500, 530);                // counts such a gap modulo 16.)
  EXPECT_EQ(b.state->counters.stale_channels, 0u);
  run(b, 530, 600);
  EXPECT_EQ(b.can->counters().integrity.skipped, 8u * 10u + 8u * (30u % 16u));
  b.bus.link().drop_next(8 * 80);  // 80 ms lost: stale, policies apply
  run(b, 600, 660);
  EXPECT_EQ(b.state->counters.stale_channels, b.model->channel_count);
  EXPECT_NE(b.state->bones[*b.model->bone_index("shin_l")].flags & osteon::kBoneStale, 0);
  expect_pose_finite_and_rigid(b);
  EXPECT_LE(run(b, 680, 800), 0.5 + 1e-9);  // recovered
  EXPECT_EQ(b.state->counters.stale_channels, 0u);
}

TEST(MannequinFaultsCan, CorruptedDuplicatedAndFrozenFramesAreRejected) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 200);
  b.bus.link().corrupt_next(5, 13);
  run(b, 200, 210);
  EXPECT_EQ(b.can->counters().integrity.corrupted, 5u);
  b.bus.link().duplicate_next(4);
  run(b, 210, 220);
  EXPECT_EQ(b.can->counters().integrity.repeated, 4u);
  b.bus.link().freeze(true);  // a stuck bus gateway repeating its last frame
  run(b, 220, 240);
  b.bus.link().freeze(false);
  EXPECT_GE(b.can->counters().integrity.repeated, 4u + 8u * 19u);
  EXPECT_LE(run(b, 240, 400), 0.5 + 1e-9);  // nothing wrong was ever used
  expect_pose_finite_and_rigid(b);
}

TEST(MannequinFaultsCan, DelayedFramesArriveLateWithoutFaults) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 100);
  b.bus.link().delay(20 * kMs);
  run(b, 100, 130);  // the first frames are held back
  // Compared against the script at each value's own timestamp, the values stay exact.
  EXPECT_LE(run(b, 130, 400, 20 * kMs), 0.5 + 1e-9);
  EXPECT_GT(b.bus.link().fault_counters().delayed, 0u);
  EXPECT_EQ(b.state->counters.stale_channels, 0u);
}

TEST(MannequinFaultsCan, BusOffHoldsTheJointsAndTheyComeBack) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 300);
  b.bus.bus_off();
  run(b, 300, 500);
  EXPECT_EQ(b.bus.state(), osteon::LinkState::bus_off);
  EXPECT_EQ(b.state->counters.stale_channels, b.model->channel_count);
  EXPECT_EQ(b.last_status, osteon::StepStatus::degraded);
  expect_pose_finite_and_rigid(b);
  b.bus.restart();
  EXPECT_LE(run(b, 500, 700), 0.5 + 1e-9);
  EXPECT_EQ(b.last_status, osteon::StepStatus::ok);
}

TEST(MannequinFaultsCan, EncoderStatusBitsFlagTheJointAndHoldIt) {
  MannequinBench b(Transport::canfd, false);
  run(b, 1, 300);
  const auto hip = *b.model->channel_index("hips_rotation");
  const auto& j = b.model->joints[static_cast<std::size_t>(b.model->joint_of_bone[*b.model->bone_index("hips")])];
  const double held = b.state->dof[j.first_dof + 2];
  b.mannequin->set_status(hip, osteon::kJointMagnetRange);  // magnet out of range: value not trusted
  run(b, 300, 400);
  EXPECT_NE(b.state->bones[*b.model->bone_index("hips")].flags & osteon::kBoneFaulted, 0);
  EXPECT_DOUBLE_EQ(b.state->dof[j.first_dof + 2], held);  // hips hold (its policy)
  b.mannequin->set_status(hip, 0);
  run(b, 400, 500);
  EXPECT_EQ(b.state->bones[*b.model->bone_index("hips")].flags, 0);
}

TEST(MannequinFaultsCan, AnOutOfRangeCountIsClampedToTheJointLimitAndFlagged) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 100);
  const auto knee = *b.model->channel_index("knee_r");
  b.mannequin->force_count(knee, 2048 + 4096 * 170 / 360);  // 170 deg: the knee's limit is 150
  run(b, 100, 120);
  EXPECT_NE(b.state->bones[*b.model->bone_index("shin_r")].flags & osteon::kBoneClamped, 0);
  const auto& j = b.model->joints[static_cast<std::size_t>(b.model->joint_of_bone[*b.model->bone_index("shin_r")])];
  EXPECT_NEAR(b.state->dof[j.first_dof] * 180 / std::numbers::pi, 150.0, 1e-9);
  b.mannequin->force_count(knee, -1);
  run(b, 120, 140);
  EXPECT_EQ(b.state->bones[*b.model->bone_index("shin_r")].flags & osteon::kBoneClamped, 0);
}

TEST(MannequinFaultsHid, UnplugAndReplugAreSurvivedAndTheJointsComeBack) {
  MannequinBench b(Transport::hid, false);
  run(b, 1, 300);
  b.hid.unplug();
  run(b, 300, 450);
  EXPECT_EQ(b.hid.state(), osteon::LinkState::down);
  EXPECT_EQ(b.state->counters.stale_channels, b.model->channel_count);
  expect_pose_finite_and_rigid(b);
  b.hid.replug();
  EXPECT_LE(run(b, 450, 700), 0.5 + 1e-9);
  EXPECT_EQ(b.state->counters.stale_channels, 0u);
  EXPECT_GE(b.hid.counters().reconnects, 1u);
  EXPECT_GT(b.hid.link().fault_counters().lost_while_down, 100u);
}

TEST(MannequinFaultsHid, CorruptedReportsAreRejected) {
  MannequinBench b(Transport::hid, false);
  run(b, 1, 100);
  b.hid.link().corrupt_next(3, 100);
  EXPECT_LE(run(b, 100, 200), 0.5 + 1e-9);
  EXPECT_EQ(b.hid_decoder->counters().integrity.corrupted, 3u);
}

TEST(MannequinFaultsGpio, QuadratureGlitchesAreCountedAsIllegalTransitions) {
  MannequinBench b(Transport::can, true);
  run(b, 1, 300);
  // A glitch that changes A and B in the same instant: a two-step jump the decoder cannot
  // attribute to a direction.
  const std::int64_t t = 300 * kMs + 10;
  b.lines.set_level(0, !b.lines.level(0), t);
  b.lines.set_level(1, !b.lines.level(1), t);
  run(b, 300, 301);
  EXPECT_EQ(b.quad->counters().illegal, 1u);
  // And back, so that the mannequin's own edges stay in step with the lines.
  b.lines.set_level(0, !b.lines.level(0), t + 1000);
  b.lines.set_level(1, !b.lines.level(1), t + 1000);
  run(b, 301, 302);
  EXPECT_EQ(b.quad->counters().illegal, 2u);
  expect_pose_finite_and_rigid(b);
}

}  // namespace

namespace {

// ---- The HIL scenarios (tests/hil, in a QEMU VM against the real kernel), in process ----

// CAN: unrelated traffic on the same bus (a classic id, an extended id whose low 11 bits are a
// mannequin id, a CAN FD frame) in every cycle, as cangen makes in the VM.
class HilScenarioCan : public ::testing::TestWithParam<Transport> {};
TEST_P(HilScenarioCan, UnrelatedTrafficNeitherLosesNorMisdecodesTheMannequinsFrames) {
  MannequinBench b(GetParam(), false);
  double worst = 0.0;
  std::uint64_t flood = 0;
  for (int ms = 1; ms < 1001; ++ms) {
    osteon::CanFrame f;
    f.id = 0x321;
    f.len = 8;
    f.t_ns = ms * kMs;
    flood += b.bus.push(f);
    f.id = 0x10000100u | 0x80000000u;  // CAN_EFF_FLAG
    flood += b.bus.push(f);
    f.id = 0x555;
    f.len = 64;
    f.flags = osteon::kCanFd;
    flood += b.bus.push(f);
    worst = std::max(worst, run(b, ms, ms + 1));
  }
  EXPECT_EQ(flood, 3000u);
  EXPECT_LE(worst, 0.5 + 1e-9) << "in encoder steps";
  const auto& c = b.can->counters();
  EXPECT_EQ(c.decoded, GetParam() == Transport::canfd ? 1000u : 8000u);
  EXPECT_EQ(c.unknown_id + c.short_frames, flood);
  EXPECT_EQ(c.integrity.corrupted + c.integrity.repeated + c.integrity.skipped, 0u);
  EXPECT_EQ(b.last_status, osteon::StepStatus::ok);
}
INSTANTIATE_TEST_SUITE_P(ClassicAndFd, HilScenarioCan, ::testing::Values(Transport::can, Transport::canfd));

// CAN: the interface goes down and up mid-run: reported, stale joints held (hold) or returned to
// neutral (neutral) per policy, and back.
TEST(HilScenarioCanLink, InterfaceDownHoldsTheStaleJointsPerPolicyAndRecovers) {
  MannequinBench b(Transport::can, false);
  run(b, 1, 300);
  const auto before = b.state->dof;
  b.bus.interface_down();
  run(b, 300, 1000);  // longer than the neutral return time (500 ms)
  EXPECT_EQ(b.bus.state(), osteon::LinkState::down);
  EXPECT_EQ(b.state->counters.stale_channels, b.model->channel_count);
  int held = 0, neutral = 0;
  for (std::size_t j = 0; j < b.model->joint_count; ++j) {
    const auto& jd = b.model->joints[j];
    for (std::size_t d = 0; d < jd.dofs; ++d) {
      const std::size_t k = jd.first_dof + d;
      if (jd.stale == osteon::StalePolicy::hold) {
        EXPECT_NEAR(b.state->dof[k], before[k], 1e-12) << "joint " << j;
        ++held;
      } else {
        EXPECT_NEAR(b.state->dof[k], std::clamp(jd.neutral[d], jd.lower[d], jd.upper[d]), 1e-9) << "joint " << j;
        ++neutral;
      }
    }
  }
  EXPECT_GT(held, 0);
  EXPECT_GT(neutral, 0);
  expect_pose_finite_and_rigid(b);
  b.bus.interface_up();
  EXPECT_LE(run(b, 1000, 1300), 0.5 + 1e-9);
  EXPECT_EQ(b.state->counters.stale_channels, 0u);
  EXPECT_EQ(b.last_status, osteon::StepStatus::ok);
  EXPECT_GE(b.bus.counters().reconnects, 1u);
}

// Mixed: CAN FD, HID and a GPIO quadrature encoder at once, each with its own channels.
TEST(HilScenarioMixed, CanFdHidAndGpioAtOnceComeBackWithinTheEncoderResolution) {
  MannequinBench b(Transport::mixed, true);
  EXPECT_LE(run(b, 1, 2001), 0.5 + 1e-9) << "in encoder steps";
  EXPECT_EQ(b.last_status, osteon::StepStatus::ok);
  EXPECT_EQ(b.can->counters().decoded, 2000u);
  EXPECT_EQ(b.hid_decoder->counters().integrity.accepted, 2000u);
  EXPECT_GT(b.quad->counters().counted, 0u);
  EXPECT_EQ(b.quad->counters().illegal + b.quad->counters().missed_edges, 0u);
  expect_pose_finite_and_rigid(b);
}

// GPIO: a motion that crosses the index several times (held poses, as in the VM): the x4 count
// and every index pulse come back; a one-line spike is two legal edges that cancel.
TEST(HilScenarioGpio, CountsIndexCaptureAndSpikesMatchTheMannequin) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  osteon::JointScript s;
  s.keys = {{0.0, 0.0}, {0.1, 0.0}, {0.2, 3 * kDeg}, {0.4, 3 * kDeg}, {0.5, 0.0}, {0.7, 0.0}, {0.8, -2 * kDeg},
            {1.0, -2 * kDeg}, {1.1, 1 * kDeg}, {1.3, 1 * kDeg}};
  osteon::MockMannequin m(osteon::Motion({s}), {{2000.0, 0.0, 1.0}});
  m.add_quadrature(0, 0, 2000.0);
  osteon::MockGpioLines lines(3, 1 << 16);
  m.emit_gpio(0, lines);
  std::array<osteon::GpioEdge, 4096> edges{};
  (void)lines.receive(edges);
  osteon::QuadratureDecoder q(osteon::QuadratureConfig{}, lines.level(0), lines.level(1));
  std::uint64_t pulses = 0;
  for (int ms = 1; ms <= 1300; ++ms) {
    m.emit_gpio(ms * kMs, lines);
    if (ms == 350 || ms == 650) lines.glitch(0, ms * kMs + 10, 1000);
    const std::size_t k = lines.receive(edges);
    for (std::size_t i = 0; i < k; ++i) pulses += edges[i].line == 2 && edges[i].rising;
    q.on_edges(std::span<const osteon::GpioEdge>(edges.data(), k));
  }
  EXPECT_EQ(q.count(), m.quadrature_count(0));
  EXPECT_EQ(q.count(), std::llround(1 * kDeg / (2 * std::numbers::pi) * 2000.0));
  EXPECT_EQ(pulses, 2u);  // 3 -> 0 and -2 -> 1 reach count 0 (0 -> -2 leaves it)
  EXPECT_EQ(q.counters().index_pulses, pulses);
  EXPECT_EQ(q.index_count() % 2000, 0);
  EXPECT_TRUE(q.homed());
  EXPECT_EQ(q.counters().illegal + q.counters().missed_edges, 0u);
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
