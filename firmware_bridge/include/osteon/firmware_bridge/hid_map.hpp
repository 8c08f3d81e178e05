#pragma once
// HID input reports -> Readings through a report map (TOML, `osteon-hid-map/1`, documented in
// docs/protocol.md, "HID report map"). Load time may allocate and fail; decode() is noexcept,
// never allocates, never reads past the report's length, O(fields of one report).
#include <osteon/drivers/transport.hpp>
#include <osteon/firmware_bridge/bits.hpp>
#include <osteon/firmware_bridge/integrity.hpp>
#include <osteon/rt_core/error.hpp>
#include <osteon/rt_core/step.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

struct HidField {
  std::string name;
  BitField field;            // bit offset from the start of the report (byte 0 = the report id
                             // for numbered reports); "little": Intel numbering, "big": byte aligned
  double scale = 1.0;        // value = raw * scale + offset
  double offset = 0.0;
  int channel = -1;          // Reading::channel; -1: not bound (status, counter, CRC fields)
  bool raw = false;          // true: the raw integer instead of raw * scale + offset
  int fault_field = -1;      // index of a field of the same report: nonzero -> kReadingFault
};

struct HidReportDef {
  std::uint8_t id = 0;       // 0: unnumbered reports (then the map has exactly one report)
  std::uint16_t length = 0;  // bytes the report needs (incl. the id byte); shorter reports are counted
  std::vector<HidField> fields;
  int counter_field = -1;    // index of a 4-bit rolling counter field, or -1
  int crc_field = -1;        // index of an 8-bit byte-aligned CRC-8 field, or -1
  std::uint16_t crc_from_byte = 0;  // the CRC covers bytes [crc_from_byte, CRC's byte)
  int line = 0;
};

struct HidReportMap {
  std::string source;
  std::vector<HidReportDef> reports;
};

// Errors: "<source>:<line>: report 1: field 'joint': key 'bit_size': ..."
[[nodiscard]] Result<HidReportMap> parse_hid_map(std::string_view text, const std::string& source);
[[nodiscard]] Result<HidReportMap> load_hid_map(const std::filesystem::path& path);

struct HidDecoderCounters {
  std::uint64_t reports = 0;        // every report handed to decode
  std::uint64_t decoded = 0;        // reports whose values were used
  std::uint64_t unknown_report = 0; // report id not in the map (or an empty report)
  std::uint64_t short_reports = 0;  // shorter than the map's length for the id: ignored
  std::uint64_t output_full = 0;
  IntegrityCounters integrity;
};

class HidDecoder {
 public:
  explicit HidDecoder(HidReportMap map);

  // noexcept, no allocation, O(fields of the report). Readings carry t_ns = report.t_ns.
  std::size_t decode(const HidReport& report, std::span<Reading> out) noexcept;

  [[nodiscard]] const HidDecoderCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const HidReportMap& map() const noexcept { return map_; }
  // Every report's rolling counter starts anew (a link back from an outage). noexcept.
  void reset_streams() noexcept {
    for (auto& s : streams_) s.reset();
  }

 private:
  HidReportMap map_;
  std::array<std::int16_t, 256> by_id_{};  // report id -> index in map_.reports, -1 none
  std::vector<RollingCounter> streams_;    // per report
  HidDecoderCounters counters_;
};

}  // namespace osteon
