#include <osteon/hil_mocks/simulated_mannequin.hpp>

#include <osteon/firmware_bridge/quadrature.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/rt_core/rig_config.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <initializer_list>
#include <stdexcept>
#include <toml++/toml.h>

namespace osteon {

struct SimulatedMannequin::State {
  Link link;
  std::vector<EncoderModel> encoders;  // can / mock / hid / cia406: per carried channel
  std::unique_ptr<MockMannequin> mannequin;
  std::unique_ptr<MockCanBus> bus;
  std::unique_ptr<MockHidDevice> device;
  std::unique_ptr<MockGpioLines> lines;
  // gpio: per encoder, the request-order index of its A line (B, Z follow), its counts per turn
  // and the zero offset that makes the decoded angle the scripted one.
  struct Quad {
    std::uint16_t a = 0;
    double cpr = 0.0;
    double zero = 0.0;
  };
  std::vector<Quad> quads;
  std::size_t line_count = 0;
  std::array<GpioEdge, 64> initial{};  // the power-up edges, delivered first
  std::size_t initial_n = 0, initial_at = 0;
  // cia406
  std::vector<MockCia406Config> nodes_cfg;
  std::vector<MockCia406Node> nodes;
};

namespace {

using State = SimulatedMannequin::State;

class SimCan final : public CanTransport {
 public:
  explicit SimCan(std::shared_ptr<State> s) : s_(std::move(s)) {}
  void advance(std::int64_t now) noexcept override {
    State& s = *s_;
    s.bus->link().set_now(now);
    if (s.link.kind != "cia406") {
      s.mannequin->emit_can(now, *s.bus, s.link.fd);
      return;
    }
    CanFrame sent;
    while (s.bus->pop_sent(sent))  // what the bridge sent (NMT) reaches every node
      for (auto& n : s.nodes) (void)n.receive(sent);
    std::array<CanFrame, 4> out{};
    for (std::size_t k = 0; k < s.nodes.size(); ++k) {
      s.nodes[k].set_position(s.mannequin->count(k, static_cast<double>(now) * 1e-9));
      const std::size_t n = s.nodes[k].poll(now, out);
      for (std::size_t i = 0; i < n; ++i) (void)s.bus->push(out[i]);
    }
  }
  std::size_t receive(std::span<CanFrame> out) noexcept override { return s_->bus->receive(out); }
  bool send(const CanFrame& frame) noexcept override { return s_->bus->send(frame); }
  [[nodiscard]] LinkState state() const noexcept override { return s_->bus->state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return s_->bus->counters(); }

 private:
  std::shared_ptr<State> s_;
};

class SimHid final : public HidTransport {
 public:
  explicit SimHid(std::shared_ptr<State> s) : s_(std::move(s)) {}
  void advance(std::int64_t now) noexcept override {
    s_->device->link().set_now(now);
    (void)s_->mannequin->emit_hid(now, *s_->device);
  }
  std::size_t receive(std::span<HidReport> out) noexcept override { return s_->device->receive(out); }
  [[nodiscard]] LinkState state() const noexcept override { return s_->device->state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return s_->device->counters(); }

 private:
  std::shared_ptr<State> s_;
};

class SimGpio final : public GpioTransport {
 public:
  explicit SimGpio(std::shared_ptr<State> s) : s_(std::move(s)) {}
  void advance(std::int64_t now) noexcept override {
    s_->lines->link().set_now(now);
    (void)s_->mannequin->emit_gpio(now, *s_->lines);
  }
  std::size_t receive(std::span<GpioEdge> out) noexcept override {
    State& s = *s_;
    std::size_t n = 0;
    while (s.initial_at < s.initial_n && n < out.size()) out[n++] = s.initial[s.initial_at++];
    return n + s.lines->receive(out.subspan(n));
  }
  [[nodiscard]] LinkState state() const noexcept override { return s_->lines->state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return s_->lines->counters(); }

 private:
  std::shared_ptr<State> s_;
};

std::unexpected<Error> bad(const std::string& source, std::size_t index, std::string_view msg) {
  return fail(ErrorKind::invalid, fmt::format("{}: transports[{}]: the simulated mannequin {}", source, index, msg));
}

}  // namespace

SimulatedMannequin::~SimulatedMannequin() = default;

Result<std::unique_ptr<SimulatedMannequin>> SimulatedMannequin::create(std::string_view text, const std::string& source,
                                                                       SimulatedMannequinOptions options) {
  auto rig = parse_rig_config(text, source);
  if (!rig) return std::unexpected(rig.error());
  std::unique_ptr<SimulatedMannequin> sim(new SimulatedMannequin());
  for (const auto& c : rig->channels) {
    sim->names_.push_back(c.name);
    sim->calibration_.push_back(c.calibration);
  }
  if (!options.scripts.empty() && options.scripts.size() != sim->names_.size())
    return fail(ErrorKind::invalid, fmt::format("{}: {} scripts for {} channels", source, options.scripts.size(), sim->names_.size()));
  sim->scripts_ = options.scripts;
  sim->options_ = std::move(options);
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  const toml::array* ts = doc["transports"].as_array();
  if (ts == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: no [[transports]]", source));
  const auto channel = [&](const toml::node& n, std::size_t i) -> Result<std::size_t> {
    const auto name = n.value<std::string>();
    const auto it = name ? std::find(sim->names_.begin(), sim->names_.end(), *name) : sim->names_.end();
    if (it == sim->names_.end()) return bad(source, i, "found no such channel: " + name.value_or("?"));
    return static_cast<std::size_t>(it - sim->names_.begin());
  };
  for (std::size_t i = 0; i < ts->size(); ++i) {
    const toml::table* t = (*ts)[i].as_table();
    if (t == nullptr) return bad(source, i, "needs a table");
    auto s = std::make_shared<State>();
    s->link.index = i;
    s->link.kind = (*t)["kind"].value_or(std::string());
    s->link.fd = (*t)["fd"].value_or(false);
    const std::string& kind = s->link.kind;
    std::vector<std::size_t> carried;
    if (kind == "can" || kind == "mock" || kind == "hid") {
      if (kind != "hid" && (*t)["protocol"].value_or(std::string("reference")) != "reference")
        return bad(source, i, "speaks the reference protocol only");
      if (kind == "hid" && t->get("map") != nullptr) return bad(source, i, "sends the reference HID report only (no map)");
      if (const toml::array* j = (*t)["joints"].as_array()) {
        for (const auto& e : *j) {
          auto c = channel(e, i);
          if (!c) return std::unexpected(c.error());
          carried.push_back(*c);
        }
      } else {
        for (std::size_t c = 0; c < std::min(sim->names_.size(), kRefMaxJoints); ++c) carried.push_back(c);
      }
      for (std::size_t c : carried) {
        const auto& cal = sim->calibration_[c];
        if (cal.kind != ChannelKind::absolute || cal.counts_per_rev != 4096.0 || cal.gear_ratio != 1.0)
          return bad(source, i, fmt::format("sends 12-bit absolute counts: channel '{}' must be kind = \"absolute\", "
                                            "counts_per_rev = 4096, gear_ratio = 1", sim->names_[c]));
        s->encoders.push_back({cal.counts_per_rev, cal.zero_offset, cal.direction});
      }
    } else if (kind == "gpio") {
      const toml::array* enc = (*t)["encoders"].as_array();
      if (enc == nullptr) return bad(source, i, "needs encoders");
      for (const auto& e : *enc) {
        const toml::table* et = e.as_table();
        if (et == nullptr || et->get("channel") == nullptr) return bad(source, i, "needs encoders with a channel");
        auto c = channel(*et->get("channel"), i);
        if (!c) return std::unexpected(c.error());
        if ((*et)["a"].value_or(-1) < 0 || (*et)["b"].value_or(-1) < 0 || (*et)["z"].value_or(-1) < 0)
          return bad(source, i, "drives each encoder's A, B and Z lines: give a, b and z");
        const auto& cal = sim->calibration_[*c];
        if (cal.kind != ChannelKind::incremental || cal.gear_ratio != 1.0 || cal.direction != 1.0)
          return bad(source, i, fmt::format("counts quadrature at the joint: channel '{}' must be kind = \"incremental\", "
                                            "gear_ratio = 1, direction = 1", sim->names_[*c]));
        s->quads.push_back({static_cast<std::uint16_t>(s->line_count), cal.counts_per_rev, 0.0});
        s->line_count += 3;  // the bridge requests a, b, z in this order
        carried.push_back(*c);
      }
    } else if (kind == "cia406") {
      const toml::array* nodes = (*t)["nodes"].as_array();
      if (nodes == nullptr) return bad(source, i, "needs nodes");
      for (const auto& e : *nodes) {
        const toml::table* et = e.as_table();
        if (et == nullptr || et->get("channel") == nullptr) return bad(source, i, "needs nodes with a channel");
        auto c = channel(*et->get("channel"), i);
        if (!c) return std::unexpected(c.error());
        const auto& cal = sim->calibration_[*c];
        if (cal.kind != ChannelKind::absolute || cal.gear_ratio != 1.0 || cal.counts_per_rev > 65536.0)
          return bad(source, i, fmt::format("sends absolute positions: channel '{}' must be kind = \"absolute\", "
                                            "gear_ratio = 1, counts_per_rev <= 65536", sim->names_[*c]));
        MockCia406Config nc;
        nc.node_id = static_cast<std::uint8_t>((*et)["node"].value_or(1));
        nc.pdo_bytes = static_cast<std::uint8_t>((*et)["position_bytes"].value_or(4));
        s->nodes_cfg.push_back(nc);
        s->encoders.push_back({cal.counts_per_rev, cal.zero_offset, cal.direction});
        carried.push_back(*c);
      }
    } else {
      return bad(source, i, fmt::format("knows no transport kind '{}'", kind));
    }
    for (std::size_t c : carried) s->link.channels.push_back(sim->names_[c]);
    sim->links_.push_back(std::move(s));
  }
  return sim;
}

Motion SimulatedMannequin::motion_of(const std::vector<std::string>& channels) const {
  if (scripts_.empty()) return Motion::walking(channels);
  std::vector<JointScript> s;
  s.reserve(channels.size());
  for (const auto& c : channels)
    s.push_back(scripts_[static_cast<std::size_t>(std::find(names_.begin(), names_.end(), c) - names_.begin())]);
  return Motion(std::move(s));
}

Result<SimulatedMannequin::State*> SimulatedMannequin::prepare(std::size_t index,
                                                               std::initializer_list<std::string_view> kinds) const {
  if (index >= links_.size())
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: the simulated mannequin's config has {} transports", index, links_.size()));
  State& s = *links_[index];
  if (std::find(kinds.begin(), kinds.end(), s.link.kind) == kinds.end())
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: asked for another kind than the config's '{}'", index, s.link.kind));
  if (s.link.opened)
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: already opened (one pipeline per simulated mannequin)", index));
  return &s;
}

Result<std::unique_ptr<CanTransport>> SimulatedMannequin::can(std::size_t index, const SocketCanOptions& o) {
  auto p = prepare(index, {"can", "cia406"});
  if (!p) return std::unexpected(p.error());
  State& s = **p;
  if (s.link.kind == "can" && o.fd != s.link.fd)
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: fd differs from the config's", index));
  s.mannequin = std::make_unique<MockMannequin>(motion_of(s.link.channels), s.encoders);
  s.bus = std::make_unique<MockCanBus>(options_.capacity);
  for (const auto& nc : s.nodes_cfg) s.nodes.emplace_back(nc);
  s.link.opened = true;
  return std::unique_ptr<CanTransport>(std::make_unique<SimCan>(links_[index]));
}

Result<std::unique_ptr<CanTransport>> SimulatedMannequin::mock(std::size_t index, const MockMannequinSpec& spec) {
  auto p = prepare(index, {"mock"});
  if (!p) return std::unexpected(p.error());
  State& s = **p;
  if (spec.joints != s.link.channels)
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: the mock's joints differ from the config's", index));
  Motion motion = motion_of(spec.joints);
  if (!spec.keyframes.empty()) {
    auto k = Motion::load_keyframes(spec.keyframes, spec.joints);
    if (!k) return std::unexpected(k.error());
    motion = std::move(*k);
  }
  s.link.fd = spec.fd;
  s.mannequin = std::make_unique<MockMannequin>(std::move(motion), s.encoders);
  s.bus = std::make_unique<MockCanBus>(options_.capacity);
  s.link.opened = true;
  return std::unique_ptr<CanTransport>(std::make_unique<SimCan>(links_[index]));
}

Result<std::unique_ptr<HidTransport>> SimulatedMannequin::hid(std::size_t index, const HidOptions&) {
  auto p = prepare(index, {"hid"});
  if (!p) return std::unexpected(p.error());
  State& s = **p;
  s.mannequin = std::make_unique<MockMannequin>(motion_of(s.link.channels), s.encoders);
  s.device = std::make_unique<MockHidDevice>(options_.capacity);
  s.link.opened = true;
  return std::unique_ptr<HidTransport>(std::make_unique<SimHid>(links_[index]));
}

Result<std::unique_ptr<GpioTransport>> SimulatedMannequin::gpio(std::size_t index, const GpioOptions& o) {
  auto p = prepare(index, {"gpio"});
  if (!p) return std::unexpected(p.error());
  State& s = **p;
  if (o.lines.size() != s.line_count)
    return fail(ErrorKind::invalid, fmt::format("transports[{}]: {} lines requested, the config's encoders have {}", index,
                                                o.lines.size(), s.line_count));
  s.mannequin = std::make_unique<MockMannequin>(motion_of(s.link.channels),
                                                std::vector<EncoderModel>(s.link.channels.size()));
  s.lines = std::make_unique<MockGpioLines>(s.line_count, options_.capacity);
  for (std::size_t k = 0; k < s.quads.size(); ++k) s.mannequin->add_quadrature(k, s.quads[k].a, s.quads[k].cpr);
  // Power-up: the lines take the levels of the encoders' positions. A decoder starts from all
  // lines low: it sees these edges (one at a time: legal steps) and counts from there.
  s.lines->link().set_now(options_.power_up_ns);
  (void)s.mannequin->emit_gpio(options_.power_up_ns, *s.lines);
  s.initial_n = s.lines->receive(s.initial);
  for (std::size_t i = 0; i < s.initial_n; ++i) s.initial[i].t_ns = options_.power_up_ns + static_cast<std::int64_t>(i);
  for (std::size_t k = 0; k < s.quads.size(); ++k) {
    QuadratureConfig qc;
    qc.line_a = s.quads[k].a;
    qc.line_b = static_cast<std::uint16_t>(s.quads[k].a + 1);
    qc.line_z = s.quads[k].a + 2;
    QuadratureDecoder d(qc);
    d.on_edges(std::span<const GpioEdge>(s.initial.data(), s.initial_n));
    s.quads[k].zero = static_cast<double>(d.count() - s.mannequin->quadrature_count(k));
  }
  s.link.opened = true;
  return std::unique_ptr<GpioTransport>(std::make_unique<SimGpio>(links_[index]));
}

const std::vector<std::string>& SimulatedMannequin::channel_names() const noexcept { return names_; }
std::size_t SimulatedMannequin::link_count() const noexcept { return links_.size(); }
const SimulatedMannequin::Link& SimulatedMannequin::link(std::size_t index) const { return links_.at(index)->link; }

std::vector<std::size_t> SimulatedMannequin::transports_of(std::string_view channel) const {
  std::vector<std::size_t> out;
  for (const auto& s : links_)
    if (std::find(s->link.channels.begin(), s->link.channels.end(), channel) != s->link.channels.end())
      out.push_back(s->link.index);
  return out;
}

std::string SimulatedMannequin::describe() const {
  std::string out;
  for (const auto& s : links_) {
    out += fmt::format("transports[{}] {}{}{}:", s->link.index, s->link.kind, s->link.fd ? " (FD)" : "",
                       s->link.opened ? "" : " (not opened)");
    for (std::size_t k = 0; k < s->link.channels.size(); ++k) out += (k ? ", " : " ") + s->link.channels[k];
    out += "\n";
  }
  return out;
}

SimulatedMannequin::State& SimulatedMannequin::opened(std::size_t index, std::string_view want) const {
  if (index >= links_.size()) throw std::out_of_range(fmt::format("transports[{}]: no such transport", index));
  State& s = *links_[index];
  const bool kind_ok = want == "can" ? (s.link.kind == "can" || s.link.kind == "mock" || s.link.kind == "cia406")
                                     : (want.empty() || s.link.kind == want);
  if (!kind_ok) throw std::out_of_range(fmt::format("transports[{}] is {}, not {}", index, s.link.kind, want));
  if (!s.link.opened) throw std::out_of_range(fmt::format("transports[{}]: not opened by a pipeline yet", index));
  return s;
}

MockCanBus& SimulatedMannequin::can_bus(std::size_t index) { return *opened(index, "can").bus; }
MockHidDevice& SimulatedMannequin::hid_device(std::size_t index) { return *opened(index, "hid").device; }
MockGpioLines& SimulatedMannequin::gpio_lines(std::size_t index) { return *opened(index, "gpio").lines; }
MockMannequin& SimulatedMannequin::mannequin(std::size_t index) { return *opened(index, "").mannequin; }

namespace {
template <class F>
bool on_joint(const std::vector<std::shared_ptr<State>>& links, std::string_view channel, F&& f) {
  bool any = false;
  for (const auto& s : links) {
    if (!s->link.opened) continue;
    const auto it = std::find(s->link.channels.begin(), s->link.channels.end(), channel);
    if (it == s->link.channels.end()) continue;
    f(*s->mannequin, static_cast<std::size_t>(it - s->link.channels.begin()));
    any = true;
  }
  return any;
}
}  // namespace

bool SimulatedMannequin::freeze_joint(std::string_view channel, bool on, std::int64_t t_ns) {
  return on_joint(links_, channel, [&](MockMannequin& m, std::size_t j) { m.freeze_joint(j, on, static_cast<double>(t_ns) * 1e-9); });
}
bool SimulatedMannequin::set_status(std::string_view channel, std::uint8_t status) {
  return on_joint(links_, channel, [&](MockMannequin& m, std::size_t j) { m.set_status(j, status); });
}
bool SimulatedMannequin::force_count(std::string_view channel, int count) {
  return on_joint(links_, channel, [&](MockMannequin& m, std::size_t j) { m.force_count(j, count); });
}

double SimulatedMannequin::angle(std::string_view channel, std::int64_t t_ns) const {
  const double t = static_cast<double>(t_ns) * 1e-9;
  for (const auto& s : links_) {
    if (!s->link.opened) continue;
    const auto it = std::find(s->link.channels.begin(), s->link.channels.end(), channel);
    if (it != s->link.channels.end()) return s->mannequin->motion().angle(static_cast<std::size_t>(it - s->link.channels.begin()), t);
  }
  const auto it = std::find(names_.begin(), names_.end(), channel);
  if (it == names_.end()) throw std::out_of_range(fmt::format("no channel '{}'", channel));
  const std::vector<std::string> one{std::string(channel)};
  return motion_of(one).angle(0, t);
}

double SimulatedMannequin::angle(std::size_t channel, std::int64_t t_ns) const { return angle(names_.at(channel), t_ns); }

std::int64_t SimulatedMannequin::quadrature_count(std::string_view channel) const {
  for (const auto& s : links_) {
    if (!s->link.opened || s->link.kind != "gpio") continue;
    const auto it = std::find(s->link.channels.begin(), s->link.channels.end(), channel);
    if (it != s->link.channels.end()) return s->mannequin->quadrature_count(static_cast<std::size_t>(it - s->link.channels.begin()));
  }
  throw std::out_of_range(fmt::format("no GPIO encoder on channel '{}'", channel));
}

CalibrationSet SimulatedMannequin::power_up_calibration() const {
  CalibrationSet set;
  for (const auto& s : links_)
    if (s->link.opened && s->link.kind == "gpio")
      for (std::size_t k = 0; k < s->quads.size(); ++k) set.entries.push_back({s->link.channels[k], s->quads[k].zero});
  return set;
}

}  // namespace osteon
