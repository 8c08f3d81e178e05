// The OpenIGTLink output, read by a client built on libOpenIGTLink alone (igtl::ClientSocket,
// igtl::MessageHeader, igtl::TrackingDataMessage): names, millimetres, transforms, the LPS/RAS
// conversion, several clients and one leaving. Native builds only (label host).
#include <osteon/outputs/openigtlink.hpp>

#include "../rt_core/test_model.hpp"
#include "test_frames.hpp"
#include "igtl_reader.hpp"

#include <gtest/gtest.h>

#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlTrackingDataMessage.h>

#include <cmath>
#include <cstring>
#include <map>

namespace {
using namespace osteon::test::igtl_client;

// The rotation matrix of a unit quaternion (w, x, y, z), row-major.
std::array<std::array<double, 3>, 3> matrix(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

osteon::PoseFrame known_pose(std::size_t bones, std::uint64_t seq) {
  osteon::PoseFrame f;
  f.seq = seq;
  f.t_ns = static_cast<std::int64_t>(seq) * 1'000'000;
  f.wall_ns_first = 1'700'000'000'000'000'000;
  f.bone_count = static_cast<std::uint32_t>(bones);
  const double h = std::sqrt(0.5);
  for (std::size_t b = 0; b < bones; ++b) {
    f.bones[b].position = {0.1 + 0.01 * static_cast<double>(b), -0.25, 1.5 + 0.001 * static_cast<double>(seq)};
    // alternately 90 degrees about z, and 90 degrees about x then identity
    if (b % 3 == 0) f.bones[b].rotation = {h, 0, 0, h};
    if (b % 3 == 1) f.bones[b].rotation = {h, h, 0, 0};
    if (b % 3 == 2) f.bones[b].rotation = {1, 0, 0, 0};
  }
  return f;
}

void expect_element(const Element& e, const osteon::PoseFrameBone& b, bool ras) {
  auto r = matrix(b.rotation);
  std::array<double, 3> p = {b.position[0] * 1000, b.position[1] * 1000, b.position[2] * 1000};
  if (ras) {  // D R D, D p with D = diag(-1, -1, 1)
    const double d[3] = {-1, -1, 1};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] *= d[i] * d[j];
    p[0] = -p[0];
    p[1] = -p[1];
  }
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) EXPECT_NEAR(e.m[i][j], r[i][j], 1e-6) << e.name << " r" << i << j;
    EXPECT_NEAR(e.m[i][3], p[i], 1e-4 * std::max(1.0, std::abs(p[i]))) << e.name << " p" << i;  // float32
  }
  EXPECT_EQ(e.m[3][0], 0.0f);
  EXPECT_EQ(e.m[3][3], 1.0f);
}

std::unique_ptr<osteon::Output> server(osteon::OpenIGTLinkOptions o, std::vector<std::string> names) {
  o.port = 0;  // ephemeral
  auto out = osteon::make_openigtlink_output(std::move(o), std::move(names));
  EXPECT_TRUE(out) << out.error().message;
  EXPECT_TRUE((*out)->start());
  EXPECT_NE((*out)->local_port(), 0);
  return std::move(*out);
}

TEST(OpenIGTLink, StreamsTdataWithBoneNamesInMillimetres) {
  auto m = osteon::test::builtin_model();
  auto out = server({.rate_hz = 0.0}, m->bone_names);
  IgtlReader rx(out->local_port());
  ASSERT_TRUE(rx.connected());
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 1; }));
  const std::size_t n = m->bone_count;
  for (std::uint64_t s = 0; s < 5; ++s) out->publish(known_pose(n, s));
  for (std::uint64_t s = 0; s < 5; ++s) {
    Tdata t;
    ASSERT_TRUE(rx.next(t)) << s;
    EXPECT_EQ(t.device, "osteon");
    ASSERT_EQ(t.elements.size(), n);
    const auto ref = known_pose(n, s);
    for (std::size_t b = 0; b < n; ++b) {
      EXPECT_EQ(t.elements[b].name, m->bone_names[b]);
      expect_element(t.elements[b], ref.bones[b], false);
    }
  }
  out->stop();
  EXPECT_EQ(out->counters().sent, 5u);
}

TEST(OpenIGTLink, TheBuiltInModelAtRest) {
  auto m = osteon::test::builtin_model();
  auto st = std::make_unique<osteon::PoseState>(*m);
  auto out = server({}, m->bone_names);
  IgtlReader rx(out->local_port());
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 1; }));
  auto f = std::make_unique<osteon::PoseFrame>();
  osteon::fill_pose_frame(*m, *st, 0, 0, 0, 0, *f);
  out->publish(*f);
  Tdata t;
  ASSERT_TRUE(rx.next(t));
  for (std::size_t b = 0; b < m->bone_count; ++b) {
    expect_element(t.elements[b], f->bones[b], false);
    // the thigh of the built-in model: centre 93 cm up, X to the left (-X), Y down
    if (m->bone_names[b] == "thigh_l") {
      EXPECT_NEAR(t.elements[b].m[1][3], 1000 * m->rest_world_position[b].y, 1e-3);
      EXPECT_NEAR(t.elements[b].m[0][0], -1.0, 1e-6);
      EXPECT_NEAR(t.elements[b].m[1][1], -1.0, 1e-6);
    }
  }
  out->stop();
}

TEST(OpenIGTLink, LpsToRasConversion) {
  auto out = server({.rate_hz = 0.0, .conversion = osteon::FrameConversion::lps_to_ras}, osteon::test::bone_names_n(4));
  IgtlReader rx(out->local_port());
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 1; }));
  const auto f = known_pose(4, 3);
  out->publish(f);
  Tdata t;
  ASSERT_TRUE(rx.next(t));
  ASSERT_EQ(t.elements.size(), 4u);
  for (std::size_t b = 0; b < 4; ++b) expect_element(t.elements[b], f.bones[b], true);
  EXPECT_NEAR(t.elements[0].m[0][3], -100.0, 1e-3);  // bone 0: x = 0.1 m -> -100 mm
  out->stop();
}

TEST(OpenIGTLink, RateDecimatesAKilohertzLoop) {
  auto out = server({.rate_hz = 60.0}, osteon::test::bone_names_n(2));
  IgtlReader rx(out->local_port());
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 1; }));
  for (std::uint64_t s = 0; s < 1000; ++s) out->publish(known_pose(2, s));
  for (int i = 0; i < 60; ++i) {
    Tdata t;
    ASSERT_TRUE(rx.next(t)) << i;
  }
  out->stop();
  const auto c = out->counters();
  EXPECT_EQ(c.published, 60u);
  EXPECT_EQ(c.decimated, 940u);
  EXPECT_EQ(c.sent, 60u);
}

TEST(OpenIGTLink, AClientLeavingDoesNotDisturbTheOthers) {
  auto out = server({.rate_hz = 0.0}, osteon::test::bone_names_n(3));
  IgtlReader a(out->local_port()), b(out->local_port()), c(out->local_port());
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 3; }));
  out->publish(known_pose(3, 0));
  Tdata t;
  ASSERT_TRUE(a.next(t));
  ASSERT_TRUE(b.next(t));
  ASSERT_TRUE(c.next(t));
  b.close();
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 2; }));
  for (std::uint64_t s = 1; s <= 10; ++s) out->publish(known_pose(3, s));
  for (std::uint64_t s = 1; s <= 10; ++s) {
    ASSERT_TRUE(a.next(t));
    expect_element(t.elements[1], known_pose(3, s).bones[1], false);
    ASSERT_TRUE(c.next(t));
    expect_element(t.elements[2], known_pose(3, s).bones[2], false);
  }
  IgtlReader d(out->local_port());  // a newcomer joins the stream
  ASSERT_TRUE(osteon::test::wait_for([&] { return out->counters().clients == 3; }));
  out->publish(known_pose(3, 11));
  ASSERT_TRUE(d.next(t));
  expect_element(t.elements[0], known_pose(3, 11).bones[0], false);
  out->stop();
  EXPECT_EQ(out->counters().sent, 3u + 20u + 3u);
}

TEST(OpenIGTLink, RefusesABusyPort) {
  auto first = server({}, {"hips"});
  auto second = osteon::make_openigtlink_output({.port = first->local_port()}, {"hips"});
  ASSERT_TRUE(second);
  auto r = (*second)->start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("cannot listen"), std::string::npos) << r.error().message;
  first->stop();
}

}  // namespace
