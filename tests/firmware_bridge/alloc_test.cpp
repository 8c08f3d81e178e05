// Allocation guard for every firmware_bridge decoder (the pattern of tests/rt_core/alloc_test.cpp):
// a counting global operator new / delete; the decoders run many times under it and must not
// allocate. Its own executable, because it replaces the global operators.
#include <osteon/firmware_bridge/cia406.hpp>
#include <osteon/firmware_bridge/hid_map.hpp>
#include <osteon/firmware_bridge/quadrature.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/cia406_node.hpp>

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>

#include "../support/alloc_guard.hpp"
#include <vector>

namespace {
using Guard = osteon::test::AllocGuard;
using namespace osteon;

const std::string kData = std::string(OSTEON_SOURCE_DIR) + "/firmware_bridge/data/";

TEST(AllocGuard, DetectsAnAllocation) {
  std::size_t seen = 0;
  {
    Guard g;
    auto v = std::make_unique<std::vector<int>>(100, 1);
    seen = Guard::count() + static_cast<std::size_t>(v->at(3) - 1);
  }
  EXPECT_GE(seen, 1u);
}

TEST(AllocDecoders, CanDecoderClassicAndFdAllocateNothing) {
  auto dbc = load_dbc(kData + "osteon-mannequin.dbc");
  ASSERT_TRUE(dbc) << dbc.error().message;
  auto classic = CanDecoder::create(*dbc, reference_can_config(32));
  auto fd = CanDecoder::create(*dbc, reference_can_config(32, 0, true));
  ASSERT_TRUE(classic && fd);
  std::array<std::uint16_t, 32> counts{};
  std::array<std::uint8_t, 32> status{};
  std::array<osteon::CanFrame, 8> frames{};
  std::array<osteon::Reading, 64> out{};
  std::size_t readings = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int cycle = 0; cycle < 100'000; ++cycle) {
      for (std::size_t k = 0; k < 32; ++k) counts[k] = static_cast<std::uint16_t>(cycle * 7 + static_cast<int>(k));
      status[3] = static_cast<std::uint8_t>(cycle % 50 == 0);
      const auto counter = static_cast<std::uint8_t>(cycle % 16);
      const std::size_t n = encode_reference_can(counts, status, counter, frames, cycle);
      if (cycle % 97 == 0) frames[2].data[1] ^= 0x40;  // corrupted now and then
      if (cycle % 89 == 0) frames[4].len = 3;          // short
      if (cycle % 83 == 0) frames[5].id = 0x555;       // unknown
      for (std::size_t i = 0; i < n; ++i) readings += classic->decode(frames[i], out);
      readings += fd->decode(encode_reference_canfd(counts, status, counter, cycle), out);
      if (cycle % 101 == 0) readings += fd->decode(encode_reference_canfd(counts, status, counter, cycle), out);  // repeat
    }
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(readings, 6'000'000u);
  EXPECT_GT(classic->counters().integrity.corrupted, 0u);
  EXPECT_GT(classic->counters().short_frames, 0u);
  EXPECT_GT(classic->counters().unknown_id, 0u);
  EXPECT_GT(fd->counters().integrity.repeated, 0u);
}

TEST(AllocDecoders, HidQuadratureAndCia406AllocateNothing) {
  auto map = load_hid_map(kData + "osteon-mannequin-hid.toml");
  ASSERT_TRUE(map) << map.error().message;
  HidDecoder hid(std::move(*map));
  QuadratureDecoder quad(QuadratureConfig{});
  Cia406Decoder can_open(Cia406Config{.node_id = 2});
  osteon::MockCia406Node node(osteon::MockCia406Config{.node_id = 2});
  std::array<std::uint16_t, 32> counts{};
  std::array<osteon::Reading, 64> out{};
  std::array<osteon::CanFrame, 4> frames{};
  std::size_t readings = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    node.poll(0, frames);  // boot-up
    node.receive(nmt_start_frame(2));
    for (int cycle = 0; cycle < 100'000; ++cycle) {
      const std::int64_t t = static_cast<std::int64_t>(cycle) * 1'000'000;
      counts[0] = static_cast<std::uint16_t>(cycle);
      osteon::HidReport r = encode_reference_hid(counts, {}, static_cast<std::uint8_t>(cycle), t);
      if (cycle % 50 == 0) r.len = 10;
      readings += hid.decode(r, out);
      // A/B forward (state = cycle % 4 steps), a simultaneous pair now and then, Z each 100.
      const std::uint16_t line = static_cast<std::uint16_t>(cycle % 2);
      const bool level = ((cycle / 2) % 2) == 0;
      quad.on_edge(osteon::GpioEdge{line, static_cast<std::uint8_t>(line == 0 ? level : !level), t});
      if (cycle % 100 == 0) quad.on_edge(osteon::GpioEdge{2, 1, t});
      readings += quad.readings(out, t);
      node.set_position(static_cast<std::uint32_t>(cycle));
      const std::size_t n = node.poll(t, frames);
      for (std::size_t i = 0; i < n; ++i) readings += can_open.decode(frames[i], out);
    }
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(readings, 3'000'000u);
  EXPECT_GT(hid.counters().short_reports, 0u);
  EXPECT_GT(quad.counters().index_pulses, 0u);
  EXPECT_GT(can_open.counters().pdos, 90'000u);
}

}  // namespace
