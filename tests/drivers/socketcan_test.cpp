// SocketCAN: open on this host (no CAN in the kernel), the vcan0 round trip (HIL VM only), and
// the receive path on a socketpair carrying raw can_frame / canfd_frame datagrams.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <osteon/drivers/socketcan.hpp>

namespace {

using osteon::CanFrame;
using osteon::LinkState;

bool kernel_has_can() {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return false;
  ::close(s);
  return true;
}

TEST(CanOpen, FailsCleanlyWhenTheKernelHasNoCan) {
  if (kernel_has_can()) GTEST_SKIP() << "this kernel has CAN support: the no-CAN message cannot be provoked";
  auto t = osteon::open_socketcan({.interface = "vcan0"});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("EAFNOSUPPORT"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("no CAN support in this kernel"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("vcan0"), std::string::npos) << t.error().message;
}

TEST(CanOpen, RejectsABadInterfaceName) {
  auto t = osteon::open_socketcan({.interface = "an-interface-name-too-long"});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("an-interface-name-too-long"), std::string::npos);
  EXPECT_FALSE(osteon::open_socketcan({.interface = ""}).has_value());
}

TEST(CanVcan, ClassicAndFdFramesRoundTripOnVcan0) {
  if (!kernel_has_can())
    GTEST_SKIP() << "no CAN support in this kernel (socket(PF_CAN) fails with EAFNOSUPPORT): runs in the HIL VM";
  auto rx = osteon::open_socketcan({.interface = "vcan0", .fd = true});
  if (!rx) GTEST_SKIP() << "no vcan0 here (" << rx.error().message << "): runs in the HIL VM";
  auto tx = osteon::open_socketcan({.interface = "vcan0", .fd = true});
  ASSERT_TRUE(tx.has_value()) << tx.error().message;
  CanFrame f;
  f.id = 0x123;
  f.len = 3;
  f.data[0] = 7;
  ASSERT_TRUE((*tx)->send(f));
  f.flags = osteon::kCanFd | osteon::kCanFdBrs;
  f.len = 12;
  ASSERT_TRUE((*tx)->send(f));
  std::array<CanFrame, 8> out{};
  std::size_t n = 0;
  for (int i = 0; i < 1000 && n < 2; ++i) {
    n += (*rx)->receive(std::span(out).subspan(n));
    ::usleep(1000);
  }
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(out[0].id, 0x123u);
  EXPECT_EQ(out[0].len, 3);
  EXPECT_EQ(out[0].data[0], 7);
  EXPECT_EQ(out[1].len, 12);
  EXPECT_EQ(out[1].flags & osteon::kCanFd, osteon::kCanFd);
  EXPECT_GT(out[0].t_ns, 0);
}

// ---- the receive path on a socketpair ----

struct Pair {
  int peer = -1;
  std::unique_ptr<osteon::SocketCanTransport> t;
  explicit Pair(osteon::SocketCanOptions o = {.interface = "pair0"}) {
    int fds[2];
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0, fds), 0);
    peer = fds[1];
    t = osteon::SocketCanTransport::adopt(fds[0], o);
  }
  ~Pair() { ::close(peer); }
  Pair(const Pair&) = delete;
  Pair& operator=(const Pair&) = delete;
  void classic(canid_t id, std::uint8_t len, std::uint8_t first = 0, std::uint8_t d1 = 0) const {
    can_frame f{};
    f.can_id = id;
    f.len = len;
    f.data[0] = first;
    f.data[1] = d1;
    ASSERT_EQ(::send(peer, &f, sizeof(f), 0), static_cast<ssize_t>(sizeof(f)));
  }
  void raw(const void* p, std::size_t n) const { ASSERT_EQ(::send(peer, p, n, 0), static_cast<ssize_t>(n)); }
};

TEST(CanReceive, ClassicFramesArriveInOrderWithTheirPayload) {
  Pair p;
  for (std::uint8_t i = 0; i < 5; ++i) p.classic(0x100U + i, 2, i);
  std::array<CanFrame, 8> out{};
  ASSERT_EQ(p.t->receive(out), 5u);
  for (std::uint8_t i = 0; i < 5; ++i) {
    EXPECT_EQ(out[i].id, 0x100u + i);
    EXPECT_EQ(out[i].len, 2);
    EXPECT_EQ(out[i].data[0], i);
    EXPECT_EQ(out[i].flags, 0);
    EXPECT_GT(out[i].t_ns, 0);
  }
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->counters().received, 5u);
  EXPECT_EQ(p.t->state(), LinkState::up);
}

TEST(CanReceive, FdFramesKeepTheirFlagsAndLength) {
  Pair p;
  canfd_frame f{};
  f.can_id = 0x1234 | CAN_EFF_FLAG;
  f.len = 48;
  f.flags = CANFD_BRS;
  f.data[47] = 0xab;
  p.raw(&f, sizeof(f));
  std::array<CanFrame, 2> out{};
  ASSERT_EQ(p.t->receive(out), 1u);
  EXPECT_EQ(out[0].id, 0x1234u | CAN_EFF_FLAG);
  EXPECT_EQ(out[0].len, 48);
  EXPECT_EQ(out[0].flags, osteon::kCanFd | osteon::kCanFdBrs);
  EXPECT_EQ(out[0].data[47], 0xab);
}

TEST(CanReceive, MalformedDatagramsAreCountedAndNeverParsed) {
  Pair p;
  const std::array<std::uint8_t, 5> tiny{1, 2, 3, 4, 5};
  p.raw(tiny.data(), tiny.size());
  std::array<std::uint8_t, 100> big{};
  big.fill(0xff);
  p.raw(big.data(), big.size());  // truncated to 72 bytes: MSG_TRUNC
  can_frame bad{};
  bad.can_id = 0x10;
  bad.len = 200;  // lies about its length
  p.raw(&bad, sizeof(bad));
  canfd_frame badfd{};
  badfd.len = 255;
  p.raw(&badfd, sizeof(badfd));
  std::array<CanFrame, 8> out{};
  ASSERT_EQ(p.t->receive(out), 2u);
  EXPECT_EQ(out[0].len, 8);   // clamped to a classic frame
  EXPECT_EQ(out[1].len, 64);  // clamped to an FD frame
  EXPECT_EQ(p.t->counters().errors, 2u);
}

TEST(CanReceive, ErrorFramesMoveTheLinkStateAndAreNotReturned) {
  Pair p;
  std::array<CanFrame, 4> out{};
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_RX_WARNING);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_warning);
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_passive);
  p.classic(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::bus_off);
  p.classic(CAN_ERR_FLAG | CAN_ERR_RESTARTED, CAN_ERR_DLC);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::up);
  EXPECT_EQ(p.t->counters().errors, 4u);
  EXPECT_EQ(p.t->counters().reconnects, 1u);
  // Bus-off, then a data frame: the controller is evidently back.
  p.classic(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC);
  p.classic(0x42, 1, 9);
  ASSERT_EQ(p.t->receive(out), 1u);
  EXPECT_EQ(out[0].id, 0x42u);
  EXPECT_EQ(p.t->state(), LinkState::up);
  // Back to error active.
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_RX_WARNING);
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, 0x40 /* CAN_ERR_CRTL_ACTIVE */);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::up);
}

TEST(CanReceive, ManyFramesAcrossBatchesAndShortSpans) {
  Pair p;
  for (std::uint32_t i = 0; i < 100; ++i) p.classic(i, 1, static_cast<std::uint8_t>(i));
  std::array<CanFrame, 70> out{};
  ASSERT_EQ(p.t->receive(std::span(out).first(3)), 3u);  // the rest stays queued
  ASSERT_EQ(p.t->receive(out), 70u);                       // three system calls of up to 32
  ASSERT_EQ(p.t->receive(out), 27u);
  EXPECT_EQ(out[26].id, 99u);
  EXPECT_EQ(p.t->receive(std::span<CanFrame>{}), 0u);
}

// Work budget: an error-frame storm with the mannequin's frames mixed in. Each receive() handles
// at most max_error_frames error frames and malformed datagrams and at most out.size() frames;
// the rest stays queued (nothing is lost: every own frame arrives, in order, over later calls).
TEST(CanBudget, ErrorFrameStormIsBoundedPerReceiveAndTheRestStaysQueued) {
  osteon::SocketCanOptions o{.interface = "pair0"};
  o.max_error_frames = 10;
  Pair p(o);
  const std::array<std::uint8_t, 5> tiny{1, 2, 3, 4, 5};
  std::uint32_t own = 0;
  for (int i = 0; i < 120; ++i) {
    if (i % 12 == 0) {
      p.classic(0x200U + own, 1, static_cast<std::uint8_t>(own));
      ++own;
    } else if (i % 12 == 5) {
      p.raw(tiny.data(), tiny.size());  // malformed: counts against the error budget too
    } else {
      p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_RX_WARNING);
    }
  }
  ASSERT_EQ(own, 10u);
  std::array<CanFrame, 4> out{};
  std::uint32_t got = 0;
  std::uint64_t errors_before = 0;
  int calls = 0;
  for (; calls < 100; ++calls) {
    const std::size_t k = p.t->receive(out);
    ASSERT_LE(k, out.size());
    for (std::size_t i = 0; i < k; ++i, ++got) EXPECT_EQ(out[i].id, 0x200u + got);  // in order, none lost
    const std::uint64_t errors = p.t->counters().errors;
    EXPECT_LE(errors - errors_before, 10u) << "call " << calls;  // at most its error budget
    const bool idle = k == 0 && errors == errors_before;
    errors_before = errors;
    if (idle) break;  // the queue is empty
  }
  EXPECT_EQ(got, own);
  EXPECT_EQ(p.t->counters().errors, 110u);  // every error frame and malformed datagram, counted once
  EXPECT_GE(calls, 11);                     // 110 error datagrams at <= 10 a call
  EXPECT_GE(p.t->counters().error_budget_stops, 10u);
  EXPECT_EQ(p.t->counters().dropped, 0u);
}

TEST(CanBudget, AFullSpanStopsTheReceiveAndIsCounted) {
  Pair p;
  for (std::uint32_t i = 0; i < 10; ++i) p.classic(i, 1, static_cast<std::uint8_t>(i));
  std::array<CanFrame, 4> out{};
  EXPECT_EQ(p.t->receive(out), 4u);
  EXPECT_EQ(p.t->receive(out), 4u);
  EXPECT_EQ(p.t->receive(out), 2u);
  EXPECT_EQ(p.t->counters().budget_stops, 2u);
  EXPECT_EQ(p.t->counters().error_budget_stops, 0u);
}

TEST(CanSend, WritesClassicFramesAndRefusesOversizedOnes) {
  Pair p;
  CanFrame f;
  f.id = 0x77;
  f.len = 8;
  f.data[7] = 5;
  ASSERT_TRUE(p.t->send(f));
  can_frame got{};
  ASSERT_EQ(::recv(p.peer, &got, sizeof(got), 0), static_cast<ssize_t>(CAN_MTU));
  EXPECT_EQ(got.can_id, 0x77u);
  EXPECT_EQ(got.data[7], 5);
  f.len = 9;  // classic frames carry at most 8 bytes; this socket is not FD
  EXPECT_FALSE(p.t->send(f));
}

// The documented rule for the controller's error states (README, SocketCAN): error_warning and
// error_passive follow the kernel's state-change error frames only (can_change_state() reports
// decreases too: passive -> warning with the warning bits, back to error active with
// CAN_ERR_CRTL_ACTIVE), and a restart; data frames arriving cleanly say nothing about the error
// counters (an error-passive node receives normally), so they never end those states. Bus-off
// and down end at the next data frame (a bus-off controller receives nothing).
TEST(CanReceive, ErrorStatesFollowTheKernelsStateChangesNotTheTraffic) {
  Pair p;
  std::array<CanFrame, 8> out{};
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_passive);
  for (int k = 0; k < 5; ++k) p.classic(0x100, 1, static_cast<std::uint8_t>(k));
  EXPECT_EQ(p.t->receive(out), 5u);
  EXPECT_EQ(p.t->state(), LinkState::error_passive);  // frames alone: still passive
  // The decrease the kernel reports: passive -> warning.
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_TX_WARNING);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_warning);
  // A controller problem that is no state change (an RX overflow) leaves it.
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_RX_OVERFLOW);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_warning);
  // Warning -> active.
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, 0x40 /* CAN_ERR_CRTL_ACTIVE */);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::up);
  // Passive, then a restart (ip link set can0 type can restart): up, a reconnect.
  p.classic(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0, CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::error_passive);
  p.classic(CAN_ERR_FLAG | CAN_ERR_RESTARTED, CAN_ERR_DLC);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::up);
  EXPECT_EQ(p.t->counters().reconnects, 1u);
}

}  // namespace

// ---- post(): the real-time thread's sends, made by the link thread (CiA 406 NMT commands) ----

TEST(CanPost, PostedFramesAreSentByTheLinkThreadInOrderAndAFullQueueIsCounted) {
  Pair p;
  // 200 frames posted in bursts of 40 (the queue holds 64): all reach the peer, in order.
  std::size_t posted = 0, got = 0;
  for (std::uint32_t burst = 0; burst < 5; ++burst) {
    for (std::uint32_t i = 0; i < 40; ++i) {
      CanFrame f;
      f.id = 0x000;
      f.len = 2;
      f.data[0] = 0x01;
      f.data[1] = static_cast<std::uint8_t>(burst * 40 + i);
      ASSERT_TRUE(p.t->post(f));
      ++posted;
    }
    for (int k = 0; k < 2000 && got < posted; ++k) {  // bounded: 2 s per burst
      can_frame r{};
      const ssize_t n = ::recv(p.peer, &r, sizeof(r), MSG_DONTWAIT);
      if (n == static_cast<ssize_t>(CAN_MTU)) {
        ASSERT_EQ(r.data[1], static_cast<std::uint8_t>(got)) << "out of order";
        ++got;
        continue;
      }
      ::usleep(1000);
    }
  }
  EXPECT_EQ(got, posted);
  EXPECT_EQ(p.t->counters().sent, posted);
  EXPECT_EQ(p.t->counters().send_failed, 0u);
  // More than the queue holds at once: the rest is refused and counted, never blocks.
  std::size_t refused = 0;
  for (int i = 0; i < 1000; ++i) {
    CanFrame f;
    f.len = 1;
    if (!p.t->post(f)) ++refused;
  }
  EXPECT_GT(refused, 0u);
  EXPECT_GE(p.t->counters().send_failed, refused);
}
