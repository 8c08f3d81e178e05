// GPIO: libgpiod open failures on this host, and the receive path on pipes carrying the kernel's
// struct gpioevent_data records (what a line event fd delivers).
#include <gtest/gtest.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <osteon/drivers/gpio.hpp>
#include <vector>

namespace {

using osteon::GpioEdge;
using osteon::LinkState;

TEST(GpioOpen, AMissingChipFailsCleanly) {
  auto t = osteon::open_gpio({.chip = "osteon-missing-chip", .lines = {{.offset = 0}}});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("GPIO chip 'osteon-missing-chip'"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("cannot open"), std::string::npos) << t.error().message;
  auto p = osteon::open_gpio({.chip = "/dev/gpiochip-osteon-missing", .lines = {{.name = "btn"}}});
  ASSERT_FALSE(p.has_value());
  EXPECT_NE(p.error().message.find("/dev/gpiochip-osteon-missing"), std::string::npos) << p.error().message;
}

TEST(GpioOpen, RefusesNoChipAndNoLines) {
  EXPECT_FALSE(osteon::open_gpio({.chip = "", .lines = {{.offset = 0}}}).has_value());
  auto t = osteon::open_gpio({.chip = "gpiochip0"});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("1..64 lines"), std::string::npos) << t.error().message;
}

TEST(GpioOpen, ARealChipWhenThereIsOne) {
  if (!std::filesystem::exists("/dev/gpiochip0"))
    GTEST_SKIP() << "no GPIO character device in this kernel (/dev/gpiochip0): runs in the HIL VM with gpio-sim";
  auto t = osteon::open_gpio({.chip = "gpiochip0", .lines = {{.offset = 0}}, .bias = osteon::GpioBias::pull_down});
  if (!t) GTEST_SKIP() << t.error().message;
  std::array<GpioEdge, 4> out{};
  (void)(*t)->receive(out);
  EXPECT_NE((*t)->state(), LinkState::closed);
}

struct Pipes {
  std::vector<int> write_ends;
  std::unique_ptr<osteon::GpiodTransport> t;
  explicit Pipes(std::size_t lines) {
    std::vector<int> read_ends;
    for (std::size_t i = 0; i < lines; ++i) {
      int fds[2];
      EXPECT_EQ(::pipe(fds), 0);
      read_ends.push_back(fds[0]);
      write_ends.push_back(fds[1]);
    }
    t = osteon::GpiodTransport::adopt_event_fds(std::move(read_ends));
  }
  ~Pipes() {
    for (int fd : write_ends)
      if (fd >= 0) ::close(fd);
  }
  Pipes(const Pipes&) = delete;
  Pipes& operator=(const Pipes&) = delete;
  void edge(std::size_t line, bool rising, std::uint64_t t_ns) const {
    gpioevent_data e{};
    e.timestamp = t_ns;
    e.id = rising ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    ASSERT_EQ(::write(write_ends[line], &e, sizeof(e)), static_cast<ssize_t>(sizeof(e)));
  }
};

TEST(GpioReceive, EdgesCarryLineIndexDirectionAndTimeInTimeOrder) {
  Pipes p(3);
  p.edge(2, true, 1'000);
  p.edge(0, true, 2'000);
  p.edge(0, false, 5'000);
  p.edge(1, false, 3'000);
  std::array<GpioEdge, 8> out{};
  ASSERT_EQ(p.t->receive(out), 4u);
  EXPECT_EQ(out[0].line, 2);
  EXPECT_EQ(out[0].rising, 1);
  EXPECT_EQ(out[0].t_ns, 1'000);
  EXPECT_EQ(out[1].line, 0);
  EXPECT_EQ(out[2].line, 1);
  EXPECT_EQ(out[2].rising, 0);
  EXPECT_EQ(out[3].t_ns, 5'000);
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->counters().received, 4u);
  EXPECT_EQ(p.t->state(), LinkState::up);
}

TEST(GpioReceive, ManyEventsAndAShortSpan) {
  Pipes p(1);
  for (std::uint64_t i = 0; i < 40; ++i) p.edge(0, i % 2 == 0, 100 + i);
  std::array<GpioEdge, 64> out{};
  ASSERT_EQ(p.t->receive(std::span(out).first(5)), 5u);
  ASSERT_EQ(p.t->receive(out), 35u);
  EXPECT_EQ(out[34].t_ns, 139);
}

TEST(GpioReceive, AGoneChipClosesTheLinkAndATruncatedRecordIsNeverParsed) {
  Pipes p(2);
  const std::array<std::uint8_t, 5> partial{1, 2, 3, 4, 5};
  ASSERT_EQ(::write(p.write_ends[1], partial.data(), partial.size()), 5);
  std::array<GpioEdge, 4> out{};
  EXPECT_EQ(p.t->receive(out), 0u);
  EXPECT_EQ(p.t->state(), LinkState::closed);
  EXPECT_EQ(p.t->counters().errors, 1u);
  EXPECT_EQ(p.t->receive(out), 0u);  // closed for good

  Pipes q(1);
  ::close(q.write_ends[0]);  // POLLHUP, like a removed chip
  q.write_ends[0] = -1;
  EXPECT_EQ(q.t->receive(out), 0u);
  EXPECT_EQ(q.t->state(), LinkState::closed);
}

}  // namespace
