// The replay log readers (docs/recording.md) on arbitrary bytes: every line of the input goes
// through the candump -L, HID, GPIO and cycles line parsers; a candump line that parses must
// format back to a line that parses to the same frame. Then the input, split at the first
// four form feeds into cycles.log / can.log / hid.log / gpio.log of a three-transport
// recording, is streamed by Replay to its end (errors are fine; crashes, hangs and
// inconsistent cycles are findings).
#include "fuzz_common.hpp"

#include <osteon/bridge/recording.hpp>

#include <array>
#include <cstring>
#include <string_view>

using namespace osteon;
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    const std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    if (auto c = parse_candump_line(line, "fuzz:1")) {
      std::array<char, 256> buf{};
      const std::size_t n = format_candump_line(c->frame, c->interface, buf);
      auto again = parse_candump_line(std::string_view(buf.data(), n), "fuzz:2");
      OSTEON_FUZZ_CHECK(again.has_value());
      OSTEON_FUZZ_CHECK(again->frame.id == c->frame.id && again->frame.len == c->frame.len && again->frame.flags == c->frame.flags);
      OSTEON_FUZZ_CHECK(again->frame.t_ns == c->frame.t_ns);
      if ((c->frame.id & 0x40000000u) == 0) OSTEON_FUZZ_CHECK(std::memcmp(again->frame.data, c->frame.data, c->frame.len) == 0);
    }
    if (auto h = parse_hid_line(line, "fuzz:1")) OSTEON_FUZZ_CHECK(h->report.len <= 64);
    if (auto g = parse_gpio_line(line, "fuzz:1")) OSTEON_FUZZ_CHECK(g->edge.line < 64);
    if (auto y = parse_cycle_line(line, 3, "fuzz:1")) OSTEON_FUZZ_CHECK(y->counts.size() == 3);
    if (nl == std::string_view::npos) break;
    pos = nl + 1;
  }
  // The streaming reader over a whole recording.
  std::array<std::string_view, 4> parts{};
  std::string_view rest = text;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const auto ff = rest.find('\f');
    parts[i] = rest.substr(0, ff);
    rest = ff == std::string_view::npos ? std::string_view() : rest.substr(ff + 1);
  }
  const auto dir = osteon::fuzz::scratch() / "rec";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "meta.toml", std::ios::trunc)
        << "format = \"osteon-recording/1\"\n[[transports]]\nkind = \"can\"\nname = \"can0\"\n"
           "[[transports]]\nkind = \"hid\"\nname = \"h\"\n[[transports]]\nkind = \"gpio\"\nname = \"g\"\n";
    const char* names[] = {"cycles.log", "can.log", "hid.log", "gpio.log"};
    for (std::size_t i = 0; i < parts.size(); ++i)
      std::ofstream(dir / names[i], std::ios::binary | std::ios::trunc) << parts[i];
  }
  auto rp = Replay::open(dir);
  OSTEON_FUZZ_CHECK(rp.has_value());
  for (int cycles = 0; cycles < 100000; ++cycles) {
    auto more = (*rp)->next_cycle();
    if (!more || !*more) break;
    OSTEON_FUZZ_CHECK((*rp)->hid(1).size() <= 4096 && (*rp)->can(0).size() <= 4096);
    for (const auto& f : (*rp)->can(0)) OSTEON_FUZZ_CHECK(f.len <= 64);
  }
  return 0;
}
