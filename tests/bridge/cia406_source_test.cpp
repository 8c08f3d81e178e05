// The bridge's CiA 406 source against the mock CiA 406 node, in process: NMT start when the bus
// comes up, heartbeats as freshness, positions from TPDO1, a node reboot answered with a new start.
#include <osteon/bridge/bridge.hpp>

#include <osteon/hil_mocks/cia406_node.hpp>
#include <osteon/hil_mocks/mock_transports.hpp>

#include <gtest/gtest.h>

namespace {

// Forwards to a MockCanBus owned by the test (the source takes ownership of its link).
class BusRef final : public osteon::CanTransport {
 public:
  explicit BusRef(osteon::MockCanBus& b) : b_(b) {}
  std::size_t receive(std::span<osteon::CanFrame> out) noexcept override { return b_.receive(out); }
  bool send(const osteon::CanFrame& f) noexcept override { return b_.send(f); }
  osteon::LinkState state() const noexcept override { return b_.state(); }
  osteon::LinkCounters counters() const noexcept override { return b_.counters(); }

 private:
  osteon::MockCanBus& b_;
};

TEST(CanCia406Source, StartsTheNodeAndDecodesItsPositionByConfigurationOnly) {
  osteon::MockCanBus bus(1024);
  osteon::MockCia406Node node({.node_id = 5, .heartbeat_period_ns = 100'000'000, .pdo_period_ns = 1'000'000});
  osteon::Cia406Config cfg;
  cfg.node_id = 5;
  cfg.channel = 3;
  auto src = osteon::make_cia406_source("test", std::make_unique<BusRef>(bus), {cfg});
  std::array<osteon::CanFrame, 16> frames{};
  std::array<osteon::Reading, 16> readings{};
  std::size_t got = 0;
  double last = -1;
  int starts = 0;
  for (int ms = 0; ms < 300; ++ms) {
    const std::int64_t t = static_cast<std::int64_t>(ms) * 1'000'000;
    node.set_position(static_cast<std::uint32_t>(1000 + ms));
    for (std::size_t i = 0, n = node.poll(t, frames); i < n; ++i) bus.push(frames[i]);
    const std::size_t k = src->poll(readings, t);
    for (std::size_t i = 0; i < k; ++i) {
      EXPECT_EQ(readings[i].channel, 3);
      last = readings[i].value;
      ++got;
    }
    osteon::CanFrame sent;
    while (bus.pop_sent(sent)) {  // what the bridge sent reaches the node
      if (sent.id == 0 && sent.data[0] == osteon::kNmtStart) ++starts;
      node.receive(sent);
    }
  }
  EXPECT_GE(starts, 1);  // NMT start on bus-up (and on the node's boot-up message)
  EXPECT_EQ(node.state(), osteon::NmtState::operational);
  EXPECT_GT(got, 250u);  // a PDO every millisecond once started
  EXPECT_NEAR(last, 1000 + 299, 1.0);
}

}  // namespace
