// GPIO edges: the linear-time merge of the lines by timestamp, the misordered-edge rule, the
// work budget, and a lost chip that goes down and comes back through the transport's link
// thread (adopted pipes standing in for the lines' event descriptors).
#include <gtest/gtest.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <mutex>
#include <osteon/drivers/gpio.hpp>
#include <thread>
#include <vector>

namespace {

using osteon::GpioEdge;
using osteon::LinkState;

void write_edge(int fd, bool rising, std::uint64_t t_ns) {
  gpioevent_data e{};
  e.timestamp = t_ns;
  e.id = rising ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
  ASSERT_EQ(::write(fd, &e, sizeof(e)), static_cast<ssize_t>(sizeof(e)));
}

struct Lines {
  std::vector<int> reads, writes;
  explicit Lines(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      int fds[2];
      EXPECT_EQ(::pipe(fds), 0);
      reads.push_back(fds[0]);
      writes.push_back(fds[1]);
    }
  }
  void close_writes() {
    for (int& fd : writes)
      if (fd >= 0) ::close(std::exchange(fd, -1));
  }
};

TEST(GpioMerge, ATenThousandEdgeBurstComesOutInTimeOrderWithinTheBudget) {
  Lines l(4);
  auto t = osteon::GpiodTransport::adopt_event_fds(l.reads);
  // 2,500 edges a line (a pipe holds 4,096 records), the lines interleaved in time.
  for (std::uint64_t k = 0; k < 2500; ++k)
    for (std::size_t line = 0; line < 4; ++line) write_edge(l.writes[line], k % 2 == 0, 1'000 + k * 40 + line * 10);
  std::array<GpioEdge, 256> out{};
  std::size_t total = 0;
  std::array<std::int64_t, 4> last{};
  int calls = 0;
  for (; calls < 100; ++calls) {
    const std::size_t n = t->receive(out);
    ASSERT_LE(n, out.size());  // the budget
    if (n == 0) break;
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0) {
        EXPECT_LE(out[i - 1].t_ns, out[i].t_ns) << "call " << calls << " edge " << i;
      }
      EXPECT_GE(out[i].t_ns, last[out[i].line]);  // a line's time never runs back
      last[out[i].line] = out[i].t_ns;
    }
    total += n;
  }
  EXPECT_EQ(total, 10'000u);  // none lost: over budget stays queued
  EXPECT_GE(calls, 40);
  EXPECT_GE(t->counters().budget_stops, 39u);
  EXPECT_EQ(t->counters().misordered, 0u);
  l.close_writes();
}

TEST(GpioMerge, AnEdgeOlderThanTheLastOfItsLineIsCountedAndHandedOutWithThatTime) {
  Lines l(2);
  auto t = osteon::GpiodTransport::adopt_event_fds(l.reads);
  write_edge(l.writes[0], true, 1'000);
  write_edge(l.writes[0], false, 3'000);
  write_edge(l.writes[0], true, 2'000);  // misordered on its line
  write_edge(l.writes[1], true, 2'500);
  std::array<GpioEdge, 8> out{};
  ASSERT_EQ(t->receive(out), 4u);
  EXPECT_EQ(out[0].t_ns, 1'000);
  EXPECT_EQ(out[1].line, 1);  // 2,500
  EXPECT_EQ(out[2].t_ns, 3'000);
  EXPECT_EQ(out[3].line, 0);  // the misordered edge: after its line's 3,000, with that time
  EXPECT_EQ(out[3].t_ns, 3'000);
  EXPECT_EQ(out[3].rising, 1);  // never dropped: its direction is kept
  EXPECT_EQ(t->counters().misordered, 1u);
  write_edge(l.writes[0], false, 500);  // older than the last handed out, in a later receive
  ASSERT_EQ(t->receive(out), 1u);
  EXPECT_EQ(out[0].t_ns, 3'000);
  EXPECT_EQ(t->counters().misordered, 2u);
  l.close_writes();
}

TEST(GpioReconnect, ALostChipGoesDownAndComesBackThroughTheLinkThread) {
  Lines first(2);
  std::mutex mutex;
  std::vector<int> replug_writes;  // the reopened lines' write ends, for the test
  int opens = 0;
  auto t = osteon::GpiodTransport::adopt_event_fds(
      first.reads,
      [&]() -> std::vector<int> {
        std::lock_guard lk(mutex);
        if (++opens < 3) return {};  // the chip is not back yet: retried
        Lines again(2);
        replug_writes = again.writes;
        return again.reads;
      },
      2'000'000);
  std::array<GpioEdge, 8> out{};
  write_edge(first.writes[0], true, 100);
  ASSERT_EQ(t->receive(out), 1u);
  first.close_writes();  // POLLHUP on every line: the chip is gone
  EXPECT_EQ(t->receive(out), 0u);
  EXPECT_EQ(t->state(), LinkState::down);
  EXPECT_EQ(t->counters().errors, 1u);
  // The link thread reopens (two failures, then success); the cycle picks the new lines up.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (t->state() != LinkState::up && std::chrono::steady_clock::now() < until) {
    EXPECT_EQ(t->receive(out), 0u);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(t->state(), LinkState::up);
  EXPECT_EQ(t->counters().reconnects, 1u);
  std::vector<int> writes;
  {
    std::lock_guard lk(mutex);
    writes = replug_writes;
    EXPECT_EQ(opens, 3);
  }
  ASSERT_EQ(writes.size(), 2u);
  write_edge(writes[1], false, 200);
  ASSERT_EQ(t->receive(out), 1u);
  EXPECT_EQ(out[0].line, 1);
  EXPECT_EQ(out[0].t_ns, 200);
  for (int fd : writes) ::close(fd);
}

}  // namespace
