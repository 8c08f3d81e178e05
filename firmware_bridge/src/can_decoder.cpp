#include <osteon/firmware_bridge/can_decoder.hpp>
#include <osteon/firmware_bridge/crc8.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace osteon {
namespace {

struct Found {
  const DbcMessage* message = nullptr;
  const DbcSignal* signal = nullptr;
};

Result<Found> find_signal(const Dbc& dbc, std::string_view spec, std::string_view what) {
  const auto dot = spec.find('.');
  if (dot != std::string_view::npos) {
    const DbcMessage* m = dbc.message(spec.substr(0, dot));
    if (m == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: {} '{}': no message '{}'", dbc.source, what, spec, spec.substr(0, dot)));
    const DbcSignal* s = m->signal(spec.substr(dot + 1));
    if (s == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: {} '{}': message '{}' has no signal '{}'", dbc.source, what, spec, m->name, spec.substr(dot + 1)));
    return Found{m, s};
  }
  Found f;
  for (const auto& m : dbc.messages) {
    if (const DbcSignal* s = m.signal(spec)) {
      if (f.message != nullptr)
        return fail(ErrorKind::invalid, fmt::format("{}: {} '{}': ambiguous, in messages '{}' and '{}' (write MESSAGE.SIGNAL)", dbc.source, what, spec, f.message->name, m.name));
      f = {&m, s};
    }
  }
  if (f.message == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: {} '{}': no such signal", dbc.source, what, spec));
  return f;
}

}  // namespace

Result<CanDecoder> CanDecoder::create(const Dbc& dbc, const CanDecoderConfig& config) {
  CanDecoder d;
  // Bindings grouped by message, in message id order.
  std::vector<std::pair<const DbcMessage*, Output>> bound;
  for (const auto& b : config.bindings) {
    auto f = find_signal(dbc, b.signal, "binding");
    if (!f) return std::unexpected(f.error());
    const DbcSignal& s = *f->signal;
    Output o;
    o.field = s.field;
    o.factor = s.factor;
    o.offset = s.offset;
    o.minimum = s.minimum;
    o.maximum = s.maximum;
    o.check_range = s.minimum < s.maximum;
    o.tolerance = 1e-9 * std::max({1.0, std::abs(s.minimum), std::abs(s.maximum)});
    o.channel = b.channel;
    o.raw = b.raw;
    o.mux_value = s.mux == MuxRole::multiplexed ? static_cast<std::int64_t>(s.mux_value) : -1;
    if (!b.fault_signal.empty()) {
      const DbcSignal* fs = f->message->signal(b.fault_signal);
      if (fs == nullptr)
        return fail(ErrorKind::invalid, fmt::format("{}: binding '{}': fault signal '{}' is not in message '{}'", dbc.source, b.signal, b.fault_signal, f->message->name));
      o.fault = fs->field;
    }
    bound.emplace_back(f->message, o);
  }
  for (const auto& m : dbc.messages) {
    Message msg;
    msg.key = can_key(m.id);
    for (const auto& s : m.signals) {
      msg.min_len = std::max(msg.min_len, s.field.end_byte);
      if (s.mux == MuxRole::multiplexor) msg.mux = s.field;
    }
    const DbcSignal* counter = config.counter_signal.empty() ? nullptr : m.signal(config.counter_signal);
    const DbcSignal* crc = config.crc_signal.empty() ? nullptr : m.signal(config.crc_signal);
    if (counter != nullptr && crc != nullptr) {
      if (counter->field.length != 4)
        return fail(ErrorKind::invalid, fmt::format("{}:{}: message '{}': signal '{}': a rolling counter must be 4 bits", dbc.source, counter->line, m.name, counter->name));
      if (crc->field.length != 8 || crc->field.start % 8 != 0 || crc->field.motorola)
        return fail(ErrorKind::invalid, fmt::format("{}:{}: message '{}': signal '{}': a CRC-8 must be 8 bits, byte aligned, Intel", dbc.source, crc->line, m.name, crc->name));
      msg.counter = counter->field;
      msg.crc_byte = static_cast<std::uint8_t>(crc->field.start / 8);
      msg.has_crc = true;
    }
    msg.first = static_cast<std::uint32_t>(d.outputs_.size());
    for (const auto& [bm, o] : bound)
      if (bm == &m) d.outputs_.push_back(o);
    msg.count = static_cast<std::uint32_t>(d.outputs_.size()) - msg.first;
    d.messages_.push_back(msg);
  }
  std::sort(d.messages_.begin(), d.messages_.end(), [](const Message& a, const Message& b) { return a.key < b.key; });
  return d;
}

std::size_t CanDecoder::decode(const CanFrame& frame, std::span<Reading> out) noexcept {
  ++counters_.frames;
  if ((frame.id & (kCanRtrFlag | kCanErrFlag)) != 0) {
    ++counters_.not_data;
    return 0;
  }
  const std::uint32_t key = can_key(frame.id);
  const auto it = std::lower_bound(messages_.begin(), messages_.end(), key,
                                   [](const Message& m, std::uint32_t k) { return m.key < k; });
  if (it == messages_.end() || it->key != key) {
    ++counters_.unknown_id;
    return 0;
  }
  Message& m = *it;
  const std::size_t len = std::min<std::size_t>(frame.len, sizeof(frame.data));
  if (len < m.min_len) {
    ++counters_.short_frames;
    return 0;
  }
  const std::span<const std::uint8_t> data(frame.data, len);
  if (m.has_crc) {
    const bool crc_ok = crc8_sae_j1850(data.first(m.crc_byte)) == data[m.crc_byte];
    const auto counter = static_cast<std::uint8_t>(extract_bits(data, m.counter));
    if (m.stream.check(counter, crc_ok, counters_.integrity) != FrameVerdict::accepted) return 0;
  }
  ++counters_.decoded;
  const std::int64_t mux = m.mux.length != 0 ? static_cast<std::int64_t>(extract_bits(data, m.mux)) : -1;
  std::size_t n = 0;
  for (std::uint32_t i = m.first; i < m.first + m.count; ++i) {
    const Output& o = outputs_[i];
    if (o.mux_value >= 0 && o.mux_value != mux) continue;
    if (n == out.size()) {
      ++counters_.output_full;
      continue;
    }
    const double raw = field_value(extract_bits(data, o.field), o.field);
    const double phys = raw * o.factor + o.offset;
    std::uint8_t flags = 0;
    if (o.check_range && (phys < o.minimum - o.tolerance || phys > o.maximum + o.tolerance)) {
      flags |= kReadingFault;
      ++counters_.out_of_range;
    }
    if (o.fault.length != 0 && extract_bits(data, o.fault) != 0) flags |= kReadingFault;
    out[n++] = Reading{o.channel, flags, o.raw ? raw : phys, frame.t_ns};
  }
  return n;
}

}  // namespace osteon
