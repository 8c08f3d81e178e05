#include <osteon/bridge/bridge.hpp>

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/drivers/gpio.hpp>
#include <osteon/drivers/hid.hpp>
#include <osteon/drivers/socketcan.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/rt_core/clock.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <arpa/inet.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {

std::string_view link_state_name(LinkState s) noexcept {
  switch (s) {
    case LinkState::up: return "up";
    case LinkState::error_warning: return "error_warning";
    case LinkState::error_passive: return "error_passive";
    case LinkState::bus_off: return "bus_off";
    case LinkState::down: return "down";
    case LinkState::closed: return "closed";
  }
  return "?";
}

namespace {

// The JSON osteon writes is built with nlohmann::json (names escaped); ordered_json keeps the
// fields in the order they are written here.
using Json = nlohmann::ordered_json;

// A source's stats object starts with its kind and link counters, then its decoders' counters,
// then (CAN, HID) the integrity counters.
Json link_json(std::string_view kind, const LinkCounters& c) {
  return Json{{"kind", kind}, {"received", c.received}, {"dropped", c.dropped}, {"errors", c.errors},
              {"reconnects", c.reconnects}};
}
// The work budget of a source and how often a receive stopped at it (README, "Work budgets").
void add_budget(Json& j, const LinkCounters& c, Json budget) {
  j["budget_stops"] = c.budget_stops;
  j["error_budget_stops"] = c.error_budget_stops;
  j["budget"] = std::move(budget);
}
void add_integrity(Json& j, const IntegrityCounters& c) {
  j["accepted"] = c.accepted;
  j["repeated"] = c.repeated;
  j["skipped"] = c.skipped;
  j["corrupted"] = c.corrupted;
  j["reordered"] = c.reordered;
  j["resyncs"] = c.resyncs;
}

// ---- sources ----

// A link out of service receives nothing of its stream: when it comes back, the rolling
// counters start anew (the outage's losses are the link's, not counted as skipped frames, and
// the first frame after it is not taken for a reordered one).
constexpr bool out_of_service(LinkState s) noexcept {
  return s == LinkState::bus_off || s == LinkState::down || s == LinkState::closed;
}

// Receives CAN frames at the recordings' (candump's) microsecond resolution, and records them.
std::size_t receive_can(CanTransport& t, std::span<CanFrame> frames, Recorder* rec, std::uint16_t index,
                        std::int64_t now) noexcept {
  t.advance(now);
  const std::size_t k = t.receive(frames);
  for (std::size_t i = 0; i < k; ++i) frames[i].t_ns = to_can_resolution(frames[i].t_ns);
  if (rec != nullptr) rec->can(index, frames.first(k));
  return k;
}

class CanSource final : public Source {
 public:
  CanSource(std::string what, std::unique_ptr<CanTransport> t, CanDecoder d, std::string interface,
            const CanBudget& budget = {})
      : what_(std::move(what)), t_(std::move(t)), d_(std::move(d)), interface_(std::move(interface)),
        budget_(budget), frames_(budget.frames) {}
  std::size_t poll(std::span<Reading> out, std::int64_t now) noexcept override {
    std::size_t n = 0;
    const std::size_t k = receive_can(*t_, frames_, recorder_, index_, now);
    const LinkState s = t_->state();
    if (out_of_service(last_state_) && !out_of_service(s)) d_.reset_streams();
    last_state_ = s;
    for (std::size_t i = 0; i < k; ++i) n += d_.decode(frames_[i], out.subspan(n));
    return n;
  }
  std::string describe() const override { return what_; }
  LinkState state() const noexcept override { return t_->state(); }
  LinkCounters counters() const noexcept override { return t_->counters(); }
  IntegrityCounters integrity() const noexcept override { return d_.counters().integrity; }
  RecordedTransport stream() const override { return {StreamKind::can, interface_}; }
  std::string stats_json() const override {
    const auto& c = d_.counters();
    Json j = link_json("can", t_->counters());
    add_budget(j, t_->counters(), Json{{"max_frames", budget_.frames}, {"max_error_frames", budget_.error_frames}});
    j["frames"] = c.frames;
    j["decoded"] = c.decoded;
    j["unknown_id"] = c.unknown_id;
    j["short_frames"] = c.short_frames;
    j["not_data"] = c.not_data;
    j["out_of_range"] = c.out_of_range;
    add_integrity(j, c.integrity);
    return j.dump(-1, ' ', false, Json::error_handler_t::replace);
  }

 private:
  std::string what_;
  std::unique_ptr<CanTransport> t_;
  CanDecoder d_;
  std::string interface_;
  CanBudget budget_;
  std::vector<CanFrame> frames_;  // budget_.frames: the most one cycle takes
  LinkState last_state_ = LinkState::up;
};

class HidSource final : public Source {
 public:
  // remap: the reference map's joint k -> remap[k] (empty: the map's channels as they are).
  HidSource(std::string what, std::unique_ptr<HidTransport> t, HidDecoder d, std::vector<std::uint16_t> remap,
            std::size_t max_reports = kDefaultMaxReports)
      : what_(std::move(what)), t_(std::move(t)), d_(std::move(d)), remap_(std::move(remap)), reports_(max_reports) {}
  std::size_t poll(std::span<Reading> out, std::int64_t now) noexcept override {
    std::size_t n = 0;
    t_->advance(now);
    const std::size_t k = t_->receive(reports_);
    const LinkState s = t_->state();
    if (out_of_service(last_state_) && !out_of_service(s)) d_.reset_streams();
    last_state_ = s;
    if (recorder_ != nullptr) recorder_->hid(index_, std::span<const HidReport>(reports_.data(), k));
    for (std::size_t i = 0; i < k; ++i) {
      const std::size_t got = d_.decode(reports_[i], out.subspan(n));
      if (remap_.empty()) {
        n += got;
        continue;
      }
      const std::size_t end = n + got;  // n grows below: the bound must not
      for (std::size_t j = n; j < end; ++j)  // keep the mapped joints, in place
        if (out[j].channel < remap_.size()) {
          out[n] = out[j];
          out[n].channel = remap_[out[j].channel];
          ++n;
        }
    }
    return n;
  }
  std::string describe() const override { return what_; }
  LinkState state() const noexcept override { return t_->state(); }
  LinkCounters counters() const noexcept override { return t_->counters(); }
  IntegrityCounters integrity() const noexcept override { return d_.counters().integrity; }
  RecordedTransport stream() const override { return {StreamKind::hid, what_}; }
  std::string stats_json() const override {
    const auto& c = d_.counters();
    Json j = link_json("hid", t_->counters());
    add_budget(j, t_->counters(), Json{{"max_reports", reports_.size()}});
    j["reports"] = c.reports;
    j["decoded"] = c.decoded;
    j["unknown_report"] = c.unknown_report;
    j["short_reports"] = c.short_reports;
    add_integrity(j, c.integrity);
    return j.dump(-1, ' ', false, Json::error_handler_t::replace);
  }

 private:
  std::string what_;
  std::unique_ptr<HidTransport> t_;
  HidDecoder d_;
  std::vector<std::uint16_t> remap_;
  std::vector<HidReport> reports_;  // max_reports: the most one cycle takes
  LinkState last_state_ = LinkState::up;
};

class GpioSource final : public Source {
 public:
  GpioSource(std::string what, std::unique_ptr<GpioTransport> t, std::vector<QuadratureDecoder> q,
             std::size_t max_edges = kDefaultMaxEdges)
      : what_(std::move(what)), t_(std::move(t)), q_(std::move(q)), edges_(max_edges) {}
  std::size_t poll(std::span<Reading> out, std::int64_t now) noexcept override {
    t_->advance(now);
    const std::size_t k = t_->receive(edges_);
    if (recorder_ != nullptr) recorder_->gpio(index_, std::span<const GpioEdge>(edges_.data(), k));
    // A lost chip (link down or closed) says nothing about where the encoders are: no reading,
    // so their channels go stale per the rig's policy until the chip is back.
    if (!link_receives(t_->state())) return 0;
    std::size_t n = 0;
    for (auto& d : q_) {
      d.on_edges(std::span<const GpioEdge>(edges_.data(), k));
      n += d.readings(out.subspan(n), now);
    }
    return n;
  }
  std::string describe() const override { return what_; }
  LinkState state() const noexcept override { return t_->state(); }
  LinkCounters counters() const noexcept override { return t_->counters(); }
  RecordedTransport stream() const override { return {StreamKind::gpio, what_}; }
  std::string stats_json() const override {
    Json enc = Json::array();
    for (const auto& d : q_) {
      const auto& c = d.counters();
      enc.push_back(Json{{"count", d.count()}, {"position", d.position()}, {"homed", d.homed()},
                         {"index_count", d.index_count()}, {"edges", c.edges}, {"counted", c.counted},
                         {"illegal", c.illegal}, {"missed_edges", c.missed_edges}, {"index_pulses", c.index_pulses}});
    }
    Json j = link_json("gpio", t_->counters());
    add_budget(j, t_->counters(), Json{{"max_edges", edges_.size()}});
    j["misordered"] = t_->counters().misordered;
    j["encoders"] = std::move(enc);
    return j.dump(-1, ' ', false, Json::error_handler_t::replace);
  }

 private:
  std::string what_;
  std::unique_ptr<GpioTransport> t_;
  std::vector<QuadratureDecoder> q_;
  std::vector<GpioEdge> edges_;  // max_edges: the most one cycle takes
};

class Cia406Source final : public Source {
 public:
  Cia406Source(std::string what, std::unique_ptr<CanTransport> t, const std::vector<Cia406Config>& nodes,
               std::string interface, const CanBudget& budget)
      : what_(std::move(what)), t_(std::move(t)), interface_(std::move(interface)), budget_(budget),
        frames_(budget.frames) {
    for (const auto& n : nodes) d_.emplace_back(n);
  }
  std::size_t poll(std::span<Reading> out, std::int64_t now) noexcept override {
    const LinkState s = t_->state();
    if (s == LinkState::up && was_ != LinkState::up) start_all(now);  // the bus came up
    was_ = s;
    std::size_t n = 0;
    const std::size_t k = receive_can(*t_, frames_, recorder_, index_, now);
    for (std::size_t i = 0; i < k; ++i) {
      for (auto& d : d_) {
        const NmtState before = d.nmt_state();
        n += d.decode(frames_[i], out.subspan(n));
        const NmtState after = d.nmt_state();
        if (after != before && (after == NmtState::bootup || after == NmtState::pre_operational))
          (void)t_->post(nmt_start_frame(d.config().node_id, now));  // a node (re)booted: the link thread sends
      }
    }
    return n;
  }
  std::string describe() const override { return what_; }
  LinkState state() const noexcept override { return t_->state(); }
  LinkCounters counters() const noexcept override { return t_->counters(); }
  RecordedTransport stream() const override { return {StreamKind::can, interface_}; }
  std::string stats_json() const override {
    Json j = link_json("cia406", t_->counters());
    add_budget(j, t_->counters(), Json{{"max_frames", budget_.frames}, {"max_error_frames", budget_.error_frames}});
    j["sent"] = t_->counters().sent;  // NMT commands, sent by the link thread (added fields go last)
    j["send_failed"] = t_->counters().send_failed;
    return j.dump(-1, ' ', false, Json::error_handler_t::replace);
  }

 private:
  void start_all(std::int64_t now) noexcept {
    for (const auto& d : d_) (void)t_->post(nmt_start_frame(d.config().node_id, now));
  }
  std::string what_;
  std::unique_ptr<CanTransport> t_;
  std::string interface_;
  std::vector<Cia406Decoder> d_;
  LinkState was_ = LinkState::closed;
  CanBudget budget_;
  std::vector<CanFrame> frames_;  // budget_.frames
};

// The real drivers.
class DeviceTransports final : public TransportFactory {
 public:
  Result<std::unique_ptr<CanTransport>> can(std::size_t, const SocketCanOptions& o) override {
    auto t = open_socketcan(o);
    if (!t) return std::unexpected(t.error());
    return std::unique_ptr<CanTransport>(std::move(*t));
  }
  Result<std::unique_ptr<HidTransport>> hid(std::size_t, const HidOptions& o) override {
    auto t = open_hid(o);
    if (!t) return std::unexpected(t.error());
    return std::unique_ptr<HidTransport>(std::move(*t));
  }
  Result<std::unique_ptr<GpioTransport>> gpio(std::size_t, const GpioOptions& o) override {
    auto t = open_gpio(o);
    if (!t) return std::unexpected(t.error());
    return std::unique_ptr<GpioTransport>(std::move(*t));
  }
};

class ReplayTransports final : public TransportFactory {
 public:
  explicit ReplayTransports(Replay& r) : r_(r) {}
  Result<std::unique_ptr<CanTransport>> can(std::size_t i, const SocketCanOptions& o) override {
    if (auto ok = check(i, StreamKind::can, o.interface); !ok) return std::unexpected(ok.error());
    return r_.can_transport(i);
  }
  // The recorded frames of the mock mannequin's bus instead of the mannequin.
  Result<std::unique_ptr<CanTransport>> mock(std::size_t i, const MockMannequinSpec&) override {
    if (auto ok = check(i, StreamKind::can, "mock0"); !ok) return std::unexpected(ok.error());
    return r_.can_transport(i);
  }
  Result<std::unique_ptr<HidTransport>> hid(std::size_t i, const HidOptions&) override {
    if (auto ok = check(i, StreamKind::hid, {}); !ok) return std::unexpected(ok.error());
    return r_.hid_transport(i);
  }
  Result<std::unique_ptr<GpioTransport>> gpio(std::size_t i, const GpioOptions&) override {
    if (auto ok = check(i, StreamKind::gpio, {}); !ok) return std::unexpected(ok.error());
    return r_.gpio_transport(i);
  }

 private:
  Result<void> check(std::size_t i, StreamKind k, std::string_view iface) const {
    const auto& ts = r_.meta().transports;
    if (i >= ts.size())
      return fail(ErrorKind::invalid, fmt::format("transports[{}]: the recording has only {} transports", i, ts.size()));
    if (ts[i].kind != k)
      return fail(ErrorKind::invalid, fmt::format("transports[{}]: a {} transport in the config, but {} in the recording", i,
                                                  to_string(k), to_string(ts[i].kind)));
    if (k == StreamKind::can && ts[i].name != iface)
      return fail(ErrorKind::invalid, fmt::format("transports[{}]: interface '{}' in the config, but '{}' in the recording", i, iface,
                                                  ts[i].name));
    return {};
  }
  Replay& r_;
};

// ---- config ----

struct Ctx {
  const std::string& source;
  const std::filesystem::path& base;
  [[nodiscard]] Error error(const toml::node* n, std::string_view key, std::string_view msg) const {
    Error e{ErrorKind::invalid, {}};
    e.file = source;
    e.line = n != nullptr ? static_cast<std::size_t>(n->source().begin.line) : 0u;
    e.key = std::string(key);
    e.message = fmt::format("{}:{}: key '{}': {}", source, e.line, key, msg);
    return e;
  }
  [[nodiscard]] std::unexpected<Error> err(const toml::node* n, std::string_view key, std::string_view msg) const {
    return std::unexpected(error(n, key, msg));
  }
  [[nodiscard]] std::filesystem::path path(const std::string& p) const {
    return std::filesystem::path(p).is_absolute() ? std::filesystem::path(p) : base / p;
  }
};

std::string text_of(const std::filesystem::path& p, bool& ok) {
  std::ifstream in(p, std::ios::binary);
  ok = static_cast<bool>(in);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Result<std::vector<std::uint16_t>> joint_channels(const toml::table& t, const SkeletonModel& m, const Ctx& c,
                                                  std::string_view key) {
  std::vector<std::uint16_t> out;
  if (const toml::node* n = t.get("joints")) {
    const toml::array* a = n->as_array();
    if (a == nullptr) return c.err(n, fmt::format("{}.joints", key), "must be an array of channel names in protocol order");
    for (const auto& e : *a) {
      auto name = e.value<std::string>();
      if (!name) return c.err(&e, fmt::format("{}.joints", key), "entries must be channel names");
      auto ci = m.channel_index(*name);
      if (!ci) return c.err(&e, fmt::format("{}.joints", key), fmt::format("unknown channel '{}'", *name));
      out.push_back(static_cast<std::uint16_t>(*ci));
    }
  } else {
    for (std::size_t i = 0; i < std::min<std::size_t>(m.channel_count, kRefMaxJoints); ++i) out.push_back(static_cast<std::uint16_t>(i));
  }
  if (out.size() > kRefMaxJoints) return c.err(t.get("joints"), fmt::format("{}.joints", key), "the reference protocol carries at most 32 joints");
  return out;
}

// Reference protocol decoder config for joints mapped to arbitrary channels.
CanDecoderConfig reference_config(const std::vector<std::uint16_t>& channels, bool fd) {
  CanDecoderConfig cfg = reference_can_config(channels.size(), 0, fd);
  for (auto& b : cfg.bindings) b.channel = channels[b.channel];
  return cfg;
}

// A work budget key of a transport table (README, "Work budgets"): an integer lo..hi, or `def`.
Result<std::size_t> budget_key(const toml::table& t, std::string_view name, std::size_t def, std::size_t lo,
                               std::size_t hi, const Ctx& c, const std::string& key) {
  const toml::node* n = t.get(name);
  if (n == nullptr) return def;
  const auto v = n->value<std::int64_t>();
  if (!n->is_integer() || !v || *v < static_cast<std::int64_t>(lo) || *v > static_cast<std::int64_t>(hi))
    return c.err(n, fmt::format("{}.{}", key, name), fmt::format("must be an integer {}..{} (per cycle)", lo, hi));
  return static_cast<std::size_t>(*v);
}

Result<CanBudget> can_budget(const toml::table& t, const Ctx& c, const std::string& key, bool socketcan) {
  CanBudget b;
  auto frames = budget_key(t, "max_frames", b.frames, 1, kMaxFramesLimit, c, key);
  if (!frames) return std::unexpected(frames.error());
  b.frames = *frames;
  if (!socketcan && t.get("max_error_frames") != nullptr)
    return c.err(t.get("max_error_frames"), key + ".max_error_frames",
                 "only a SocketCAN transport (kind = \"can\" or \"cia406\") has error frames");
  auto errors = budget_key(t, "max_error_frames", b.error_frames, 1, kMaxErrorFramesLimit, c, key);
  if (!errors) return std::unexpected(errors.error());
  b.error_frames = static_cast<std::uint32_t>(*errors);
  return b;
}

Result<std::unique_ptr<Source>> make_source(const toml::table& t, std::size_t index, const SkeletonModel& m,
                                            const Ctx& c, bool open, TransportFactory& tf) {
  const std::string key = fmt::format("transports[{}]", index);
  const auto kind = t["kind"].value<std::string>();
  if (!kind) return c.err(&t, key + ".kind", "missing: \"mock\", \"can\", \"hid\" or \"gpio\"");
  const bool fd = t["fd"].value_or(false);
  if (*kind == "mock" || *kind == "can") {
    auto budget = can_budget(t, c, key, *kind == "can");
    if (!budget) return std::unexpected(budget.error());
    const std::string protocol = t["protocol"].value_or(std::string("reference"));
    CanDecoderConfig cfg;
    std::string dbc_text;
    std::string dbc_name = "<reference dbc>";
    std::vector<std::uint16_t> channels;
    if (protocol == "reference") {
      auto ch = joint_channels(t, m, c, key);
      if (!ch) return std::unexpected(ch.error());
      channels = *ch;
      cfg = reference_config(channels, fd);
      dbc_text = std::string(reference_dbc_text());
    } else if (protocol == "dbc") {
      const auto file = t["dbc"].value<std::string>();
      if (!file) return c.err(&t, key + ".dbc", "missing (protocol = \"dbc\" needs a DBC file)");
      bool ok = false;
      dbc_text = text_of(c.path(*file), ok);
      dbc_name = c.path(*file).string();
      if (!ok) return fail(ErrorKind::io, fmt::format("{}: cannot read DBC", dbc_name));
      const toml::table* sig = t["signals"].as_table();
      if (sig == nullptr) return c.err(&t, key + ".signals", "missing: { \"SIGNAL\" = \"channel\", ... }");
      for (const auto& [s, node] : *sig) {
        auto ch = node.value<std::string>();
        auto ci = ch ? m.channel_index(*ch) : std::nullopt;
        if (!ci) return c.err(&node, key + ".signals." + std::string(s.str()), "must name a channel of the rig");
        cfg.bindings.push_back({std::string(s.str()), static_cast<std::uint16_t>(*ci), false, {}});
      }
      cfg.counter_signal = t["counter_signal"].value_or(std::string());
      cfg.crc_signal = t["crc_signal"].value_or(std::string());
    } else {
      return c.err(t.get("protocol"), key + ".protocol", "must be \"reference\" or \"dbc\"");
    }
    auto dbc = parse_dbc(dbc_text, dbc_name);
    if (!dbc) return std::unexpected(dbc.error());
    auto dec = CanDecoder::create(*dbc, cfg);
    if (!dec) return std::unexpected(dec.error());
    if (*kind == "mock") {
      if (protocol != "reference") return c.err(&t, key + ".protocol", "the mock mannequin speaks the reference protocol");
      MockMannequinSpec spec;
      spec.fd = fd;
      for (auto ch : channels) {
        const auto& cal = m.channels[ch];
        if (cal.kind != ChannelKind::absolute || cal.counts_per_rev != 4096.0)
          return c.err(&t, key, fmt::format("channel '{}': the reference protocol carries 12-bit absolute counts "
                                            "(kind = \"absolute\", counts_per_rev = 4096)", m.channel_names[ch]));
        spec.joints.push_back(m.channel_names[ch]);
        spec.zero_counts.push_back(cal.zero_offset);
        spec.directions.push_back(cal.direction);
      }
      if (auto kf = t["keyframes"].value<std::string>()) spec.keyframes = c.path(*kf);
      if (!open) return std::unique_ptr<Source>();
      auto tr = tf.mock(index, spec);
      if (!tr) return std::unexpected(tr.error());
      return std::unique_ptr<Source>(std::make_unique<CanSource>(
          fmt::format("mock mannequin ({} joints, reference protocol over an in-process {} bus)", spec.joints.size(),
                      fd ? "CAN FD" : "CAN"),
          std::move(*tr), std::move(*dec), "mock0", *budget));
    }
    const auto iface = t["interface"].value<std::string>();
    if (!iface) return c.err(&t, key + ".interface", "missing (e.g. \"can0\", \"vcan0\")");
    if (!open) return std::unique_ptr<Source>();
    SocketCanOptions so;
    so.interface = *iface;
    so.fd = fd;
    so.max_error_frames = budget->error_frames;
    auto tr = tf.can(index, so);
    if (!tr) return std::unexpected(tr.error());
    return std::unique_ptr<Source>(std::make_unique<CanSource>(fmt::format("SocketCAN {}{}", *iface, fd ? " (FD)" : ""),
                                                                std::move(*tr), std::move(*dec), *iface, *budget));
  }
  if (*kind == "hid") {
    auto max_reports = budget_key(t, "max_reports", kDefaultMaxReports, 1, kMaxReportsLimit, c, key);
    if (!max_reports) return std::unexpected(max_reports.error());
    std::string map_text(reference_hid_map_text());
    std::string map_name = "<reference hid map>";
    if (auto f = t["map"].value<std::string>()) {
      bool ok = false;
      map_text = text_of(c.path(*f), ok);
      map_name = c.path(*f).string();
      if (!ok) return fail(ErrorKind::io, fmt::format("{}: cannot read HID report map", map_name));
    }
    auto map = parse_hid_map(map_text, map_name);
    if (!map) return std::unexpected(map.error());
    std::vector<std::uint16_t> remap;
    if (t.get("joints") != nullptr) {
      auto ch = joint_channels(t, m, c, key);
      if (!ch) return std::unexpected(ch.error());
      remap = *ch;
    } else if (!t.get("map")) {  // the reference map's 32 joints, onto the rig's channels in order
      auto ch = joint_channels(t, m, c, key);
      if (!ch) return std::unexpected(ch.error());
      remap = *ch;
    }
    HidOptions ho;
    if (auto p = t["path"].value<std::string>()) {
      ho.path = *p;
    } else if (auto d = t["device"].value<std::string>()) {
      unsigned v = 0, p2 = 0;
      char serial[128] = {};
      const int got = std::sscanf(d->c_str(), "%x:%x:%127s", &v, &p2, serial);
      if (got < 2) return c.err(t.get("device"), key + ".device", "must be vendor:product[:serial] in hex");
      ho.vendor_id = static_cast<std::uint16_t>(v);
      ho.product_id = static_cast<std::uint16_t>(p2);
      if (got == 3) ho.serial = serial;
    } else {
      return c.err(&t, key + ".device", "missing (vendor:product[:serial], or path = \"/dev/hidrawN\")");
    }
    if (!open) return std::unique_ptr<Source>();
    auto tr = tf.hid(index, ho);
    if (!tr) return std::unexpected(tr.error());
    return std::unique_ptr<Source>(std::make_unique<HidSource>("HID " + (ho.path.empty() ? t["device"].value_or(std::string()) : ho.path),
                                                                std::move(*tr), HidDecoder(std::move(*map)), std::move(remap),
                                                                *max_reports));
  }
  if (*kind == "cia406") {
    auto budget = can_budget(t, c, key, true);
    if (!budget) return std::unexpected(budget.error());
    const auto iface = t["interface"].value<std::string>();
    if (!iface) return c.err(&t, key + ".interface", "missing (e.g. \"can0\")");
    const toml::array* nodes = t["nodes"].as_array();
    if (nodes == nullptr || nodes->empty())
      return c.err(&t, key + ".nodes", "missing: [{ node = 5, channel = \"knee_l\" }]");
    std::vector<Cia406Config> cfgs;
    for (const auto& e : *nodes) {
      const toml::table* et = e.as_table();
      const auto ch = et ? (*et)["channel"].value<std::string>() : std::nullopt;
      const auto ci = ch ? m.channel_index(*ch) : std::nullopt;
      if (!ci) return c.err(&e, key + ".nodes.channel", "must name a channel of the rig");
      const int node = (*et)["node"].value_or(0);
      if (node < 1 || node > 127) return c.err(&e, key + ".nodes.node", "must be a CANopen node id 1..127");
      Cia406Config cc;
      cc.node_id = static_cast<std::uint8_t>(node);
      cc.channel = static_cast<std::uint16_t>(*ci);
      cc.position_bytes = static_cast<std::uint8_t>((*et)["position_bytes"].value_or(4));
      cc.heartbeat_timeout_ns = static_cast<std::int64_t>((*et)["heartbeat_timeout_ms"].value_or(300.0) * 1e6);
      if (cc.position_bytes < 1 || cc.position_bytes > 8) return c.err(&e, key + ".nodes.position_bytes", "must be 1..8");
      cfgs.push_back(cc);
    }
    if (!open) return std::unique_ptr<Source>();
    SocketCanOptions so;
    so.interface = *iface;
    so.max_error_frames = budget->error_frames;
    auto tr = tf.can(index, so);
    if (!tr) return std::unexpected(tr.error());
    return make_cia406_source(fmt::format("CiA 406 encoders on {} ({} nodes)", *iface, cfgs.size()), std::move(*tr),
                              cfgs, *iface, *budget);
  }
  if (*kind == "gpio") {
    auto max_edges = budget_key(t, "max_edges", kDefaultMaxEdges, 1, kMaxEdgesLimit, c, key);
    if (!max_edges) return std::unexpected(max_edges.error());
    const auto chip = t["chip"].value<std::string>();
    if (!chip) return c.err(&t, key + ".chip", "missing (e.g. \"gpiochip0\")");
    const toml::array* enc = t["encoders"].as_array();
    if (enc == nullptr || enc->empty())
      return c.err(&t, key + ".encoders", "missing: [{ channel = \"...\", a = 0, b = 1, z = 2 }]");
    GpioOptions go;
    go.chip = *chip;
    std::vector<QuadratureDecoder> decoders;
    for (const auto& e : *enc) {
      const toml::table* et = e.as_table();
      const auto ch = et ? (*et)["channel"].value<std::string>() : std::nullopt;
      const auto ci = ch ? m.channel_index(*ch) : std::nullopt;
      if (!ci) return c.err(&e, key + ".encoders.channel", "must name a channel of the rig");
      QuadratureConfig qc;
      qc.channel = static_cast<std::uint16_t>(*ci);
      auto line = [&](const char* k, int def) -> int {
        const int off = (*et)[k].value_or(def);
        if (off < 0) return -1;
        go.lines.push_back({{}, off});
        return static_cast<int>(go.lines.size()) - 1;
      };
      qc.line_a = static_cast<std::uint16_t>(line("a", -1));
      qc.line_b = static_cast<std::uint16_t>(line("b", -1));
      qc.line_z = line("z", -1);
      if (go.lines.size() < 2) return c.err(&e, key + ".encoders", "needs line offsets a and b");
      decoders.emplace_back(qc);
    }
    if (!open) return std::unique_ptr<Source>();
    auto tr = tf.gpio(index, go);
    if (!tr) return std::unexpected(tr.error());
    return std::unique_ptr<Source>(
        std::make_unique<GpioSource>("GPIO " + *chip, std::move(*tr), std::move(decoders), *max_edges));
  }
  return c.err(t.get("kind"), key + ".kind", "must be \"mock\", \"can\", \"hid\", \"gpio\" or \"cia406\"");
}

}  // namespace

Result<std::unique_ptr<CanTransport>> TransportFactory::mock(std::size_t index, const MockMannequinSpec&) {
  return fail(ErrorKind::invalid,
              fmt::format("transports[{}]: kind = \"mock\" is the in-process mock mannequin: only `osteon demo`, `osteon run` "
                          "and the tests (osteon::hil_mocks' MockMannequinTransports) can simulate it",
                          index));
}

std::unique_ptr<TransportFactory> device_transports() { return std::make_unique<DeviceTransports>(); }

std::vector<std::filesystem::path> rig_search_dirs() {
  std::vector<std::filesystem::path> dirs;
#ifdef OSTEON_INSTALLED_EXAMPLES
  dirs.emplace_back(OSTEON_INSTALLED_EXAMPLES);
#endif
#ifdef OSTEON_SOURCE_EXAMPLES
  dirs.emplace_back(OSTEON_SOURCE_EXAMPLES);
#endif
  return dirs;
}

namespace {

Result<std::uint16_t> port_value(const toml::node* n, const Ctx& c, std::string_view key) {
  const auto v = n != nullptr ? n->value<std::int64_t>() : std::nullopt;
  if (!v || *v < 1 || *v > 65535) return c.err(n, key, "must be a port number 1..65535");
  return static_cast<std::uint16_t>(*v);
}

// [outputs.dds]: domain, partition, mannequin_id, world_frame, rate_hz, liveliness_ms (README,
// "DDS"); every error to `errors`. Parsed in every build (osteon check); run needs OSTEON_WITH_DDS.
void parse_dds_output(const toml::table& t, const Ctx& c, DdsFlags& d, std::vector<Error>& errors) {
  d.enabled = true;
  for (const auto& [k, v] : t) {
    const std::string key = "outputs.dds." + std::string(k.str());
    if (k == "domain") {
      const auto n = v.value<std::int64_t>();
      // DDS domain ids 0..232 (the RTPS port mapping's limit with the default port parameters).
      if (!v.is_integer() || !n || *n < 0 || *n > 232)
        errors.push_back(c.error(&v, key, "must be a DDS domain id 0..232"));
      else
        d.domain = static_cast<std::uint32_t>(*n);
    } else if (k == "partition" || k == "mannequin_id" || k == "world_frame") {
      const auto s = v.value<std::string>();
      std::string& out = k == "partition" ? d.partition : k == "mannequin_id" ? d.mannequin_id : d.world_frame;
      if (!v.is_string() || !s || s->empty())
        errors.push_back(c.error(&v, key, "must be a non-empty string"));
      else if (k == "mannequin_id" && s->size() > 63)
        errors.push_back(c.error(&v, key, "must be at most 63 bytes (the key of osteon/skeleton)"));
      else
        out = *s;
    } else if (k == "rate_hz" || k == "liveliness_ms") {
      const auto x = v.value<double>();
      if (!(v.is_integer() || v.is_floating_point()) || !x || !std::isfinite(*x) || *x <= 0)
        errors.push_back(c.error(&v, key, "must be a positive number"));
      else
        (k == "rate_hz" ? d.rate_hz : d.liveliness_ms) = *x;
    } else {
      errors.push_back(c.error(&v, key, "unknown key (domain, partition, mannequin_id, world_frame, rate_hz, liveliness_ms)"));
    }
  }
}

// [outputs.poses|udp|igtl|shm|dds] -> the flags' strings; every error to `errors`.
OutputFlags parse_outputs(const toml::table& doc, const Ctx& c, std::vector<Error>& errors) {
  OutputFlags f;
  const toml::node* on = doc.get("outputs");
  if (on == nullptr) return f;
  const toml::table* ot = on->as_table();
  if (ot == nullptr) {
    errors.push_back(c.error(on, "outputs", "must be a table: [outputs.poses], [outputs.udp], [outputs.igtl], [outputs.shm]"));
    return f;
  }
  auto str = [&](const toml::table& t, std::string_view key, std::string_view full, bool required) -> std::optional<std::string> {
    const toml::node* n = t.get(key);
    if (n == nullptr) {
      if (required) errors.push_back(c.error(&t, full, "missing"));
      return std::nullopt;
    }
    auto v = n->value<std::string>();
    if (!v || v->empty()) errors.push_back(c.error(n, full, "must be a non-empty string"));
    return v && !v->empty() ? v : std::nullopt;
  };
  for (const auto& [k, v] : *ot) {
    const std::string name(k.str());
    const std::string key = "outputs." + name;
    const toml::table* t = v.as_table();
    if (t == nullptr) {
      errors.push_back(c.error(&v, key, "must be a table ([" + key + "])"));
      continue;
    }
    if (name == "poses") {
      if (auto p = str(*t, "path", key + ".path", true)) f.poses = c.path(*p).string();
    } else if (name == "shm") {
      if (auto p = str(*t, "name", key + ".name", true)) f.shm = *p;
    } else if (name == "udp" || name == "igtl") {
      std::string& out = name == "udp" ? f.udp : f.igtl;
      if (t->get("address") != nullptr) {
        if (auto a = str(*t, "address", key + ".address", true)) {
          const auto colon = a->rfind(':');
          if (name == "udp" && (colon == std::string::npos || colon == 0))
            errors.push_back(c.error(t->get("address"), key + ".address", "must be \"HOST:PORT\""));
          else {
            const std::string port = colon == std::string::npos ? *a : a->substr(colon + 1);
            unsigned pv = 0;
            auto [ptr, ec] = std::from_chars(port.data(), port.data() + port.size(), pv);
            if (ec != std::errc() || ptr != port.data() + port.size() || pv < 1 || pv > 65535)
              errors.push_back(c.error(t->get("address"), key + ".address", "the port must be a number 1..65535"));
            else
              out = *a;
          }
        }
      } else {
        auto host = name == "udp" ? str(*t, "host", key + ".host", true) : str(*t, "host", key + ".host", false);
        auto port = port_value(t->get("port"), c, key + ".port");
        if (!port) {
          errors.push_back(t->get("port") == nullptr ? c.error(t, key + ".port", "missing") : port.error());
          continue;
        }
        if (name == "udp" && !host) continue;
        out = host ? fmt::format("{}:{}", *host, *port) : fmt::format("{}", *port);
      }
    } else if (name == "dds") {
      parse_dds_output(*t, c, f.dds, errors);
    } else {
      errors.push_back(c.error(&v, key, "unknown output: [outputs.poses], [outputs.udp], [outputs.igtl], [outputs.shm] or [outputs.dds]"));
    }
  }
  return f;
}

// The resolved config: this file without its rig keys, then the resolved rig.
std::string resolved_config(const toml::table& doc, const RigParse& rig, const ConfigReport& rep) {
  toml::table out = doc;
  for (const char* k : {"rig", "channel_defaults", "channel_templates", "channels", "joints"}) out.erase(k);
  std::ostringstream ss;
  ss << "# resolved by osteon check --print";
  for (const auto& o : rep.overrides) ss << fmt::format("\n# override: {} ({}:{})", o.what, o.file, o.line);
  ss << "\n"
     << toml::toml_formatter(out, toml::toml_formatter::default_flags & ~toml::format_flags::allow_literal_strings)
     << "\n\n"
     << rig.resolved_toml << "\n";
  // An array of inline tables (inputs, encoders, nodes): one table a line, as people write them.
  std::istringstream in(ss.str());
  std::string result, line;
  while (std::getline(in, line)) {
    const auto open = line.find(" = [ { ");
    if (open != std::string::npos && line.ends_with(" } ]")) {
      const std::size_t from0 = open + 5;
      std::string body = line.substr(from0, line.size() - 2 - from0);  // "{ ... }, { ... }"
      result += line.substr(0, open) + " = [\n";
      std::size_t from = 0;
      for (std::size_t cut; (cut = body.find(" }, { ", from)) != std::string::npos; from = cut + 4)
        result += "  " + body.substr(from, cut + 2 - from) + ",\n";
      result += "  " + body.substr(from) + ",\n]\n";
    } else {
      result += line + "\n";
    }
  }
  return result;
}

}  // namespace

Result<Mannequin> parse_mannequin(std::string_view text, const std::string& source, const std::filesystem::path& base,
                                  bool open, TransportFactory* factory, ConfigReport* report) {
  DeviceTransports devices;
  TransportFactory& tf = factory != nullptr ? *factory : devices;
  ConfigReport local;
  ConfigReport& rep = report != nullptr ? *report : local;
  rep = ConfigReport{};
  auto& errors = rep.errors;
  auto push = [&](Error e) { errors.push_back(std::move(e)); };
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    Error err{ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description())};
    err.file = source;
    err.line = static_cast<std::size_t>(e.source().begin.line);
    push(err);
    return std::unexpected(errors.front());
  }
  const Ctx c{source, base};
  if (doc["format"].value<std::string>() != std::string(kMannequinFormat))
    push(c.error(doc.get("format"), "format", fmt::format("must be \"{}\"", kMannequinFormat)));
  Mannequin m;
  m.source = source;
  // Anatomy -> frames.
  std::optional<std::vector<BoneFrame>> frames;
  double metres_per_unit = 1.0;  // the manifest's "units": the model's rest frames are metres
  [&] {
    Anatomy anatomy;
    Recipe recipe = builtin_recipe();
    const toml::table* an = doc["anatomy"].as_table();
    if (an == nullptr) return push(c.error(&doc, "anatomy", "missing: [anatomy] builtin = true, or manifest = \"...\""));
    if (an->get("manifest") != nullptr) {
      const auto mf = (*an)["manifest"].value<std::string>();
      if (!mf) return push(c.error(an->get("manifest"), "anatomy.manifest", "must be a path"));
      auto a = load_anatomy(c.path(*mf));
      if (!a) return push(a.error());
      anatomy = std::move(*a);
      metres_per_unit = anatomy.metres_per_unit();
    } else if ((*an)["builtin"].value_or(false)) {
      anatomy = generate_skeleton().anatomy;
    } else {
      return push(c.error(an, "anatomy", "needs builtin = true or manifest = \"...\""));
    }
    if (const auto rf = (*an)["recipe"].value<std::string>()) {
      auto r = load_recipe(c.path(*rf));
      if (!r) return push(r.error());
      recipe = std::move(*r);
    }
    FrameOptions fo;
    fo.robust = (*an)["robust"].value_or(false);
    auto f = compute_frames(anatomy, recipe, fo);
    if (!f) return push(f.error());
    frames = std::move(*f);
  }();
  // Rig (includes, defaults, overrides).
  RigIncludeOptions ro;
  ro.base_dir = base;
  ro.search_dirs = rig_search_dirs();
  ro.builtin_text = builtin_rig_text();
  RigParse rig = parse_rig_config_all(text, source, ro);
  rep.overrides = rig.overrides;
  for (auto& e : rig.errors) push(std::move(e));
  if (frames && rig.errors.empty()) {
    auto model = build_skeleton_model(to_bone_rest(*frames, metres_per_unit), rig.rig);
    if (!model) {
      push(model.error());
    } else {
      m.model = std::make_unique<SkeletonModel>(std::move(*model));
      m.active.store(m.model.get());
    }
  }
  // Calibration.
  if (const auto cf = doc["calibration"]["file"].value<std::string>()) {
    m.calibration_file = c.path(*cf);
    if (m.model && std::filesystem::exists(m.calibration_file)) {
      auto cal = load_calibration(m.calibration_file);
      if (!cal) {
        push(cal.error());
      } else if (auto applied = apply_calibration(*m.model, *cal, m.calibration_file.string()); !applied) {
        push(applied.error());
      } else {
        *m.model = std::move(*applied);
      }
    }
    m.active.store(m.model.get());
  }
  // Loop.
  if (const toml::table* lp = doc["loop"].as_table()) {
    m.loop.rate_hz = (*lp)["rate_hz"].value_or(1000.0);
    m.loop.priority = (*lp)["priority"].value_or(80);
    m.loop.cpu = (*lp)["cpu"].value_or(-1);
    if (const toml::node* sn = lp->get("seccomp")) {
      const auto mode = sn->value<std::string>();
      const auto parsed = mode ? parse_seccomp_mode(*mode) : std::nullopt;
      if (!parsed)
        push(c.error(sn, "loop.seccomp", "must be \"off\", \"trap\" or \"kill\" (README, \"The real-time thread does only reads and the clock\")"));
      else
        m.loop.seccomp = *parsed;
    }
    if (!(m.loop.rate_hz >= 1.0 && m.loop.rate_hz <= 20000.0)) push(c.error(lp->get("rate_hz"), "loop.rate_hz", "must be 1..20000"));
    if (m.loop.priority < 0 || m.loop.priority > 99) push(c.error(lp->get("priority"), "loop.priority", "must be 0..99"));
  }
  // Outputs.
  m.outputs = parse_outputs(doc, c, errors);
  // The operator page.
  if (const toml::node* wn = doc.get("web")) {
    const toml::table* wt = wn->as_table();
    if (wt == nullptr) {
      push(c.error(wn, "web", "must be a table: [web] listen = \"ADDR:PORT\""));
    } else {
      for (const auto& [k, v] : *wt)
        if (k.str() != "listen") push(c.error(&v, fmt::format("web.{}", k.str()), "unknown key (only listen = \"ADDR:PORT\")"));
      if (const toml::node* ln = wt->get("listen")) {
        const auto listen = ln->value<std::string>();
        Result<WebListen> parsed = listen ? parse_web_listen(*listen)
                                          : Result<WebListen>(fail(ErrorKind::invalid, "must be a string \"ADDR:PORT\""));
        if (!parsed)
          push(c.error(ln, "web.listen", parsed.error().message));
        else if (parsed->port == 0)
          push(c.error(ln, "web.listen", "the port must be 1..65535"));
        else if (listen)
          m.web_listen = *listen;
      }
    }
  }
  // Transports (they name the model's channels: checked when the model built).
  const toml::array* ts = doc["transports"].as_array();
  if (ts == nullptr || ts->empty()) {
    push(c.error(&doc, "transports", "missing: at least one [[transports]]"));
  } else if (m.model) {
    for (std::size_t i = 0; i < ts->size(); ++i) {
      const toml::table* t = (*ts)[i].as_table();
      if (t == nullptr) {
        push(c.error(&(*ts)[i], fmt::format("transports[{}]", i), "must be a table"));
        continue;
      }
      auto s = make_source(*t, i, *m.model, c, open, tf);
      if (!s) {
        push(s.error());
        continue;
      }
      if (*s) m.sources.push_back(std::move(*s));
    }
  }
  if (!errors.empty()) return std::unexpected(errors.front());
  rep.resolved = resolved_config(doc, rig, rep);
  return m;
}

std::unique_ptr<TransportFactory> replay_transports(Replay& replay) { return std::make_unique<ReplayTransports>(replay); }

std::unique_ptr<Source> make_cia406_source(std::string what, std::unique_ptr<CanTransport> link,
                                           const std::vector<Cia406Config>& nodes, std::string interface,
                                           const CanBudget& budget) {
  return std::make_unique<Cia406Source>(std::move(what), std::move(link), nodes, std::move(interface), budget);
}

Result<void> reload_calibration(Mannequin& m) {
  if (m.calibration_file.empty()) return fail(ErrorKind::invalid, fmt::format("{}: no [calibration] file to reload", m.source));
  auto cal = load_calibration(m.calibration_file);
  if (!cal) return std::unexpected(cal.error());
  auto applied = apply_calibration(*m.model, *cal, m.calibration_file.string());
  if (!applied) return std::unexpected(applied.error());
  auto next = std::make_unique<SkeletonModel>(std::move(*applied));
  std::lock_guard lock(*m.reload_mutex);
  m.retired.reserve(m.retired.size() + 1);  // (no throw after the install)
  const SkeletonModel* old = m.active.load(std::memory_order_seq_cst);
  m.active.store(next.get(), std::memory_order_seq_cst);
  // After the store: a cycle that sees the new epoch sees the new model.
  const std::uint64_t e = m.model_epoch.fetch_add(1, std::memory_order_seq_cst);
  for (auto& r : m.retired)
    if (r.model.get() == old) r.replaced_in = e;
  m.retired.push_back({std::move(next), 0});
  std::erase_if(m.retired, [r = m.cycle_epoch.load(std::memory_order_seq_cst)](const Mannequin::InstalledModel& x) {
    return x.replaced_in != 0 && (r == 0 || r > x.replaced_in);
  });
  return {};
}

// The hand-over. A reload stores `active`, then advances the epoch from E to E + 1; a cycle
// loads the epoch, announces it in cycle_epoch, then loads `active` (all sequentially
// consistent). A model replaced in epoch E is freed when the reloader reads cycle_epoch as 0
// (no cycle, or one that announced itself after that read, so it loads `active` after the
// store: the new model) or as > E (that cycle loaded the epoch after the advance, so it loads
// `active` after the store too). A cycle that announced E or less keeps it alive.
const SkeletonModel& acquire_model(Mannequin& m) noexcept {
  m.cycle_epoch.store(m.model_epoch.load(std::memory_order_seq_cst), std::memory_order_seq_cst);
  return *m.active.load(std::memory_order_seq_cst);
}
void release_model(Mannequin& m) noexcept { m.cycle_epoch.store(0, std::memory_order_seq_cst); }

std::size_t reclaim_models(Mannequin& m) {
  std::lock_guard lock(*m.reload_mutex);
  const std::uint64_t r = m.cycle_epoch.load(std::memory_order_seq_cst);
  return std::erase_if(m.retired, [r](const Mannequin::InstalledModel& x) { return x.replaced_in != 0 && (r == 0 || r > x.replaced_in); });
}

std::size_t live_models(const Mannequin& m) {
  std::lock_guard lock(*m.reload_mutex);
  return (m.model ? 1 : 0) + m.retired.size();
}

Result<std::size_t> capture_zero(const Mannequin& m, const PoseState& st, const std::filesystem::path& file) {
  const SkeletonModel& model = *m.active.load(std::memory_order_acquire);
  CalibrationSet set;
  for (std::size_t c = 0; c < model.channel_count; ++c) {
    const ChannelState& cs = st.channels[c];
    if (!cs.seen || cs.faulted) continue;
    // The zero offset that makes the current reading read 0 (unwrapped counts, or radians).
    set.entries.push_back({model.channel_names[c], cs.unwrapped});
  }
  if (set.entries.empty()) return fail(ErrorKind::invalid, fmt::format("{}: no channel has a reading to capture", m.source));
  if (auto ok = save_calibration(set, file); !ok) return std::unexpected(ok.error());
  return set.entries.size();
}

Result<WebListen> parse_web_listen(std::string_view text) {
  WebListen w;
  std::string_view port = text;
  const auto colon = text.rfind(':');
  if (colon != std::string_view::npos) {
    std::string_view addr = text.substr(0, colon);
    port = text.substr(colon + 1);
    const bool v6 = addr.size() >= 2 && addr.front() == '[' && addr.back() == ']';
    if (v6) addr = addr.substr(1, addr.size() - 2);
    const std::string a(addr);
    unsigned char buf[16];
    if (a.empty() || inet_pton(v6 ? AF_INET6 : AF_INET, a.c_str(), buf) != 1)
      return fail(ErrorKind::invalid,
                  fmt::format("\"{}\": the address must be a numeric IPv4 address or a bracketed IPv6 one ([::1])", text));
    w.address = a;
  }
  unsigned pv = 0;
  auto [ptr, ec] = std::from_chars(port.data(), port.data() + port.size(), pv);
  if (port.empty() || ec != std::errc() || ptr != port.data() + port.size() || pv > 65535)
    return fail(ErrorKind::invalid, fmt::format("\"{}\": the port must be a number 0..65535", text));
  w.port = static_cast<std::uint16_t>(pv);
  return w;
}

Result<std::size_t> capture_zero(const Mannequin& m, const CycleSnapshot& snap, const std::filesystem::path& file) {
  const SkeletonModel& model = *m.active.load(std::memory_order_acquire);
  CalibrationSet set;
  for (std::size_t c = 0; c < model.channel_count && c < snap.channel_count; ++c) {
    const ChannelSample& cs = snap.channels[c];
    if (cs.health == ChannelHealth::unseen || cs.health == ChannelHealth::faulted) continue;
    set.entries.push_back({model.channel_names[c], cs.unwrapped});
  }
  if (set.entries.empty()) return fail(ErrorKind::invalid, fmt::format("{}: no channel has a reading to capture", m.source));
  if (auto ok = save_calibration(set, file); !ok) return std::unexpected(ok.error());
  return set.entries.size();
}

Result<Mannequin> load_mannequin(const std::filesystem::path& config, bool open) {
  bool ok = false;
  const std::string text = text_of(config, ok);
  if (!ok) return fail(ErrorKind::io, fmt::format("{}: cannot read mannequin config", config.string()));
  return parse_mannequin(text, config.string(), config.parent_path(), open);
}

Result<Mannequin> load_mannequin(const std::filesystem::path& config, ConfigReport& report, bool open) {
  bool ok = false;
  const std::string text = text_of(config, ok);
  if (!ok) {
    report = ConfigReport{};
    Error e{ErrorKind::io, fmt::format("{}: cannot read mannequin config", config.string())};
    e.file = config.string();
    report.errors.push_back(e);
    return std::unexpected(std::move(e));
  }
  return parse_mannequin(text, config.string(), config.parent_path(), open, nullptr, &report);
}

Result<Mannequin> load_mannequin(const std::filesystem::path& config, TransportFactory& transports) {
  bool ok = false;
  const std::string text = text_of(config, ok);
  if (!ok) return fail(ErrorKind::io, fmt::format("{}: cannot read mannequin config", config.string()));
  return parse_mannequin(text, config.string(), config.parent_path(), true, &transports);
}

// ---- the loop ----

void LatencyHistogram::add(std::int64_t ns) noexcept {
  std::size_t k = 0;
  auto v = static_cast<std::uint64_t>(std::max<std::int64_t>(ns, 1));
  while (v > 1 && k + 1 < buckets.size()) {
    v >>= 1;
    ++k;
  }
  buckets[k].fetch_add(1, std::memory_order_relaxed);
}

std::uint64_t LatencyHistogram::total() const noexcept {
  std::uint64_t t = 0;
  for (const auto& b : buckets) t += b.load(std::memory_order_relaxed);
  return t;
}

std::int64_t LatencyHistogram::percentile(double p) const noexcept {
  const std::uint64_t total_n = total();
  if (total_n == 0) return 0;
  const auto want = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(total_n)));
  std::uint64_t acc = 0;
  for (std::size_t k = 0; k < buckets.size(); ++k) {
    acc += buckets[k].load(std::memory_order_relaxed);
    if (acc >= want) return std::int64_t{2} << k;
  }
  return std::int64_t{1} << 40;
}

namespace {
std::int64_t now_ns() noexcept { return monotonic_ns(); }
timespec to_ts(std::int64_t ns) noexcept { return ns_timespec(ns); }
void store_max(std::atomic<std::int64_t>& a, std::int64_t v) noexcept {
  std::int64_t cur = a.load(std::memory_order_relaxed);
  while (v > cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
  }
}
}  // namespace

void fill_snapshot(const SkeletonModel& model, const PoseState& st, std::int64_t t_ns, CycleSnapshot& out) noexcept {
  out.t_ns = t_ns;
  out.wall_ns = realtime_ns();
  out.bone_count = static_cast<std::uint32_t>(model.bone_count);
  out.dof_count = static_cast<std::uint32_t>(model.dof_count);
  out.channel_count = static_cast<std::uint32_t>(model.channel_count);
  out.stale_channels = st.counters.stale_channels;
  out.faulted_channels = st.counters.faulted_channels;
  out.clamped_dofs = st.counters.clamped_dofs;
  for (std::size_t b = 0; b < model.bone_count; ++b) {
    const BonePose& p = st.bones[b];
    out.bones[b] = {{p.position.x, p.position.y, p.position.z},
                    {p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z},
                    p.flags};
  }
  for (std::size_t d = 0; d < model.dof_count; ++d) out.dof[d] = st.dof[d];
  for (std::size_t c = 0; c < model.channel_count; ++c) {
    const ChannelState& cs = st.channels[c];
    ChannelSample& o = out.channels[c];
    o.raw = cs.last_raw;
    o.angle = cs.angle;
    o.filtered = cs.filtered;
    o.last_ns = cs.seen ? cs.last_ns : 0;
    o.unwrapped = cs.unwrapped;
    o.health = !cs.seen ? ChannelHealth::unseen
               : cs.faulted ? ChannelHealth::faulted
               : t_ns - cs.last_ns > model.channels[c].stale_timeout_ns ? ChannelHealth::stale
                                                                        : ChannelHealth::fresh;
  }
}

std::size_t run_cycle(Mannequin& m, PoseState& st, std::span<Reading> buf, std::int64_t wake,
                      std::span<PoseSink* const> sinks, Recorder* recorder, const LoopStats* stats,
                      std::int64_t latency_ns) noexcept {
  const SkeletonModel& model = acquire_model(m);  // until release_model below
  CycleSnapshot& snap = *m.snapshot;
  const std::size_t nsrc = std::min(m.sources.size(), kMaxTransports);
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.sources.size(); ++i) {
    const std::size_t got = m.sources[i]->poll(buf.subspan(n), wake);
    if (i < nsrc) snap.transports[i].readings = static_cast<std::uint32_t>(got);
    n += got;
  }
  // The link states this cycle saw, read once: recorded and published alike (a replay's
  // transports report them back).
  std::array<LinkState, kMaxTransports> states{};
  for (std::size_t i = 0; i < nsrc; ++i) states[i] = m.sources[i]->state();
  if (recorder != nullptr) {
    recorder->links(std::span<const LinkState>(states.data(), nsrc), wake);
    recorder->end_cycle(wake);
  }
  const StepStatus status = step(model, st, std::span<const Reading>(buf.data(), n), wake);
  // The snapshot: filled once, handed to every sink and every reader (lock-free, never waits).
  ++snap.seq;
  snap.status = static_cast<std::uint8_t>(status);
  fill_snapshot(model, st, wake, snap);
  snap.transport_count = static_cast<std::uint32_t>(nsrc);
  for (std::size_t i = 0; i < nsrc; ++i) {
    snap.transports[i].state = states[i];
    snap.transports[i].link = m.sources[i]->counters();
    snap.transports[i].integrity = m.sources[i]->integrity();
  }
  if (stats != nullptr) {
    LoopSample& l = snap.loop;
    l.cycles = stats->cycles.load(std::memory_order_relaxed) + 1;
    l.overruns = stats->overruns.load(std::memory_order_relaxed);
    l.readings = stats->readings.load(std::memory_order_relaxed) + n;
    l.latency_ns = latency_ns;
    l.worst_latency_ns = stats->worst_latency_ns.load(std::memory_order_relaxed);
    l.worst_cycle_ns = stats->worst_cycle_ns.load(std::memory_order_relaxed);
    for (std::size_t k = 0; k < l.latency_histogram.size(); ++k)
      l.latency_histogram[k] = stats->latency.buckets[k].load(std::memory_order_relaxed);
  } else {
    snap.loop.cycles = snap.seq;
    snap.loop.readings += n;
  }
  for (auto* sink : sinks) sink->publish(snap);
  for (auto& r : m.snapshot_readers) {
    r->back() = snap;
    r->publish();
  }
  release_model(m);
  return n;
}

std::string stats_json(const Mannequin& m, const LoopStats& stats, std::span<const LinkEvent> link_events) {
  Json j{{"cycles", stats.cycles.load()},
         {"overruns", stats.overruns.load()},
         {"readings", stats.readings.load()},
         {"stale_channels", stats.stale_channels.load()},
         {"faulted_channels", stats.faulted_channels.load()},
         {"backward_readings", stats.backward_readings.load()}};
  Json sources = Json::array();
  for (const auto& src : m.sources) {
    // A source's stats_json() is its own JSON text (an embedder's Source may write it): taken in
    // as parsed data; text that is not JSON is kept as a string, never spliced in raw.
    const std::string text = src->stats_json();
    Json counters = Json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (counters.is_discarded()) counters = Json{{"invalid_json", text}};
    sources.push_back(Json{{"describe", src->describe()},
                           {"state", link_state_name(src->state())},
                           {"counters", std::move(counters)}});
  }
  j["sources"] = std::move(sources);
  Json events = Json::array();
  for (const auto& e : link_events)
    events.push_back(Json{{"t_ns", e.t_ns}, {"source", e.source}, {"state", link_state_name(e.state)}});
  j["link_events"] = std::move(events);
  j["sleep_errors"] = stats.sleep_errors.load();  // (added fields go last: the order stays)
  // The loop thread's allow-list (README, "The real-time thread does only reads and the clock").
  Json trapped = Json::array();
  for (long nr : seccomp_trapped_calls()) trapped.push_back(nr);
  j["seccomp"] = Json{{"mode", seccomp_mode_name(stats.seccomp_mode.load())},
                      {"installed", stats.seccomp_installed.load()},
                      {"traps", seccomp_trapped_count()},
                      {"trapped_calls", std::move(trapped)}};
  return j.dump(1, ' ', false, Json::error_handler_t::replace) + "\n";  // (bytes that are not UTF-8: U+FFFD)
}

std::vector<std::string> run_loop(Mannequin& m, PoseState& st, const LoopOptions& o, std::span<PoseSink* const> sinks,
                                  LoopStats& stats, const std::atomic<bool>& stop, std::uint64_t max_cycles,
                                  const LoopExtras& x, std::atomic<bool>* ready) {
  std::vector<std::string> warnings;
#ifndef OSTEON_SANITIZED
  if (o.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    warnings.push_back(fmt::format("mlockall failed ({}): pages may fault in during the loop", std::strerror(errno)));
#else
  if (o.lock_memory) warnings.push_back("mlockall skipped in a sanitizer build (it would lock the shadow memory)");
#endif
  if (o.priority > 0) {
    sched_param sp{};
    sp.sched_priority = o.priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      warnings.push_back(fmt::format("SCHED_FIFO priority {} refused ({}): running at normal priority "
                                     "(grant CAP_SYS_NICE or run as root)",
                                     o.priority, std::strerror(rc)));
  }
  if (o.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(o.cpu), &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc != 0)
      warnings.push_back(fmt::format("CPU affinity {} refused ({})", o.cpu, std::strerror(rc)));
  }
  for (const auto& w : warnings) fmt::print(stderr, "osteon: warning: {}\n", w);  // before the cycle starts
  m.snapshot->loop.rate_hz = o.rate_hz;  // (the cycle leaves it as it is)
  if (x.on_thread_start) x.on_thread_start();
  stats.seccomp_mode.store(o.seccomp, std::memory_order_relaxed);
  if (o.seccomp != SeccompMode::off) {  // the last call of the set-up: from here on, the allow-list
    const auto ok = install_realtime_seccomp(o.seccomp);
    stats.seccomp_installed.store(ok.has_value(), std::memory_order_relaxed);
    stats.seccomp_failed.store(!ok.has_value(), std::memory_order_relaxed);
    if (!ok && x.log != nullptr) x.log->log(now_ns(), "seccomp filter not installed: {}", ok.error().message);
  }
  if (ready != nullptr) ready->store(true, std::memory_order_release);
  std::array<Reading, 1024> readings{};
  std::array<LinkState, 64> link{};
  const std::size_t nsrc = std::min(m.sources.size(), link.size());
  for (std::size_t i = 0; i < nsrc; ++i) link[i] = m.sources[i]->state();
  std::uint32_t stale_before = 0, faulted_before = 0;
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz));
  std::int64_t next = now_ns();
  while (!stop.load(std::memory_order_relaxed) && (max_cycles == 0 || stats.cycles.load(std::memory_order_relaxed) < max_cycles)) {
    next += period;
    const timespec ts = to_ts(next);
    int rc = 0;
    while ((rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr)) == EINTR) {
    }
    if (rc != 0) {  // EINVAL, EFAULT, ENOTSUP: not slept; re-anchor on the clock, count, log
      const std::uint64_t k = stats.sleep_errors.fetch_add(1, std::memory_order_relaxed);
      if (x.log != nullptr && (k == 0 || k % 1000 == 0))
        x.log->log(now_ns(), "clock_nanosleep failed (error {}, #{}): schedule re-anchored", rc, k + 1);
      next = now_ns();
    }
    const std::int64_t wake = now_ns();
    const std::int64_t latency = wake - next;
    const std::uint64_t cycle = stats.cycles.load(std::memory_order_relaxed);
    stats.latency.add(latency);
    store_max(stats.worst_latency_ns, latency);
    if (cycle < x.latency_samples.size()) x.latency_samples[static_cast<std::size_t>(cycle)] = latency;
    if (latency > period) {  // overrun: count it and re-anchor, never a burst of catch-up cycles
      const std::uint64_t k = stats.overruns.fetch_add(1, std::memory_order_relaxed);
      if (x.log != nullptr && (k < 10 || k % 1000 == 0))
        x.log->log(wake, "overrun #{} at cycle {}: woke {} us late; schedule re-anchored", k + 1, cycle, latency / 1000);
      next = wake;
    }
    const std::size_t n = run_cycle(m, st, readings, wake, sinks, x.recorder, &stats, latency);
    const std::int64_t handed = now_ns();
    store_max(stats.worst_cycle_ns, handed - wake);
    if (n > 0) {
      std::int64_t earliest = readings[0].t_ns;
      for (std::size_t i = 1; i < n; ++i) earliest = std::min(earliest, readings[i].t_ns);
      const std::int64_t h = handed - earliest;
      if (!x.handoff_samples.empty()) {
        const std::uint64_t k = stats.handoff.total();
        if (k < x.handoff_samples.size()) x.handoff_samples[static_cast<std::size_t>(k)] = h;
      }
      stats.handoff.add(h);
      store_max(stats.worst_handoff_ns, h);
    }
    stats.readings.fetch_add(n, std::memory_order_relaxed);
    stats.stale_channels.store(st.counters.stale_channels, std::memory_order_relaxed);
    stats.faulted_channels.store(st.counters.faulted_channels, std::memory_order_relaxed);
    stats.backward_readings.store(st.counters.backward_readings, std::memory_order_relaxed);
    if (x.log != nullptr) {
      for (std::size_t i = 0; i < nsrc; ++i) {
        const LinkState s = m.sources[i]->state();
        if (s != link[i]) x.log->log(wake, "transports[{}]: link {} -> {}", i, link_state_name(link[i]), link_state_name(s));
        link[i] = s;
      }
      if (st.counters.stale_channels != stale_before || st.counters.faulted_channels != faulted_before)
        x.log->log(wake, "channels: {} stale, {} faulted (were {}, {})", st.counters.stale_channels, st.counters.faulted_channels,
                   stale_before, faulted_before);
    }
    stale_before = st.counters.stale_channels;
    faulted_before = st.counters.faulted_channels;
    stats.cycles.fetch_add(1, std::memory_order_relaxed);
  }
  if (x.on_thread_stop) x.on_thread_stop();
  return warnings;
}

Result<std::uint64_t> run_replay(Mannequin& m, Replay& replay, PoseState& st, std::span<PoseSink* const> sinks,
                                 const ReplayOptions& o, const std::atomic<bool>& stop) {
  if (m.sources.size() != replay.meta().transports.size())
    return fail(ErrorKind::invalid, fmt::format("{}: {} transports, but the recording has {}", m.source, m.sources.size(),
                                                replay.meta().transports.size()));
  std::array<Reading, 1024> readings{};
  std::uint64_t cycles = 0;
  std::int64_t first_wake = 0, start = now_ns();
  while (!stop.load(std::memory_order_relaxed)) {
    auto more = replay.next_cycle();
    if (!more) return std::unexpected(more.error());
    if (!*more) break;
    const std::int64_t wake = replay.wake_ns();
    if (cycles == 0) first_wake = wake;
    if (o.speed > 0) {  // pace the cycles as recorded (scaled)
      const auto due = start + static_cast<std::int64_t>(static_cast<double>(wake - first_wake) / o.speed);
      const timespec ts = to_ts(due);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
    for (auto* sink : sinks) sink->wait_for_room();  // a replay loses no output frame
    run_cycle(m, st, readings, wake, sinks, nullptr);
    ++cycles;
  }
  return cycles;
}

}  // namespace osteon
