// Decode throughput of the reference DBC (classic CAN, 8 groups of 4 joints, CRC and counter
// checked), beside the physical limit of a fully loaded 1 Mbit/s classic CAN bus: about 9,000
// 8-byte frames per second. Counters: frames_per_second, and bus_ratio = that / 9,000.
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <benchmark/benchmark.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

constexpr double kBusFramesPerSecond = 9000.0;  // 1 Mbit/s, 8-byte frames, 11-bit ids, with stuffing

osteon::CanDecoder make_decoder(bool fd) {
  auto dbc = osteon::load_dbc(std::string(OSTEON_SOURCE_DIR) + "/firmware_bridge/data/osteon-mannequin.dbc");
  if (!dbc) {
    std::fprintf(stderr, "%s\n", dbc.error().message.c_str());
    std::exit(2);
  }
  auto d = osteon::CanDecoder::create(*dbc, osteon::reference_can_config(32, 0, fd));
  if (!d) std::exit(2);
  return std::move(*d);
}

// 16 counter values x 8 groups: the counters advance by one per lap, as a sender's would.
std::vector<osteon::CanFrame> classic_frames() {
  std::vector<osteon::CanFrame> frames;
  std::array<std::uint16_t, 32> counts{};
  std::array<osteon::CanFrame, 8> group{};
  for (std::uint8_t c = 0; c < 16; ++c) {
    for (std::size_t k = 0; k < 32; ++k) counts[k] = static_cast<std::uint16_t>(c * 97 + k * 31);
    osteon::encode_reference_can(counts, {}, c, group);
    frames.insert(frames.end(), group.begin(), group.end());
  }
  return frames;
}

void report(benchmark::State& state, std::size_t frames, std::size_t readings) {
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["bus_ratio"] = benchmark::Counter(static_cast<double>(frames) / kBusFramesPerSecond, benchmark::Counter::kIsRate);
  state.counters["readings"] = static_cast<double>(readings);
}

void BM_DecodeReferenceClassic(benchmark::State& state) {
  auto d = make_decoder(false);
  const auto frames = classic_frames();
  std::array<osteon::Reading, 8> out{};
  std::size_t n = 0, readings = 0, i = 0;
  for (auto _ : state) {
    readings += d.decode(frames[i], out);
    benchmark::DoNotOptimize(out);
    i = (i + 1) % frames.size();
    ++n;
  }
  if (d.counters().integrity.accepted != n) state.SkipWithError("frames were dropped");
  report(state, n, readings);
}
BENCHMARK(BM_DecodeReferenceClassic);

void BM_DecodeReferenceFd(benchmark::State& state) {
  auto d = make_decoder(true);
  std::array<osteon::CanFrame, 16> frames{};
  std::array<std::uint16_t, 32> counts{};
  for (std::uint8_t c = 0; c < 16; ++c) frames[c] = osteon::encode_reference_canfd(counts, {}, c);
  std::array<osteon::Reading, 32> out{};
  std::size_t n = 0, readings = 0;
  for (auto _ : state) {
    readings += d.decode(frames[n % 16], out);
    benchmark::DoNotOptimize(out);
    ++n;
  }
  report(state, n, readings);
}
BENCHMARK(BM_DecodeReferenceFd);

}  // namespace

BENCHMARK_MAIN();
