#pragma once
// Record and replay of the raw input traffic (docs/recording.md).
//
// `osteon run --record DIR` keeps what every transport received, in the cycle it was read:
//   can.log     CAN frames in the `candump -L` log format (can-utils, python-can read it)
//   hid.log     HID input reports, one line each: "SECONDS.NANOS TRANSPORT HEX"
//   gpio.log    GPIO edges, one line each:        "SECONDS.NANOS TRANSPORT LINE R|F"
//   cycles.log  one line per loop cycle:          "WAKE_NS COUNT_0 COUNT_1 ... LOST MERGED"
//   links.log   each transport's link state at the first cycle and at every change:
//                                                 "WAKE_NS TRANSPORT STATE"
//   meta.toml   format and version, config, rate, wall clock of the start, the transports
// A cycle whose items the ring lost (LOST > 0), or whose line holds the items of earlier cycles
// whose end the ring lost (MERGED > 0), is incomplete: a replay reports it.
// Version 1 recordings (no links.log, no MERGED column, no version key) still replay.
// The real-time thread only copies items into a lock-free ring (full: the item is lost and the
// cycle says so); an ordinary thread writes the files, flushes them every 200 ms (a crash loses
// at most the last flush interval) and stops at a size limit.
//
// `osteon replay DIR CONFIG` builds the same sources with replay transports that hand each
// cycle exactly the items it read live, and runs the same cycle (same wake times): the poses
// are bit-identical to the live run's.
#include <osteon/drivers/transport.hpp>
#include <osteon/rt_core/spsc_ring.hpp>
#include <osteon/rt_core/error.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace osteon {

inline constexpr std::string_view kRecordingFormat = "osteon-recording/2";
inline constexpr std::string_view kRecordingFormatV1 = "osteon-recording/1";  // still replayed
inline constexpr unsigned kRecordingVersion = 2;

enum class StreamKind : std::uint8_t { can, hid, gpio };
[[nodiscard]] std::string_view to_string(StreamKind k) noexcept;

struct RecordedTransport {
  StreamKind kind = StreamKind::can;
  std::string name;  // CAN: the interface name written in can.log ("vcan0", "mock0")
};

// ---- one line of each log (exposed for the tests and the fuzzers) ----
// Each returns an error naming `where` (file:line) when the line is malformed.
struct CanLogLine {
  std::int64_t t_ns = 0;  // microsecond resolution (the format's)
  std::string interface;
  CanFrame frame;
};
[[nodiscard]] Result<CanLogLine> parse_candump_line(std::string_view line, std::string_view where);
// Formats one frame as a candump -L line (no newline); returns the length written to `out`.
std::size_t format_candump_line(const CanFrame& f, std::string_view interface, std::span<char> out) noexcept;

struct HidLogLine {
  std::uint16_t transport = 0;
  HidReport report;
};
[[nodiscard]] Result<HidLogLine> parse_hid_line(std::string_view line, std::string_view where);
struct GpioLogLine {
  std::uint16_t transport = 0;
  GpioEdge edge;
};
[[nodiscard]] Result<GpioLogLine> parse_gpio_line(std::string_view line, std::string_view where);
struct CycleLine {
  std::int64_t wake_ns = 0;
  std::vector<std::uint32_t> counts;  // per transport
  std::uint32_t lost = 0;
  std::uint32_t merged = 0;  // (version 2) earlier cycles whose end marker was lost, merged into this one
  [[nodiscard]] bool complete() const noexcept { return lost == 0 && merged == 0; }
};
// `version`: 1 has no MERGED column.
[[nodiscard]] Result<CycleLine> parse_cycle_line(std::string_view line, std::size_t transports, std::string_view where,
                                                 unsigned version = kRecordingVersion);
struct LinkLine {
  std::int64_t wake_ns = 0;
  std::uint16_t transport = 0;
  LinkState state = LinkState::up;
};
[[nodiscard]] Result<LinkLine> parse_link_line(std::string_view line, std::string_view where);

// CAN timestamps are carried at microsecond resolution everywhere (the candump log's), so that
// a replay sees the very timestamps the live cycle decoded.
[[nodiscard]] constexpr std::int64_t to_can_resolution(std::int64_t t_ns) noexcept {
  return t_ns >= 0 ? t_ns - t_ns % 1000 : t_ns - (1000 + t_ns % 1000) % 1000;
}

// ---- recording (real-time side + writer thread) ----
struct RecorderOptions {
  std::filesystem::path dir;
  std::uint64_t max_bytes = 1ull << 30;  // all logs together; then recording stops (counted)
  std::size_t ring_items = 1 << 15;
  std::int64_t flush_interval_ns = 200'000'000;
  std::string config;  // the config's path (meta)
  double rate_hz = 1000.0;
};

struct RecorderCounters {
  std::uint64_t cycles = 0;      // cycles written
  std::uint64_t items = 0;       // frames / reports / edges written
  std::uint64_t lost = 0;        // items the ring had no room for
  std::uint64_t bytes = 0;
  bool truncated = false;        // the size limit was reached
};

class Recorder {
 public:
  [[nodiscard]] static Result<std::unique_ptr<Recorder>> start(const RecorderOptions& options,
                                                               std::vector<RecordedTransport> transports);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Real-time thread: noexcept, no allocation, no lock, no system call.
  void can(std::uint16_t transport, std::span<const CanFrame> frames) noexcept;
  void hid(std::uint16_t transport, std::span<const HidReport> reports) noexcept;
  void gpio(std::uint16_t transport, std::span<const GpioEdge> edges) noexcept;
  // The transports' link states as the cycle saw them (one per transport): recorded at the
  // first cycle and whenever one changes.
  void links(std::span<const LinkState> states, std::int64_t wake_ns) noexcept;
  void end_cycle(std::int64_t wake_ns) noexcept;

  // Load time: writes what is queued, closes the files, completes meta.toml. Idempotent.
  void stop();
  [[nodiscard]] RecorderCounters counters() const noexcept;
  [[nodiscard]] const std::filesystem::path& dir() const noexcept { return options_.dir; }

  struct Item;  // (recording.cpp)

 private:
  Recorder(RecorderOptions o, std::vector<RecordedTransport> t);
  void writer_loop();
  bool push(const Item& item) noexcept;
  template <class T>
  void push_all(std::uint8_t kind, std::uint16_t transport, std::span<const T> items) noexcept;
  RecorderOptions options_;
  std::vector<RecordedTransport> transports_;
  std::unique_ptr<SpscRing<Item>> ring_;
  std::uint32_t lost_in_cycle_ = 0;  // real-time thread only
  std::uint32_t merged_ = 0;         // real-time thread only: end markers lost since the last one pushed
  std::array<std::uint8_t, 64> last_link_{};  // real-time thread only: the states recorded last (0xFF: none)
  std::atomic<std::uint64_t> lost_{0}, cycles_{0}, items_{0}, bytes_{0};
  std::atomic<bool> truncated_{false}, stop_{false};
  std::FILE* can_ = nullptr;
  std::FILE* hid_ = nullptr;
  std::FILE* gpio_ = nullptr;
  std::FILE* cycles_f_ = nullptr;
  std::FILE* links_ = nullptr;
  std::int64_t started_wall_ns_ = 0, started_mono_ns_ = 0;
  std::thread writer_;
};

// ---- replay ----
struct RecordingMeta {
  unsigned version = kRecordingVersion;  // 1: a recording made before the format had a version
  std::string config;
  double rate_hz = 1000.0;
  std::int64_t started_wall_ns = 0;
  std::vector<RecordedTransport> transports;
};

// Streams a recording: the cycles one after the other, and for each transport the items it
// read in the current cycle. Errors name the file and line.
class Replay {
 public:
  [[nodiscard]] static Result<std::unique_ptr<Replay>> open(const std::filesystem::path& dir);
  ~Replay();
  [[nodiscard]] const RecordingMeta& meta() const noexcept { return meta_; }
  // Advances to the next cycle; false at the end. A truncated last line (a crash) ends it.
  [[nodiscard]] Result<bool> next_cycle();
  [[nodiscard]] std::int64_t wake_ns() const noexcept { return cycle_.wake_ns; }
  [[nodiscard]] std::uint32_t lost_in_cycle() const noexcept { return cycle_.lost; }
  [[nodiscard]] bool cycle_complete() const noexcept { return cycle_.complete(); }
  [[nodiscard]] std::uint64_t cycles_read() const noexcept { return cycles_read_; }
  // Cycles read so far whose items were not all recorded (lost, or merged after a lost end).
  [[nodiscard]] std::uint64_t incomplete_cycles() const noexcept { return incomplete_; }
  [[nodiscard]] std::int64_t first_incomplete_wake_ns() const noexcept { return first_incomplete_wake_; }
  // The link state of `transport` in this cycle, as recorded (version 1: always up).
  [[nodiscard]] LinkState link_state(std::size_t transport) const noexcept {
    return transport < links_.size() ? links_[transport] : LinkState::up;
  }
  // The items of `transport` in this cycle (loaded by next_cycle()).
  [[nodiscard]] std::span<const CanFrame> can(std::size_t transport) const noexcept;
  [[nodiscard]] std::span<const HidReport> hid(std::size_t transport) const noexcept;
  [[nodiscard]] std::span<const GpioEdge> gpio(std::size_t transport) const noexcept;

  // Transports that hand out this cycle's items of one recorded transport (for the sources).
  [[nodiscard]] std::unique_ptr<CanTransport> can_transport(std::size_t transport);
  [[nodiscard]] std::unique_ptr<HidTransport> hid_transport(std::size_t transport);
  [[nodiscard]] std::unique_ptr<GpioTransport> gpio_transport(std::size_t transport);

  struct LineReader;

 private:
  Replay() = default;
  RecordingMeta meta_;
  std::filesystem::path dir_;
  std::unique_ptr<LineReader> cycles_r_, can_r_, hid_r_, gpio_r_, links_r_;
  CycleLine cycle_;
  std::uint64_t cycles_read_ = 0, incomplete_ = 0;
  std::int64_t first_incomplete_wake_ = 0;
  std::vector<LinkState> links_;
  std::optional<LinkLine> next_link_;  // read ahead: the first link line of a later cycle
  std::vector<std::vector<CanFrame>> can_;
  std::vector<std::vector<HidReport>> hid_;
  std::vector<std::vector<GpioEdge>> gpio_;
  std::vector<std::size_t> taken_;  // per transport: items handed out this cycle
  friend struct ReplayCan;
  friend struct ReplayHid;
  friend struct ReplayGpio;
};

}  // namespace osteon
