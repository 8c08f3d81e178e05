#pragma once
// CAN frames -> Readings through a DBC and a signal -> channel binding. Built once at load time
// (may allocate, may fail); decode() is noexcept, never allocates, never throws, and its time is
// bounded by the number of bound signals of one message (lookup: binary search over the sorted
// message ids).
#include <osteon/drivers/transport.hpp>
#include <osteon/firmware_bridge/dbc.hpp>
#include <osteon/firmware_bridge/integrity.hpp>
#include <osteon/rt_core/step.hpp>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace osteon {

struct CanSignalBinding {
  std::string signal;         // "MESSAGE.SIGNAL", or "SIGNAL" when the name is unique in the DBC
  std::uint16_t channel = 0;  // Reading::channel
  bool raw = false;           // true: the raw integer (sign-extended) instead of raw*factor+offset
  std::string fault_signal;   // optional, a signal of the same message: nonzero -> kReadingFault
};

struct CanDecoderConfig {
  std::vector<CanSignalBinding> bindings;
  // Integrity (integrity.hpp), for every message that has both signals: the CRC signal must be
  // 8 bits, byte aligned, and covers the bytes before it (CRC-8/SAE-J1850); the counter 4 bits.
  std::string counter_signal;  // e.g. "RollingCounter"; empty: no counter check
  std::string crc_signal;      // e.g. "Crc"; empty: no CRC check
};

struct CanDecoderCounters {
  std::uint64_t frames = 0;          // every frame handed to decode
  std::uint64_t decoded = 0;         // frames of a known message whose values were used
  std::uint64_t unknown_id = 0;      // ids not in the DBC: ignored
  std::uint64_t short_frames = 0;    // shorter than the message's signals need: ignored
  std::uint64_t not_data = 0;        // remote-request and error frames: ignored
  std::uint64_t out_of_range = 0;    // readings flagged kReadingFault for [min|max]
  std::uint64_t output_full = 0;     // readings that did not fit in the output span
  IntegrityCounters integrity;       // repeated / skipped / corrupted (reference protocol)
};

class CanDecoder {
 public:
  // Errors name the binding ("binding 'X': no such signal", "ambiguous: in messages A and B").
  [[nodiscard]] static Result<CanDecoder> create(const Dbc& dbc, const CanDecoderConfig& config);

  // Writes at most out.size() readings (t_ns = frame.t_ns) and returns how many. Multiplexed
  // signals only when their multiplexor matches; values outside [min|max] (when min < max)
  // carry kReadingFault. noexcept, no allocation, O(log messages + bound signals).
  std::size_t decode(const CanFrame& frame, std::span<Reading> out) noexcept;

  [[nodiscard]] const CanDecoderCounters& counters() const noexcept { return counters_; }
  void reset_counters() noexcept { counters_ = {}; }
  // Every message's rolling counter starts anew (its next frame is accepted as a first one):
  // for a link that comes back from an outage. noexcept, no allocation.
  void reset_streams() noexcept {
    for (auto& m : messages_) m.stream.reset();
  }
  [[nodiscard]] std::size_t message_count() const noexcept { return messages_.size(); }
  [[nodiscard]] std::size_t binding_count() const noexcept { return outputs_.size(); }

 private:
  struct Output {
    BitField field;
    BitField fault;             // length 0: none
    double factor = 1.0, offset = 0.0, minimum = 0.0, maximum = 0.0, tolerance = 0.0;
    std::int64_t mux_value = -1;  // -1: not multiplexed
    std::uint16_t channel = 0;
    bool raw = false;
    bool check_range = false;
  };
  struct Message {
    std::uint32_t key = 0;      // can_key()
    std::uint8_t min_len = 0;   // bytes the signals need
    BitField mux;               // length 0: none
    BitField counter;           // length 0: no counter
    std::uint8_t crc_byte = 0;  // with has_crc: the CRC's byte; covers bytes [0, crc_byte)
    bool has_crc = false;
    std::uint32_t first = 0, count = 0;  // outputs_[first, first + count)
    RollingCounter stream;
  };
  std::vector<Message> messages_;  // sorted by key
  std::vector<Output> outputs_;
  CanDecoderCounters counters_;
};

}  // namespace osteon
