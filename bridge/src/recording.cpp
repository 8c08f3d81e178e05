#include <osteon/bridge/recording.hpp>

#include <osteon/rt_core/clock.hpp>

#include <fmt/format.h>
#include <time.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {

std::string_view to_string(StreamKind k) noexcept {
  switch (k) {
    case StreamKind::can: return "can";
    case StreamKind::hid: return "hid";
    case StreamKind::gpio: return "gpio";
  }
  return "?";
}

namespace {

constexpr char kHex[] = "0123456789ABCDEF";

std::string toml_quoted(const std::string& v) {
  std::ostringstream o;
  o << toml::value<std::string>(v);
  return o.str();
}

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Splits on single spaces (the writers' separator), at most `max` fields.
std::size_t split(std::string_view line, std::span<std::string_view> out) noexcept {
  std::size_t n = 0;
  while (!line.empty() && n < out.size()) {
    const auto sp = line.find(' ');
    out[n++] = line.substr(0, sp);
    if (sp == std::string_view::npos) return n;
    line.remove_prefix(sp + 1);
  }
  return line.empty() ? n : out.size() + 1;  // more fields than allowed
}

template <class T>
bool parse_int(std::string_view s, T& v, int base = 10) noexcept {
  if (s.empty()) return false;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
  return ec == std::errc() && p == s.data() + s.size();
}

// "SECONDS.FRACTION" with exactly `digits` fraction digits -> ns.
bool parse_time(std::string_view s, int digits, std::int64_t& ns) noexcept {
  const bool neg = !s.empty() && s.front() == '-';
  if (neg) s.remove_prefix(1);
  const auto dot = s.find('.');
  if (dot == std::string_view::npos || s.size() - dot - 1 != static_cast<std::size_t>(digits)) return false;
  std::int64_t sec = 0, frac = 0;
  if (!parse_int(s.substr(0, dot), sec) || !parse_int(s.substr(dot + 1), frac) || sec > 9'000'000'000 || frac < 0)
    return false;
  std::int64_t scale = 1;
  for (int i = digits; i < 9; ++i) scale *= 10;
  ns = sec * 1'000'000'000 + frac * scale;
  if (neg) ns = -ns;
  return true;
}

bool parse_hex_bytes(std::string_view s, std::uint8_t* out, std::size_t max, std::size_t& len) noexcept {
  if (s.size() % 2 != 0 || s.size() / 2 > max) return false;
  for (std::size_t i = 0; i < s.size(); i += 2) {
    const int hi = hex_value(s[i]), lo = hex_value(s[i + 1]);
    if (hi < 0 || lo < 0) return false;
    out[i / 2] = static_cast<std::uint8_t>(hi << 4 | lo);
  }
  len = s.size() / 2;
  return true;
}

// Appends to a fixed buffer; never writes past its end.
struct Out {
  std::span<char> buf;
  std::size_t n = 0;
  void put(char c) noexcept {
    if (n < buf.size()) buf[n] = c;
    ++n;
  }
  void str(std::string_view s) noexcept {
    for (char c : s) put(c);
  }
  void hex(std::uint32_t v, int digits) noexcept {
    for (int i = digits - 1; i >= 0; --i) put(kHex[(v >> (4 * i)) & 0xF]);
  }
  void bytes(const std::uint8_t* d, std::size_t len) noexcept {
    for (std::size_t i = 0; i < len; ++i) hex(d[i], 2);
  }
  void dec(std::uint64_t v, int min_digits = 1) noexcept {
    char tmp[24];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0 || k < min_digits);
    while (k > 0) put(tmp[--k]);
  }
  void time(std::int64_t ns, int digits) noexcept {
    if (ns < 0) {
      put('-');
      ns = -ns;
    }
    std::int64_t div = 1;
    for (int i = digits; i < 9; ++i) div *= 10;
    dec(static_cast<std::uint64_t>(ns / 1'000'000'000));
    put('.');
    dec(static_cast<std::uint64_t>(ns % 1'000'000'000 / div), digits);
  }
};

}  // namespace

// ---- lines ----

std::size_t format_candump_line(const CanFrame& f, std::string_view interface, std::span<char> buf) noexcept {
  Out o{buf};
  o.put('(');
  o.time(f.t_ns, 6);
  o.str(") ");
  o.str(interface);
  o.put(' ');
  constexpr std::uint32_t kEff = 0x80000000u, kRtr = 0x40000000u;
  if ((f.id & kEff) != 0)
    o.hex(f.id & 0x1FFFFFFFu, 8);
  else
    o.hex(f.id & 0x7FFu, 3);
  o.put('#');
  if ((f.flags & kCanFd) != 0) {
    o.put('#');
    o.hex(static_cast<std::uint32_t>(((f.flags & kCanFdBrs) ? 1 : 0) | ((f.flags & kCanFdEsi) ? 2 : 0)), 1);
    o.bytes(f.data, std::min<std::size_t>(f.len, 64));
  } else if ((f.id & kRtr) != 0) {
    o.put('R');
    if (f.len > 0) o.dec(std::min<std::size_t>(f.len, 8));
  } else {
    o.bytes(f.data, std::min<std::size_t>(f.len, 8));
  }
  return std::min(o.n, buf.size());
}

Result<CanLogLine> parse_candump_line(std::string_view line, std::string_view where) {
  auto bad = [&](std::string_view what) {
    return fail(ErrorKind::parse, fmt::format("{}: {} (expected a candump -L line: \"(SECONDS.MICROS) IFACE ID#DATA\")", where, what));
  };
  std::array<std::string_view, 3> f;
  if (split(line, f) != 3) return bad("not three fields");
  CanLogLine out;
  if (f[0].size() < 3 || f[0].front() != '(' || f[0].back() != ')' || !parse_time(f[0].substr(1, f[0].size() - 2), 6, out.t_ns))
    return bad("bad timestamp");
  if (f[1].empty() || f[1].size() > 15) return bad("bad interface name");
  out.interface = std::string(f[1]);
  const auto hash = f[2].find('#');
  if (hash == std::string_view::npos) return bad("no '#'");
  const std::string_view id = f[2].substr(0, hash);
  std::string_view rest = f[2].substr(hash + 1);
  std::uint32_t v = 0;
  if ((id.size() != 3 && id.size() != 8) || !parse_int(id, v, 16)) return bad("the id must be 3 or 8 hex digits");
  if (id.size() == 3) {
    if (v > 0x7FF) return bad("standard id above 7FF");
    out.frame.id = v;
  } else {
    if (v > 0x1FFFFFFF) return bad("extended id above 1FFFFFFF");
    out.frame.id = v | 0x80000000u;
  }
  std::size_t len = 0;
  if (!rest.empty() && rest.front() == '#') {  // CAN FD: ##<flags><data>
    rest.remove_prefix(1);
    const int fl = rest.empty() ? -1 : hex_value(rest.front());
    if (fl < 0 || fl > 3) return bad("CAN FD flags must be one hex digit 0..3");
    rest.remove_prefix(1);
    if (!parse_hex_bytes(rest, out.frame.data, 64, len)) return bad("bad CAN FD data");
    out.frame.flags = static_cast<std::uint8_t>(kCanFd | ((fl & 1) ? kCanFdBrs : 0) | ((fl & 2) ? kCanFdEsi : 0));
  } else if (!rest.empty() && (rest.front() == 'R' || rest.front() == 'r')) {
    out.frame.id |= 0x40000000u;
    rest.remove_prefix(1);
    if (!rest.empty() && (!parse_int(rest, len) || len > 8)) return bad("bad RTR length");
  } else if (!parse_hex_bytes(rest, out.frame.data, 8, len)) {
    return bad("bad data (at most 8 bytes as hex pairs)");
  }
  out.frame.len = static_cast<std::uint8_t>(len);
  out.frame.t_ns = out.t_ns;
  return out;
}

Result<HidLogLine> parse_hid_line(std::string_view line, std::string_view where) {
  auto bad = [&](std::string_view what) {
    return fail(ErrorKind::parse, fmt::format("{}: {} (expected \"SECONDS.NANOS TRANSPORT HEX\")", where, what));
  };
  std::array<std::string_view, 3> f;
  if (split(line, f) != 3) return bad("not three fields");
  HidLogLine out;
  if (!parse_time(f[0], 9, out.report.t_ns)) return bad("bad timestamp");
  if (!parse_int(f[1], out.transport)) return bad("bad transport index");
  std::size_t len = 0;
  if (f[2] != "-" && !parse_hex_bytes(f[2], out.report.data, 64, len)) return bad("bad report bytes (at most 64)");
  out.report.len = static_cast<std::uint16_t>(len);
  return out;
}

Result<GpioLogLine> parse_gpio_line(std::string_view line, std::string_view where) {
  auto bad = [&](std::string_view what) {
    return fail(ErrorKind::parse, fmt::format("{}: {} (expected \"SECONDS.NANOS TRANSPORT LINE R|F\")", where, what));
  };
  std::array<std::string_view, 4> f;
  if (split(line, f) != 4) return bad("not four fields");
  GpioLogLine out;
  if (!parse_time(f[0], 9, out.edge.t_ns)) return bad("bad timestamp");
  if (!parse_int(f[1], out.transport)) return bad("bad transport index");
  if (!parse_int(f[2], out.edge.line) || out.edge.line >= 64) return bad("bad line index (0..63)");
  if (f[3] != "R" && f[3] != "F") return bad("the edge must be R or F");
  out.edge.rising = f[3] == "R" ? 1 : 0;
  return out;
}

Result<CycleLine> parse_cycle_line(std::string_view line, std::size_t transports, std::string_view where, unsigned version) {
  CycleLine c;
  const bool v1 = version < 2;
  std::vector<std::string_view> f(transports + (v1 ? 2 : 3));
  if (split(line, f) != f.size())
    return fail(ErrorKind::parse, fmt::format("{}: expected \"WAKE_NS\", one count per transport ({}), LOST{}", where, transports,
                                              v1 ? "" : " and MERGED"));
  if (!parse_int(f[0], c.wake_ns)) return fail(ErrorKind::parse, fmt::format("{}: bad wake time", where));
  c.counts.resize(transports);
  for (std::size_t i = 0; i < transports; ++i)
    if (!parse_int(f[i + 1], c.counts[i]) || c.counts[i] > 4096)
      return fail(ErrorKind::parse, fmt::format("{}: bad count for transport {}", where, i));
  if (!parse_int(f[transports + 1], c.lost)) return fail(ErrorKind::parse, fmt::format("{}: bad lost count", where));
  if (!v1 && !parse_int(f.back(), c.merged)) return fail(ErrorKind::parse, fmt::format("{}: bad merged count", where));
  return c;
}

namespace {
constexpr std::array<std::pair<LinkState, std::string_view>, 6> kLinkNames = {{{LinkState::up, "up"},
                                                                              {LinkState::error_warning, "error_warning"},
                                                                              {LinkState::error_passive, "error_passive"},
                                                                              {LinkState::bus_off, "bus_off"},
                                                                              {LinkState::down, "down"},
                                                                              {LinkState::closed, "closed"}}};
std::string_view link_name(LinkState s) noexcept {
  for (const auto& [k, n] : kLinkNames)
    if (k == s) return n;
  return "up";
}
}  // namespace

Result<LinkLine> parse_link_line(std::string_view line, std::string_view where) {
  auto bad = [&](std::string_view what) {
    return fail(ErrorKind::parse, fmt::format("{}: {} (expected \"WAKE_NS TRANSPORT STATE\", STATE one of up, error_warning, "
                                              "error_passive, bus_off, down, closed)", where, what));
  };
  std::array<std::string_view, 3> f;
  if (split(line, f) != 3) return bad("not three fields");
  LinkLine out;
  if (!parse_int(f[0], out.wake_ns)) return bad("bad wake time");
  if (!parse_int(f[1], out.transport) || out.transport >= 64) return bad("bad transport index (0..63)");
  for (const auto& [k, n] : kLinkNames)
    if (f[2] == n) {
      out.state = k;
      return out;
    }
  return bad("unknown link state");
}

// ---- recorder ----

struct Recorder::Item {
  enum Kind : std::uint8_t { can_frames, hid_reports, gpio_edges, cycle, link_state };  // (not can, hid, gpio: Recorder's functions)
  Kind kind = cycle;
  std::uint16_t transport = 0;
  std::uint32_t lost = 0;
  std::uint32_t merged = 0;
  std::int64_t wake_ns = 0;
  alignas(8) unsigned char payload[std::max({sizeof(CanFrame), sizeof(HidReport), sizeof(GpioEdge)})] = {};
};

Recorder::Recorder(RecorderOptions o, std::vector<RecordedTransport> t)
    : options_(std::move(o)), transports_(std::move(t)), ring_(std::make_unique<SpscRing<Item>>(options_.ring_items)) {
  last_link_.fill(0xFF);
}

Result<std::unique_ptr<Recorder>> Recorder::start(const RecorderOptions& options, std::vector<RecordedTransport> transports) {
  std::error_code ec;
  std::filesystem::create_directories(options.dir, ec);
  if (ec) return fail(ErrorKind::io, fmt::format("--record {}: cannot create the directory: {}", options.dir.string(), ec.message()));
  auto r = std::unique_ptr<Recorder>(new Recorder(options, std::move(transports)));
  auto open = [&](const char* name, std::FILE*& f) -> Result<void> {
    const auto p = options.dir / name;
    f = std::fopen(p.c_str(), "w");
    if (f == nullptr) return fail(ErrorKind::io, fmt::format("{}: cannot write: {}", p.string(), std::strerror(errno)));
    std::setvbuf(f, nullptr, _IOFBF, 1 << 16);
    return {};
  };
  for (auto [name, f] : {std::pair{"can.log", &r->can_}, std::pair{"hid.log", &r->hid_}, std::pair{"gpio.log", &r->gpio_},
                         std::pair{"cycles.log", &r->cycles_f_}, std::pair{"links.log", &r->links_}})
    if (auto ok = open(name, *f); !ok) return std::unexpected(ok.error());
  r->started_wall_ns_ = clock_ns(CLOCK_REALTIME);
  r->started_mono_ns_ = clock_ns(CLOCK_MONOTONIC);
  {
    const auto p = options.dir / "meta.toml";
    std::ofstream m(p);
    m << fmt::format("format = \"{}\"\nversion = {}\nconfig = {}\nrate_hz = {}\nstarted_wall_ns = {}\nstarted_monotonic_ns = {}\n",
                     kRecordingFormat, kRecordingVersion, toml_quoted(options.config), options.rate_hz, r->started_wall_ns_,
                     r->started_mono_ns_);
    for (const auto& t : r->transports_)
      m << fmt::format("\n[[transports]]\nkind = \"{}\"\nname = {}\n", to_string(t.kind), toml_quoted(t.name));
    if (!m) return fail(ErrorKind::io, fmt::format("{}: cannot write", p.string()));
  }
  r->writer_ = std::thread([p = r.get()] { p->writer_loop(); });
  return r;
}

Recorder::~Recorder() { stop(); }

bool Recorder::push(const Item& item) noexcept {
  if (ring_->push(item)) return true;
  ++lost_in_cycle_;
  lost_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

// One ring item per frame / report / edge, its bytes copied into the payload.
template <class T>
void Recorder::push_all(std::uint8_t kind, std::uint16_t transport, std::span<const T> items) noexcept {
  static_assert(sizeof(T) <= sizeof(Item::payload));
  Item it;
  it.kind = static_cast<Item::Kind>(kind);
  it.transport = transport;
  for (const T& x : items) {
    std::memcpy(it.payload, &x, sizeof(x));
    push(it);
  }
}
void Recorder::can(std::uint16_t transport, std::span<const CanFrame> frames) noexcept { push_all(Item::can_frames, transport, frames); }
void Recorder::hid(std::uint16_t transport, std::span<const HidReport> reports) noexcept { push_all(Item::hid_reports, transport, reports); }
void Recorder::gpio(std::uint16_t transport, std::span<const GpioEdge> edges) noexcept { push_all(Item::gpio_edges, transport, edges); }
void Recorder::links(std::span<const LinkState> states, std::int64_t wake_ns) noexcept {
  Item it;
  it.kind = Item::link_state;
  it.wake_ns = wake_ns;
  for (std::size_t t = 0; t < states.size() && t < last_link_.size(); ++t) {
    const auto s = static_cast<std::uint8_t>(states[t]);
    if (s == last_link_[t]) continue;
    it.transport = static_cast<std::uint16_t>(t);
    it.payload[0] = s;
    // A lost change is retried next cycle (and this cycle is marked incomplete).
    if (push(it)) last_link_[t] = s;
  }
}

void Recorder::end_cycle(std::int64_t wake_ns) noexcept {
  Item it;
  it.kind = Item::cycle;
  it.wake_ns = wake_ns;
  it.lost = lost_in_cycle_;
  it.merged = merged_;
  // A lost end marker merges this cycle's items into the next line, which says so (MERGED):
  // the marker is not an item, so it does not count as lost.
  if (ring_->push(it)) {
    lost_in_cycle_ = 0;
    merged_ = 0;
  } else {
    ++merged_;
  }
}

void Recorder::writer_loop() {
  std::vector<std::uint32_t> counts(transports_.size(), 0);
  std::vector<char> line(512);
  std::uint64_t bytes = 0;
  std::int64_t last_flush = clock_ns(CLOCK_MONOTONIC);
  auto flush = [&] {
    for (std::FILE* f : {can_, hid_, gpio_, cycles_f_, links_}) std::fflush(f);
  };
  for (;;) {
    const bool stopping = stop_.load(std::memory_order_acquire);
    std::size_t drained = 0;
    while (Item* it = ring_->front()) {
      if (!truncated_.load(std::memory_order_relaxed) && bytes > options_.max_bytes) truncated_.store(true);
      if (!truncated_.load(std::memory_order_relaxed)) {
        std::size_t n = 0;
        std::FILE* f = nullptr;
        const std::size_t t = it->transport;
        if (it->kind == Item::cycle) {
          Out o{line};
          o.dec(static_cast<std::uint64_t>(std::max<std::int64_t>(it->wake_ns, 0)));
          for (auto& c : counts) {
            o.put(' ');
            o.dec(c);
            c = 0;
          }
          o.put(' ');
          o.dec(it->lost);
          o.put(' ');
          o.dec(it->merged);
          n = std::min(o.n, line.size());
          f = cycles_f_;
          cycles_.fetch_add(1, std::memory_order_relaxed);
        } else if (it->kind == Item::link_state) {
          Out o{line};
          o.dec(static_cast<std::uint64_t>(std::max<std::int64_t>(it->wake_ns, 0)));
          o.put(' ');
          o.dec(t);
          o.put(' ');
          o.str(link_name(static_cast<LinkState>(it->payload[0])));
          n = std::min(o.n, line.size());
          f = links_;
        } else if (t < transports_.size()) {
          Out o{line};
          if (it->kind == Item::can_frames) {
            CanFrame fr;
            std::memcpy(&fr, it->payload, sizeof(fr));
            o.n = format_candump_line(fr, transports_[t].name, line);
            f = can_;
          } else if (it->kind == Item::hid_reports) {
            HidReport r;
            std::memcpy(&r, it->payload, sizeof(r));
            o.time(r.t_ns, 9);
            o.put(' ');
            o.dec(t);
            o.put(' ');
            if (r.len == 0) o.put('-');
            o.bytes(r.data, std::min<std::size_t>(r.len, 64));
            f = hid_;
          } else {
            GpioEdge e;
            std::memcpy(&e, it->payload, sizeof(e));
            o.time(e.t_ns, 9);
            o.put(' ');
            o.dec(t);
            o.put(' ');
            o.dec(e.line);
            o.put(' ');
            o.put(e.rising ? 'R' : 'F');
            f = gpio_;
          }
          n = std::min(o.n, line.size());
          ++counts[t];
          items_.fetch_add(1, std::memory_order_relaxed);
        }
        if (f != nullptr) {
          std::fwrite(line.data(), 1, n, f);
          std::fputc('\n', f);
          bytes += n + 1;
          bytes_.store(bytes, std::memory_order_relaxed);
        }
      }
      ring_->pop();
      ++drained;
    }
    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    if (now - last_flush >= options_.flush_interval_ns) {
      flush();
      last_flush = now;
    }
    if (stopping) break;  // drained after seeing stop: nothing more will come
    if (drained == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  flush();
}

void Recorder::stop() {
  if (!writer_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  writer_.join();
  for (std::FILE** f : {&can_, &hid_, &gpio_, &cycles_f_, &links_}) {
    if (*f != nullptr) std::fclose(*f);
    *f = nullptr;
  }
  std::ofstream m(options_.dir / "meta.toml", std::ios::app);
  const auto c = counters();
  m << fmt::format("\n[summary]\ncycles = {}\nitems = {}\nlost = {}\nbytes = {}\ntruncated = {}\n", c.cycles, c.items, c.lost,
                   c.bytes, c.truncated);
}

RecorderCounters Recorder::counters() const noexcept {
  return {cycles_.load(), items_.load(), lost_.load(), bytes_.load(), truncated_.load()};
}

// ---- replay ----

struct Replay::LineReader {
  std::ifstream in;
  std::string name;
  std::size_t line_no = 0;
  std::string line;
  bool truncated = false;  // the file ended inside a line (the recorder was killed)
  // The next complete line; false at the end.
  bool next() {
    if (!std::getline(in, line)) return false;
    ++line_no;
    if (in.eof()) {  // no newline at the end: a line cut short by a crash
      truncated = true;
      return false;
    }
    return true;
  }
  [[nodiscard]] std::string where() const { return fmt::format("{}:{}", name, line_no); }
};

Replay::~Replay() = default;

Result<std::unique_ptr<Replay>> Replay::open(const std::filesystem::path& dir) {
  auto r = std::unique_ptr<Replay>(new Replay());
  r->dir_ = dir;
  const auto meta_path = dir / "meta.toml";
  toml::table meta;
  try {
    meta = toml::parse_file(meta_path.string());
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: {}", meta_path.string(), e.source().begin.line, e.description()));
  }
  const auto format = meta["format"].value<std::string>();
  if (format == std::string(kRecordingFormatV1)) {
    r->meta_.version = 1;
  } else if (format == std::string(kRecordingFormat)) {
    r->meta_.version = static_cast<unsigned>(meta["version"].value_or(std::int64_t{0}));
    if (r->meta_.version != kRecordingVersion)
      return fail(ErrorKind::invalid, fmt::format("{}: key 'version': must be {} (format \"{}\")", meta_path.string(), kRecordingVersion,
                                                  kRecordingFormat));
  } else {
    return fail(ErrorKind::invalid, fmt::format("{}: key 'format': must be \"{}\" (or \"{}\", an older recording)", meta_path.string(),
                                                kRecordingFormat, kRecordingFormatV1));
  }
  r->meta_.config = meta["config"].value_or(std::string());
  r->meta_.rate_hz = meta["rate_hz"].value_or(1000.0);
  r->meta_.started_wall_ns = meta["started_wall_ns"].value_or(std::int64_t{0});
  if (const toml::array* ts = meta["transports"].as_array()) {
    for (const auto& e : *ts) {
      const toml::table* t = e.as_table();
      const auto kind = t ? (*t)["kind"].value<std::string>() : std::nullopt;
      RecordedTransport rt;
      if (kind == "can") rt.kind = StreamKind::can;
      else if (kind == "hid") rt.kind = StreamKind::hid;
      else if (kind == "gpio") rt.kind = StreamKind::gpio;
      else return fail(ErrorKind::invalid, fmt::format("{}:{}: key 'transports.kind': must be can, hid or gpio", meta_path.string(), e.source().begin.line));
      rt.name = (*t)["name"].value_or(std::string());
      r->meta_.transports.push_back(std::move(rt));
    }
  }
  if (r->meta_.transports.size() > 64) return fail(ErrorKind::invalid, fmt::format("{}: more than 64 transports", meta_path.string()));
  auto open = [&](const char* name, std::unique_ptr<LineReader>& lr) -> Result<void> {
    lr = std::make_unique<LineReader>();
    lr->name = (dir / name).string();
    lr->in.open(dir / name, std::ios::binary);
    if (!lr->in) return fail(ErrorKind::io, fmt::format("{}: cannot read", lr->name));
    return {};
  };
  for (auto [name, lr] : {std::pair{"cycles.log", &r->cycles_r_}, std::pair{"can.log", &r->can_r_}, std::pair{"hid.log", &r->hid_r_},
                          std::pair{"gpio.log", &r->gpio_r_}})
    if (auto ok = open(name, *lr); !ok) return std::unexpected(ok.error());
  if (r->meta_.version >= 2)
    if (auto ok = open("links.log", r->links_r_); !ok) return std::unexpected(ok.error());
  const std::size_t n = r->meta_.transports.size();
  r->links_.assign(n, LinkState::up);
  r->can_.resize(n);
  r->hid_.resize(n);
  r->gpio_.resize(n);
  r->taken_.assign(n, 0);
  return r;
}

Result<bool> Replay::next_cycle() {
  if (!cycles_r_->next()) return false;
  const std::size_t n = meta_.transports.size();
  auto c = parse_cycle_line(cycles_r_->line, n, cycles_r_->where(), meta_.version);
  if (!c) return std::unexpected(c.error());
  cycle_ = std::move(*c);
  // The link states this cycle saw: every link line up to its wake time.
  while (links_r_) {
    if (!next_link_) {
      if (!links_r_->next()) break;
      auto l = parse_link_line(links_r_->line, links_r_->where());
      if (!l) return std::unexpected(l.error());
      if (l->transport >= n)
        return fail(ErrorKind::invalid, fmt::format("{}: transport {}, but the recording has {}", links_r_->where(), l->transport, n));
      next_link_ = *l;
    }
    if (next_link_->wake_ns > cycle_.wake_ns) break;
    links_[next_link_->transport] = next_link_->state;
    next_link_.reset();
  }
  for (std::size_t t = 0; t < n; ++t) {
    can_[t].clear();
    hid_[t].clear();
    gpio_[t].clear();
    taken_[t] = 0;
    const auto& tr = meta_.transports[t];
    for (std::uint32_t k = 0; k < cycle_.counts[t]; ++k) {
      switch (tr.kind) {
        case StreamKind::can: {
          if (!can_r_->next()) return false;  // the log ends inside this cycle: a crash cut it
          auto l = parse_candump_line(can_r_->line, can_r_->where());
          if (!l) return std::unexpected(l.error());
          if (l->interface != tr.name)
            return fail(ErrorKind::invalid, fmt::format("{}: interface '{}', but transport {} of this cycle is '{}'", can_r_->where(),
                                                        l->interface, t, tr.name));
          can_[t].push_back(l->frame);
          break;
        }
        case StreamKind::hid: {
          if (!hid_r_->next()) return false;
          auto l = parse_hid_line(hid_r_->line, hid_r_->where());
          if (!l) return std::unexpected(l.error());
          if (l->transport != t)
            return fail(ErrorKind::invalid, fmt::format("{}: transport {}, but this cycle expects transport {}", hid_r_->where(), l->transport, t));
          hid_[t].push_back(l->report);
          break;
        }
        case StreamKind::gpio: {
          if (!gpio_r_->next()) return false;
          auto l = parse_gpio_line(gpio_r_->line, gpio_r_->where());
          if (!l) return std::unexpected(l.error());
          if (l->transport != t)
            return fail(ErrorKind::invalid, fmt::format("{}: transport {}, but this cycle expects transport {}", gpio_r_->where(), l->transport, t));
          gpio_[t].push_back(l->edge);
          break;
        }
      }
    }
  }
  ++cycles_read_;
  if (!cycle_.complete()) {
    if (incomplete_ == 0) first_incomplete_wake_ = cycle_.wake_ns;
    ++incomplete_;
  }
  return true;
}

std::span<const CanFrame> Replay::can(std::size_t t) const noexcept { return t < can_.size() ? std::span<const CanFrame>(can_[t]) : std::span<const CanFrame>(); }
std::span<const HidReport> Replay::hid(std::size_t t) const noexcept { return t < hid_.size() ? std::span<const HidReport>(hid_[t]) : std::span<const HidReport>(); }
std::span<const GpioEdge> Replay::gpio(std::size_t t) const noexcept { return t < gpio_.size() ? std::span<const GpioEdge>(gpio_[t]) : std::span<const GpioEdge>(); }

template <class T>
std::size_t hand_out(std::span<const T> all, std::size_t& taken, std::span<T> out) noexcept {
  const std::size_t k = std::min(out.size(), all.size() - std::min(taken, all.size()));
  std::copy_n(all.begin() + static_cast<std::ptrdiff_t>(taken), k, out.begin());
  taken += k;
  return k;
}

struct ReplayCan final : CanTransport {
  ReplayCan(Replay& r, std::size_t t) : r_(r), t_(t) {}
  std::size_t receive(std::span<CanFrame> out) noexcept override { return hand_out(r_.can(t_), r_.taken_[t_], out); }
  bool send(const CanFrame&) noexcept override { return true; }  // a replay talks to nobody
  [[nodiscard]] LinkState state() const noexcept override { return r_.link_state(t_); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return {}; }
  Replay& r_;
  std::size_t t_;
};
struct ReplayHid final : HidTransport {
  ReplayHid(Replay& r, std::size_t t) : r_(r), t_(t) {}
  std::size_t receive(std::span<HidReport> out) noexcept override { return hand_out(r_.hid(t_), r_.taken_[t_], out); }
  [[nodiscard]] LinkState state() const noexcept override { return r_.link_state(t_); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return {}; }
  Replay& r_;
  std::size_t t_;
};
struct ReplayGpio final : GpioTransport {
  ReplayGpio(Replay& r, std::size_t t) : r_(r), t_(t) {}
  std::size_t receive(std::span<GpioEdge> out) noexcept override { return hand_out(r_.gpio(t_), r_.taken_[t_], out); }
  [[nodiscard]] LinkState state() const noexcept override { return r_.link_state(t_); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return {}; }
  Replay& r_;
  std::size_t t_;
};

std::unique_ptr<CanTransport> Replay::can_transport(std::size_t t) { return std::make_unique<ReplayCan>(*this, t); }
std::unique_ptr<HidTransport> Replay::hid_transport(std::size_t t) { return std::make_unique<ReplayHid>(*this, t); }
std::unique_ptr<GpioTransport> Replay::gpio_transport(std::size_t t) { return std::make_unique<ReplayGpio>(*this, t); }

}  // namespace osteon
