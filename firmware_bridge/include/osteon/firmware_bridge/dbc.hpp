#pragma once
// A CAN signal database (Vector DBC), load time: messages (BO_) and their signals (SG_). Every
// other section (VERSION, NS_, BS_, BU_, CM_, BA_DEF_, BA_, VAL_, VAL_TABLE_, SIG_GROUP_, ...)
// is skipped; statements ending in ';' may span lines (comments with newlines in their string).
// Not supported (skipped): SIG_VALTYPE_ float signals are decoded as integers, extended
// multiplexing (SG_MUL_VAL_) and nested multiplexors (`m2M` counts as multiplexed by 2).
#include <osteon/firmware_bridge/bits.hpp>
#include <osteon/rt_core/error.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

inline constexpr std::uint32_t kCanEffFlag = 0x80000000u;  // as in DBC ids and Linux can_id
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000u;
inline constexpr std::uint32_t kCanErrFlag = 0x20000000u;
inline constexpr std::uint32_t kCanSffMask = 0x000007FFu;
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFu;

enum class MuxRole : std::uint8_t { none, multiplexor, multiplexed };

struct DbcSignal {
  std::string name;
  MuxRole mux = MuxRole::none;
  std::uint32_t mux_value = 0;   // for multiplexed signals: decoded when the multiplexor equals it
  BitField field;                // start, length, byte order, signedness
  double factor = 1.0;           // physical = raw * factor + offset
  double offset = 0.0;
  double minimum = 0.0;          // [min|max]; a range check only when min < max
  double maximum = 0.0;
  std::string unit;
  std::vector<std::string> receivers;
  int line = 0;                  // in the source, for messages
};

struct DbcMessage {
  std::uint32_t id = 0;          // as written in the DBC: extended ids have bit 31 set (kCanEffFlag)
  std::string name;
  std::uint8_t dlc = 0;          // payload bytes (0..8, CAN FD up to 64)
  std::string transmitter;
  std::vector<DbcSignal> signals;
  int line = 0;

  [[nodiscard]] bool extended() const noexcept { return (id & kCanEffFlag) != 0; }
  [[nodiscard]] const DbcSignal* signal(std::string_view n) const noexcept;
};

struct Dbc {
  std::string source;
  std::vector<DbcMessage> messages;  // file order

  [[nodiscard]] const DbcMessage* message(std::string_view name) const noexcept;
  [[nodiscard]] const DbcMessage* message_by_id(std::uint32_t dbc_id) const noexcept;
};

// The key a frame id and a DBC id share: 11-bit ids as is, 29-bit ids | kCanEffFlag.
[[nodiscard]] constexpr std::uint32_t can_key(std::uint32_t id) noexcept {
  return (id & kCanEffFlag) != 0 ? (kCanEffFlag | (id & kCanEffMask)) : (id & kCanSffMask);
}

// Errors: "<source>:<line>: message 'M': signal 'S': ..." (ErrorKind::parse for syntax,
// ErrorKind::invalid for e.g. a signal beyond the message's length or a duplicate id).
[[nodiscard]] Result<Dbc> parse_dbc(std::string_view text, const std::string& source);
[[nodiscard]] Result<Dbc> load_dbc(const std::filesystem::path& path);

}  // namespace osteon
