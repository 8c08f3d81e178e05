#include <osteon/firmware_bridge/crc8.hpp>
#include <osteon/firmware_bridge/hid_map.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {
namespace {

struct Where {
  const std::string& source;
  std::string what;  // "report 1: field 'joint'"
  [[nodiscard]] std::unexpected<Error> err(const toml::node* n, std::string_view key, std::string_view msg) const {
    const auto line = n != nullptr ? n->source().begin.line : 0u;
    if (key.empty()) return fail(ErrorKind::invalid, fmt::format("{}:{}: {}: {}", source, line, what, msg));
    return fail(ErrorKind::invalid, fmt::format("{}:{}: {}: key '{}': {}", source, line, what, key, msg));
  }
};

Result<std::int64_t> integer(const toml::table& t, std::string_view key, std::int64_t def, std::int64_t lo,
                             std::int64_t hi, const Where& w, bool required = false) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return w.err(&t, key, "missing");
    return def;
  }
  const auto v = n->value_exact<std::int64_t>();
  if (!v) return w.err(n, key, "must be an integer");
  if (*v < lo || *v > hi) return w.err(n, key, fmt::format("{} is outside {}..{}", *v, lo, hi));
  return *v;
}
Result<double> number(const toml::table& t, std::string_view key, double def, const Where& w) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return def;
  const auto v = n->value<double>();
  if (!v || !std::isfinite(*v)) return w.err(n, key, "must be a finite number");
  return *v;
}
Result<bool> boolean(const toml::table& t, std::string_view key, bool def, const Where& w) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return def;
  const auto v = n->value_exact<bool>();
  if (!v) return w.err(n, key, "must be true or false");
  return *v;
}
Result<std::string> string(const toml::table& t, std::string_view key, std::string_view def, const Where& w,
                           bool required = false) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return w.err(&t, key, "missing");
    return std::string(def);
  }
  const auto v = n->value_exact<std::string>();
  if (!v) return w.err(n, key, "must be a string");
  return *v;
}

// Fields per report after `count` expansion (a 64-byte report has 512 bits): bounds the load
// time (names are checked for duplicates pairwise) and decode()'s per-report work.
constexpr std::size_t kMaxFieldsPerReport = 1024;
constexpr std::string_view kReportKeys[] = {"id", "length", "fields", "counter_field", "crc_field", "crc_from_byte"};
constexpr std::string_view kFieldKeys[] = {"name", "bit_offset", "bit_size", "signed", "byte_order", "scale", "offset",
                                           "channel", "raw", "fault_field", "count", "stride"};

template <std::size_t N>
std::expected<void, Error> known_keys(const toml::table& t, const std::string_view (&keys)[N], const Where& w) {
  for (const auto& [k, v] : t) {
    if (std::find(std::begin(keys), std::end(keys), k.str()) == std::end(keys)) return w.err(&v, k.str(), "unknown key");
  }
  return {};
}

struct PendingFault {
  std::size_t field;
  std::string name;
  const toml::node* node;
};

Result<HidReportDef> parse_report(const toml::table& t, std::size_t index, const std::string& src) {
  HidReportDef r;
  r.line = static_cast<int>(t.source().begin.line);
  Where w{src, fmt::format("reports[{}]", index)};
  auto id = integer(t, "id", 0, 0, 255, w, true);
  if (!id) return std::unexpected(id.error());
  r.id = static_cast<std::uint8_t>(*id);
  w.what = fmt::format("report {}", r.id);
  if (auto k = known_keys(t, kReportKeys, w); !k) return std::unexpected(k.error());
  auto length = integer(t, "length", 0, 1, 64, w, true);
  if (!length) return std::unexpected(length.error());
  r.length = static_cast<std::uint16_t>(*length);
  const toml::node* fn = t.get("fields");
  const toml::array* fa = fn != nullptr ? fn->as_array() : nullptr;
  if (fa == nullptr) return w.err(fn != nullptr ? fn : &t, "fields", "must be an array of tables ([[reports.fields]])");
  std::vector<PendingFault> faults;
  for (std::size_t i = 0; i < fa->size(); ++i) {
    const toml::table* ft = (*fa)[i].as_table();
    Where fw{src, fmt::format("report {}: fields[{}]", r.id, i)};
    if (ft == nullptr) return fw.err(&(*fa)[i], "", "must be a table");
    auto name = string(*ft, "name", "", fw, true);
    if (!name) return std::unexpected(name.error());
    fw.what = fmt::format("report {}: field '{}'", r.id, *name);
    if (auto k = known_keys(*ft, kFieldKeys, fw); !k) return std::unexpected(k.error());
    auto offset_bits = integer(*ft, "bit_offset", 0, 0, 511, fw, true);
    auto size = integer(*ft, "bit_size", 0, 1, 64, fw, true);
    auto is_signed = boolean(*ft, "signed", false, fw);
    auto order = string(*ft, "byte_order", "little", fw);
    auto scale = number(*ft, "scale", 1.0, fw);
    auto off = number(*ft, "offset", 0.0, fw);
    auto channel = integer(*ft, "channel", -1, -1, 65535, fw);
    auto raw = boolean(*ft, "raw", false, fw);
    auto fault = string(*ft, "fault_field", "", fw);
    auto count = integer(*ft, "count", 1, 1, 512, fw);
    auto stride = integer(*ft, "stride", 0, 0, 512, fw, count && *count > 1);
    for (const auto* e : {&offset_bits, &size, &channel, &count, &stride})
      if (!*e) return std::unexpected(e->error());
    if (!is_signed) return std::unexpected(is_signed.error());
    if (!order) return std::unexpected(order.error());
    if (!scale) return std::unexpected(scale.error());
    if (!off) return std::unexpected(off.error());
    if (!raw) return std::unexpected(raw.error());
    if (!fault) return std::unexpected(fault.error());
    if (*order != "little" && *order != "big") return fw.err(ft->get("byte_order"), "byte_order", "must be \"little\" or \"big\"");
    const bool big = *order == "big";
    if (big && (*offset_bits % 8 != 0 || *size % 8 != 0))
      return fw.err(ft->get("bit_offset"), "bit_offset", "a big-endian field must start on a byte and be whole bytes");
    if (r.fields.size() + static_cast<std::size_t>(*count) > kMaxFieldsPerReport)
      return fw.err(ft->get("count") != nullptr ? ft->get("count") : ft, "count",
                    fmt::format("more than {} fields in one report", kMaxFieldsPerReport));
    for (std::int64_t k = 0; k < *count; ++k) {
      const std::int64_t at = *offset_bits + k * *stride;
      HidField f;
      f.name = *count > 1 ? fmt::format("{}{}", *name, k) : *name;
      // Big endian, byte aligned: Motorola numbering, MSB = bit 7 of the first byte.
      auto bf = make_bit_field(static_cast<std::uint32_t>(big ? at + 7 : at), static_cast<std::uint32_t>(*size), big, *is_signed);
      if (!bf || bf->end_byte > r.length)
        return fw.err(ft->get("bit_offset"), "bit_offset", fmt::format("field '{}' (bits {}..{}) does not fit in the report's {} bytes", f.name, at, at + *size - 1, r.length));
      f.field = *bf;
      f.scale = *scale;
      f.offset = *off;
      f.channel = *channel < 0 ? -1 : static_cast<int>(*channel + k);
      if (f.channel > 65535) return fw.err(ft->get("channel"), "channel", "channel index beyond 65535");
      f.raw = *raw;
      for (const auto& g : r.fields)
        if (g.name == f.name) return fw.err(ft, "name", fmt::format("field name '{}' used twice", f.name));
      if (!fault->empty()) faults.push_back({r.fields.size(), *count > 1 ? fmt::format("{}{}", *fault, k) : *fault, ft->get("fault_field")});
      r.fields.push_back(std::move(f));
    }
  }
  const auto find = [&](std::string_view n) -> int {
    for (std::size_t i = 0; i < r.fields.size(); ++i)
      if (r.fields[i].name == n) return static_cast<int>(i);
    return -1;
  };
  for (const auto& pf : faults) {
    const int i = find(pf.name);
    if (i < 0) return w.err(pf.node, "fault_field", fmt::format("no field '{}' in the report", pf.name));
    r.fields[pf.field].fault_field = i;
  }
  auto counter = string(t, "counter_field", "", w);
  auto crc = string(t, "crc_field", "", w);
  auto from = integer(t, "crc_from_byte", 0, 0, 63, w);
  if (!counter) return std::unexpected(counter.error());
  if (!crc) return std::unexpected(crc.error());
  if (!from) return std::unexpected(from.error());
  if (counter->empty() != crc->empty()) return w.err(&t, counter->empty() ? "counter_field" : "crc_field", "counter_field and crc_field go together");
  if (!counter->empty()) {
    r.counter_field = find(*counter);
    r.crc_field = find(*crc);
    if (r.counter_field < 0) return w.err(t.get("counter_field"), "counter_field", fmt::format("no field '{}'", *counter));
    if (r.crc_field < 0) return w.err(t.get("crc_field"), "crc_field", fmt::format("no field '{}'", *crc));
    const BitField& cf = r.fields[static_cast<std::size_t>(r.counter_field)].field;
    const BitField& rf = r.fields[static_cast<std::size_t>(r.crc_field)].field;
    if (cf.length != 4) return w.err(t.get("counter_field"), "counter_field", "the rolling counter must be 4 bits");
    if (rf.length != 8 || rf.motorola || rf.start % 8 != 0) return w.err(t.get("crc_field"), "crc_field", "the CRC-8 must be 8 bits and byte aligned");
    r.crc_from_byte = static_cast<std::uint16_t>(*from);
    if (r.crc_from_byte > rf.start / 8) return w.err(t.get("crc_from_byte"), "crc_from_byte", "is after the CRC's byte");
  }
  return r;
}

}  // namespace

Result<HidReportMap> parse_hid_map(std::string_view text, const std::string& source) {
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  HidReportMap map;
  map.source = source;
  const Where w{source, "report map"};
  auto format = string(doc, "format", "", w, true);
  if (!format) return std::unexpected(format.error());
  if (*format != "osteon-hid-map/1") return w.err(doc.get("format"), "format", fmt::format("'{}' is not osteon-hid-map/1", *format));
  const toml::node* rn = doc.get("reports");
  const toml::array* ra = rn != nullptr ? rn->as_array() : nullptr;
  if (ra == nullptr) return w.err(rn != nullptr ? rn : &doc, "reports", "must be an array of tables ([[reports]])");
  for (std::size_t i = 0; i < ra->size(); ++i) {
    const toml::table* t = (*ra)[i].as_table();
    if (t == nullptr) return w.err(&(*ra)[i], "reports", fmt::format("reports[{}] must be a table", i));
    auto r = parse_report(*t, i, source);
    if (!r) return std::unexpected(r.error());
    for (const auto& o : map.reports)
      if (o.id == r->id) return fail(ErrorKind::invalid, fmt::format("{}:{}: report {}: id already used at line {}", source, r->line, r->id, o.line));
    map.reports.push_back(std::move(*r));
  }
  if (map.reports.empty()) return w.err(rn, "reports", "no reports");
  for (const auto& r : map.reports)
    if (r.id == 0 && map.reports.size() > 1)
      return fail(ErrorKind::invalid, fmt::format("{}:{}: report 0 (unnumbered) must be the map's only report", source, r.line));
  return map;
}

Result<HidReportMap> load_hid_map(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot open", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_hid_map(ss.str(), path.string());
}

HidDecoder::HidDecoder(HidReportMap map) : map_(std::move(map)), streams_(map_.reports.size()) {
  by_id_.fill(-1);
  for (std::size_t i = 0; i < map_.reports.size(); ++i) by_id_[map_.reports[i].id] = static_cast<std::int16_t>(i);
}

std::size_t HidDecoder::decode(const HidReport& report, std::span<Reading> out) noexcept {
  ++counters_.reports;
  const std::size_t len = std::min<std::size_t>(report.len, sizeof(report.data));
  if (len == 0 || map_.reports.empty()) {
    ++counters_.unknown_report;
    return 0;
  }
  const std::int16_t idx = map_.reports.front().id == 0 ? 0 : by_id_[report.data[0]];
  if (idx < 0) {
    ++counters_.unknown_report;
    return 0;
  }
  const HidReportDef& r = map_.reports[static_cast<std::size_t>(idx)];
  if (len < r.length) {
    ++counters_.short_reports;
    return 0;
  }
  const std::span<const std::uint8_t> data(report.data, len);
  if (r.crc_field >= 0) {
    const BitField& cf = r.fields[static_cast<std::size_t>(r.crc_field)].field;
    const std::size_t crc_byte = cf.start / 8u;
    const bool ok = crc8_sae_j1850(data.subspan(r.crc_from_byte, crc_byte - r.crc_from_byte)) == data[crc_byte];
    const auto counter = static_cast<std::uint8_t>(extract_bits(data, r.fields[static_cast<std::size_t>(r.counter_field)].field));
    if (streams_[static_cast<std::size_t>(idx)].check(counter, ok, counters_.integrity) != FrameVerdict::accepted) return 0;
  }
  ++counters_.decoded;
  std::size_t n = 0;
  for (const HidField& f : r.fields) {
    if (f.channel < 0) continue;
    if (n == out.size()) {
      ++counters_.output_full;
      continue;
    }
    const double raw = field_value(extract_bits(data, f.field), f.field);
    std::uint8_t flags = 0;
    if (f.fault_field >= 0 && extract_bits(data, r.fields[static_cast<std::size_t>(f.fault_field)].field) != 0) flags = kReadingFault;
    out[n++] = Reading{static_cast<std::uint16_t>(f.channel), flags, f.raw ? raw : raw * f.scale + f.offset, report.t_ns};
  }
  return n;
}

}  // namespace osteon
