// The operator page's server: Boost.Beast HTTP + WebSocket on one io_context thread. All of
// Beast and Asio is compiled here, in this one file (their compile cost is paid once per
// configuration); the header shows none of it.
#include <osteon/web/server.hpp>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <sys/random.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

namespace osteon {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

std::string lower(std::string_view s) {
  std::string r(s);
  std::ranges::transform(r, r.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return r;
}

// Constant time in the length of `want`: the token is not guessable byte by byte.
bool same_token(std::string_view got, std::string_view want) {
  unsigned diff = got.size() == want.size() ? 0U : 1U;
  for (std::size_t i = 0; i < want.size(); ++i)
    diff |= static_cast<unsigned>(static_cast<unsigned char>(want[i]) ^
                                  static_cast<unsigned char>(i < got.size() ? got[i] : '\0'));
  return diff == 0;
}

bool ip_literal(std::string_view host) {
  unsigned char buf[16];
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    return inet_pton(AF_INET6, std::string(host.substr(1, host.size() - 2)).c_str(), buf) == 1;
  return inet_pton(AF_INET, std::string(host).c_str(), buf) == 1;
}

std::string_view mime(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

std::optional<std::string> read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) return std::nullopt;
  std::ostringstream ss;
  ss << f.rdbuf();
  return std::move(ss).str();
}

// `rel` under `root`, or nothing when it leaves it (.., symbolic links pointing out).
std::optional<std::filesystem::path> under(const std::filesystem::path& root, std::string_view rel) {
  if (rel.find("..") != std::string_view::npos || rel.find('\0') != std::string_view::npos) return std::nullopt;
  std::error_code ec;
  const auto base = std::filesystem::weakly_canonical(root, ec);
  if (ec) return std::nullopt;
  auto full = std::filesystem::weakly_canonical(base / std::string(rel), ec);
  if (ec) return std::nullopt;
  const auto b = base.string() + "/";
  if (full.string().compare(0, b.size(), b) != 0) return std::nullopt;
  if (!std::filesystem::is_regular_file(full, ec)) return std::nullopt;
  return full;
}

std::string filter_text(const FilterConfig& f) {
  switch (f.kind) {
    case FilterKind::none: return "none";
    case FilterKind::lowpass: return fmt::format("low-pass {:g} Hz", f.cutoff_hz);
    case FilterKind::one_euro:
      return fmt::format("one-euro {:g} Hz, beta {:g}, d {:g} Hz", f.min_cutoff_hz, f.beta, f.d_cutoff_hz);
  }
  return "?";
}

std::string_view kind_text(ChannelKind k) {
  switch (k) {
    case ChannelKind::absolute: return "absolute";
    case ChannelKind::incremental: return "incremental";
    case ChannelKind::angle: return "angle";
  }
  return "?";
}

std::string_view health_text(ChannelHealth h) {
  switch (h) {
    case ChannelHealth::unseen: return "unseen";
    case ChannelHealth::fresh: return "fresh";
    case ChannelHealth::stale: return "stale";
    case ChannelHealth::faulted: return "faulted";
  }
  return "?";
}

constexpr double kDeg = 180.0 / std::numbers::pi;

}  // namespace

class WsSession;

class WebServer::Impl {
 public:
  Impl(Pipeline& p, SnapshotChannel& ch, WebOptions o) : p_(p), ch_(ch), o_(std::move(o)) {}

  Result<void> open() {
    beast::error_code ec;
    const auto addr = net::ip::make_address(o_.listen.address, ec);
    if (ec) return fail(ErrorKind::invalid, fmt::format("web: \"{}\": not an IP address", o_.listen.address));
    const tcp::endpoint ep(addr, o_.listen.port);
    acceptor_.open(ep.protocol(), ec);
    if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) acceptor_.bind(ep, ec);
    if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
    if (ec)
      return fail(ErrorKind::io, fmt::format("web: cannot listen on {}: {}", endpoint_text(o_.listen.address, o_.listen.port),
                                             ec.message()));
    port_ = acceptor_.local_endpoint().port();
    // The Host values this server answers to (DNS rebinding: a name that is not ours is refused).
    const std::string a = endpoint_text(o_.listen.address, port_);
    hosts_.insert(lower(a));
    any_ip_ = addr.is_unspecified();
    if (addr.is_loopback() || any_ip_)
      for (const char* h : {"localhost", "127.0.0.1", "[::1]"}) hosts_.insert(fmt::format("{}:{}", h, port_));
    return {};
  }

  static std::string endpoint_text(const std::string& addr, std::uint16_t port) {
    return addr.find(':') != std::string::npos ? fmt::format("[{}]:{}", addr, port) : fmt::format("{}:{}", addr, port);
  }

  void run() {
    accept();
    tick();
    thread_ = std::thread([this] { ioc_.run(); });
  }

  void stop() {
    if (stopped_.exchange(true)) return;
    // On the server's thread: no new connection, every client closed, then the thread ends
    // (what is still pending is destroyed with the io_context).
    net::post(ioc_, [this] {
      beast::error_code ec;
      acceptor_.close(ec);
      ticker_.cancel();
      close_all();
      ioc_.stop();
    });
    if (thread_.joinable()) thread_.join();
  }

  // ---- requests ----
  // True when the request's Host is one of ours and its Origin (if any) is that host's.
  [[nodiscard]] bool allowed(const http::request<http::string_body>& req) const {
    const auto h = req.find(http::field::host);
    if (h == req.end()) return false;
    const std::string host = lower(h->value());
    bool ok = hosts_.contains(host);
    if (!ok && any_ip_) {
      const auto colon = host.rfind(':');
      ok = colon != std::string::npos && host.substr(colon + 1) == std::to_string(port_) &&
           ip_literal(std::string_view(host).substr(0, colon));
    }
    if (!ok) return false;
    const auto o = req.find(http::field::origin);
    return o == req.end() || lower(o->value()) == "http://" + host;
  }

  http::response<http::string_body> handle(const http::request<http::string_body>& req) {
    auto reply = [&](http::status s, std::string body, std::string_view type) {
      http::response<http::string_body> r{s, req.version()};
      r.set(http::field::server, "osteon");
      r.set(http::field::content_type, type);
      r.set(http::field::cache_control, "no-store");
      r.set("X-Content-Type-Options", "nosniff");
      r.set("Content-Security-Policy",
            "default-src 'self'; connect-src 'self'; img-src 'self' data:; frame-ancestors 'none'");
      r.keep_alive(req.keep_alive());
      r.body() = std::move(body);
      r.prepare_payload();
      return r;
    };
    auto error = [&](http::status s, std::string_view msg) {
      return reply(s, nlohmann::json{{"error", msg}}.dump() + "\n", "application/json");
    };
    requests_.fetch_add(1, std::memory_order_relaxed);
    if (!allowed(req)) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      return error(http::status::forbidden, "Host or Origin not allowed");
    }
    const std::string target(req.target());
    const std::string path = target.substr(0, target.find('?'));
    if (req.method() == http::verb::post && path == "/api/capture-zero") return capture(req, reply, error);
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return error(http::status::method_not_allowed, "read-only: GET only (but POST /api/capture-zero)");
    if (path == "/api/meta") return reply(http::status::ok, meta(), "application/json");
    if (path == "/api/snapshot") {
      std::string s = last_update_ ? *last_update_ : std::string("null");
      return reply(http::status::ok, std::move(s), "application/json");
    }
    std::optional<std::filesystem::path> file;
    if (path == "/" || path == "/index.html")
      file = under(o_.page_dir, "index.html");
    else if (path.starts_with("/three/"))
      file = under(o_.three_dir, path.substr(7));
    else if (path.size() > 1)
      file = under(o_.page_dir, path.substr(1));
    if (!file) return error(http::status::not_found, fmt::format("{}: not found", path));
    auto body = read_file(*file);
    if (!body) return error(http::status::not_found, fmt::format("{}: cannot read", path));
    return reply(http::status::ok, std::move(*body), mime(*file));
  }

  template <class Reply, class Error>
  http::response<http::string_body> capture(const http::request<http::string_body>& req, Reply& reply, Error& error) {
    const auto t = req.find("X-Osteon-Token");
    if (t == req.end() || !same_token(t->value(), token_)) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      return error(http::status::forbidden, "capture-zero needs the token osteon printed on its stderr at start");
    }
    ch_.take();
    if (ch_.published() == 0) return error(http::status::conflict, "no cycle ran yet");
    auto n = p_.capture_zero(ch_.front());
    if (!n) return error(http::status::conflict, n.error().message);
    captures_.fetch_add(1, std::memory_order_relaxed);
    return reply(http::status::ok,
                 nlohmann::json{{"captured", *n}, {"file", p_.mannequin().calibration_file.string()}}.dump() + "\n",
                 "application/json");
  }

  // What does not change per cycle: names, rest pose, limits, filters, transports.
  std::string meta() const {
    const SkeletonModel& m = p_.model();
    using J = nlohmann::json;
    J bones = J::array();
    for (std::size_t b = 0; b < m.bone_count; ++b) {
      const auto& rp = m.rest_world_position[b];
      const auto& rq = m.rest_world_rotation[b];
      bones.push_back({{"name", m.bone_names[b]},
                       {"parent", m.parent[b] < 0 ? J(nullptr) : J(m.bone_names[static_cast<std::size_t>(m.parent[b])])},
                       {"rest_position", {rp.x, rp.y, rp.z}},
                       {"rest_orientation", {rq.w, rq.x, rq.y, rq.z}}});
    }
    J channels = J::array();
    for (std::size_t c = 0; c < m.channel_count; ++c) {
      const ChannelCalibration& cal = m.channels[c];
      channels.push_back({{"name", m.channel_names[c]},
                          {"kind", kind_text(cal.kind)},
                          {"counts_per_rev", cal.counts_per_rev},
                          {"zero_offset", cal.zero_offset},
                          {"stale_timeout_ms", static_cast<double>(cal.stale_timeout_ns) * 1e-6},
                          {"filter", filter_text(cal.filter)}});
    }
    J dofs = J::array();
    for (std::size_t j = 0; j < m.joint_count; ++j) {
      const JointDef& jd = m.joints[j];
      for (std::size_t d = 0; d < jd.dofs; ++d) {
        const std::size_t dof = jd.first_dof + d;
        J inputs = J::array();
        for (std::size_t t = 0; t < m.term_count; ++t)
          if (m.terms[t].dof == dof) inputs.push_back({{"channel", m.terms[t].channel}, {"gain", m.terms[t].gain}});
        static constexpr std::array<std::string_view, 3> kType{"hinge", "universal", "ball"};
        dofs.push_back({{"index", dof},
                        {"joint", m.bone_names[jd.bone]},
                        {"dof", d},
                        {"type", kType[static_cast<std::size_t>(jd.type) - 1]},
                        {"axis", {jd.axes[d].x, jd.axes[d].y, jd.axes[d].z}},
                        {"lower_deg", jd.lower[d] * kDeg},
                        {"upper_deg", jd.upper[d] * kDeg},
                        {"neutral_deg", jd.neutral[d] * kDeg},
                        {"inputs", inputs}});
      }
    }
    J transports = J::array();
    for (const auto& s : p_.mannequin().sources) transports.push_back(s->describe());
    return J{{"source", p_.mannequin().source},
             {"rate_hz", p_.mannequin().loop.rate_hz},
             {"update_hz", o_.update_hz},
             {"calibration_file", p_.mannequin().calibration_file.string()},
             {"bones", bones},
             {"channels", channels},
             {"dofs", dofs},
             {"transports", transports}}
               .dump();
  }

  // ---- updates ----
  void tick() {
    // On a fixed schedule (no drift when a tick is late); a tick later than a period starts over.
    const auto period = std::chrono::microseconds(static_cast<std::int64_t>(1e6 / o_.update_hz));
    next_tick_ = std::max(next_tick_ + period, Clock::now());
    ticker_.expires_at(next_tick_);
    ticker_.async_wait([this](beast::error_code ec) {
      if (ec || stopped_.load()) return;
      if (ch_.take()) {
        last_update_ = std::make_shared<const std::string>(encode(ch_.front()));
        updates_.fetch_add(1, std::memory_order_relaxed);
        broadcast(last_update_);
      }
      tick();
    });
  }

  // One cycle's snapshot as the page reads it (web/page/app.js: onUpdate).
  std::string encode(const CycleSnapshot& s) {
    // The loop's rate, measured over the last second or so of snapshots.
    const auto now = Clock::now();
    if (rate_t0_ == Clock::time_point{} || s.loop.cycles < rate_cycles0_) {
      rate_t0_ = now;
      rate_cycles0_ = s.loop.cycles;
      rate_tns0_ = s.t_ns;
    } else if (s.t_ns - rate_tns0_ >= 500'000'000) {
      measured_hz_ = static_cast<double>(s.loop.cycles - rate_cycles0_) * 1e9 / static_cast<double>(s.t_ns - rate_tns0_);
      rate_t0_ = now;
      rate_cycles0_ = s.loop.cycles;
      rate_tns0_ = s.t_ns;
    }
    fmt::memory_buffer b;
    auto out = std::back_inserter(b);
    fmt::format_to(out, R"({{"seq":{},"t_ns":{},"wall_ns":{},"status":{},"stale":{},"faulted":{},"clamped":{},"bones":[)",
                   s.seq, s.t_ns, s.wall_ns, s.status, s.stale_channels, s.faulted_channels, s.clamped_dofs);
    for (std::size_t i = 0; i < s.bone_count; ++i) {
      const auto& bs = s.bones[i];
      fmt::format_to(out, "{}[{:.6g},{:.6g},{:.6g},{:.7g},{:.7g},{:.7g},{:.7g},{}]", i ? "," : "", bs.position[0],
                     bs.position[1], bs.position[2], bs.orientation[0], bs.orientation[1], bs.orientation[2],
                     bs.orientation[3], bs.flags);
    }
    fmt::format_to(out, R"(],"dof":[)");
    for (std::size_t i = 0; i < s.dof_count; ++i) fmt::format_to(out, "{}{:.4f}", i ? "," : "", s.dof[i] * kDeg);
    fmt::format_to(out, R"(],"channels":[)");
    for (std::size_t i = 0; i < s.channel_count; ++i) {
      const auto& c = s.channels[i];
      const double age_ms = c.last_ns == 0 ? -1.0 : static_cast<double>(s.t_ns - c.last_ns) * 1e-6;
      fmt::format_to(out, R"({}[{:.6g},{:.4f},{:.4f},{:.1f},"{}"])", i ? "," : "", c.raw, c.angle * kDeg,
                     c.filtered * kDeg, age_ms, health_text(c.health));
    }
    fmt::format_to(out, R"(],"transports":[)");
    for (std::size_t i = 0; i < s.transport_count; ++i) {
      const auto& t = s.transports[i];
      fmt::format_to(out, R"({}{{"state":"{}","received":{},"dropped":{},"errors":{},"reconnects":{},"crc":{},"repeated":{},"skipped":{},"readings":{}}})",
                     i ? "," : "", link_state_name(t.state), t.link.received, t.link.dropped, t.link.errors,
                     t.link.reconnects, t.integrity.corrupted, t.integrity.repeated, t.integrity.skipped, t.readings);
    }
    const auto& l = s.loop;
    fmt::format_to(out,
                   R"(],"loop":{{"cycles":{},"overruns":{},"readings":{},"latency_ns":{},"worst_latency_ns":{},"worst_cycle_ns":{},"rate_hz":{},"measured_hz":{:.1f},"histogram":[)",
                   l.cycles, l.overruns, l.readings, l.latency_ns, l.worst_latency_ns, l.worst_cycle_ns, l.rate_hz,
                   measured_hz_);
    for (std::size_t k = 0; k < l.latency_histogram.size(); ++k)
      fmt::format_to(out, "{}{}", k ? "," : "", l.latency_histogram[k]);
    fmt::format_to(out, R"(]}},"web":{{"clients":{},"sent":{},"skipped":{},"dropped_clients":{}}}}})",
                   clients_.size(), sent_.load(std::memory_order_relaxed), skipped_.load(std::memory_order_relaxed),
                   dropped_clients_.load(std::memory_order_relaxed));
    return fmt::to_string(b);
  }

  void broadcast(const std::shared_ptr<const std::string>& msg);
  void add(const std::shared_ptr<WsSession>& s) { clients_.push_back(s); }
  void remove(const WsSession* s) {
    std::erase_if(clients_, [&](const std::shared_ptr<WsSession>& c) { return c.get() == s; });
  }
  void close_all();
  void accept();

  Pipeline& p_;
  SnapshotChannel& ch_;
  WebOptions o_;
  std::string token_;
  net::io_context ioc_{1};
  tcp::acceptor acceptor_{ioc_};
  net::steady_timer ticker_{ioc_};
  std::thread thread_;
  std::atomic<bool> stopped_{false};
  std::uint16_t port_ = 0;
  std::set<std::string> hosts_;
  bool any_ip_ = false;
  std::vector<std::shared_ptr<WsSession>> clients_;  // the io thread's
  std::shared_ptr<const std::string> last_update_;
  Clock::time_point next_tick_{};
  Clock::time_point rate_t0_{};
  std::uint64_t rate_cycles0_ = 0;
  std::int64_t rate_tns0_ = 0;
  double measured_hz_ = 0.0;
  std::atomic<std::uint64_t> requests_{0}, refused_{0}, updates_{0}, sent_{0}, skipped_{0}, dropped_clients_{0},
      captures_{0}, client_count_{0};
};

// One browser's WebSocket: at most one send in flight; what comes from the browser is read and
// ignored (control frames: ping, close).
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, WebServer::Impl& s) : ws_(std::move(socket)), s_(s) {
    // A fixed, small send buffer (no autotuning to megabytes): a browser that stops reading
    // holds up its own send within a few updates, not after a minute of stale ones.
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(net::socket_base::send_buffer_size(64 * 1024), ec);
  }

  void run(http::request<http::string_body> req) {
    req_ = std::move(req);  // kept until the handshake's answer went out
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& r) { r.set(http::field::server, "osteon"); }));
    ws_.read_message_max(4096);
    ws_.async_accept(req_, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      if (self->s_.stopped_.load() || self->s_.clients_.size() >= self->s_.o_.max_clients) {
        self->close();
        return;
      }
      self->s_.add(self);
      self->s_.client_count_.store(self->s_.clients_.size(), std::memory_order_relaxed);
      if (self->s_.last_update_) self->send(self->s_.last_update_);
      self->read();
    });
  }

  void send(const std::shared_ptr<const std::string>& msg) {
    if (closed_) return;
    if (writing_) {
      s_.skipped_.fetch_add(1, std::memory_order_relaxed);
      if (Clock::now() - write_started_ > std::chrono::milliseconds(s_.o_.stall_timeout_ms)) {
        s_.dropped_clients_.fetch_add(1, std::memory_order_relaxed);
        close();
      }
      return;
    }
    writing_ = true;
    write_started_ = Clock::now();
    out_ = msg;
    ws_.text(true);
    ws_.async_write(net::buffer(*out_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->writing_ = false;
      self->out_.reset();
      if (ec) return self->close();
      self->s_.sent_.fetch_add(1, std::memory_order_relaxed);
    });
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
    s_.remove(this);
    s_.client_count_.store(s_.clients_.size(), std::memory_order_relaxed);
  }

 private:
  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      if (ec) return self->close();
      self->in_.consume(n);
      self->read();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  WebServer::Impl& s_;
  http::request<http::string_body> req_;
  beast::flat_buffer in_;
  std::shared_ptr<const std::string> out_;
  bool writing_ = false, closed_ = false;
  Clock::time_point write_started_{};
};

void WebServer::Impl::broadcast(const std::shared_ptr<const std::string>& msg) {
  const auto clients = clients_;  // send() may remove a client
  for (const auto& c : clients) c->send(msg);
}

void WebServer::Impl::close_all() {
  const auto clients = clients_;
  for (const auto& c : clients) c->close();
}

// One HTTP connection: requests one after the other (keep-alive) until it upgrades to a
// WebSocket (/ws) or closes.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, WebServer::Impl& s) : stream_(std::move(socket)), s_(s) {}
  void read() {
    parser_.emplace();
    parser_->body_limit(4096);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buf_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->on_request(self->parser_->release());
    });
  }

 private:
  void on_request(http::request<http::string_body> req) {
    // A WebSocket upgrade to /ws from an allowed Host and Origin becomes a client; any other
    // request (a refused upgrade too) gets its HTTP answer (403 for Host / Origin).
    if (websocket::is_upgrade(req) && req.target() == "/ws" && s_.allowed(req) && !s_.stopped_.load()) {
      s_.requests_.fetch_add(1, std::memory_order_relaxed);
      std::make_shared<WsSession>(stream_.release_socket(), s_)->run(std::move(req));
      return;
    }
    auto res = std::make_shared<http::response<http::string_body>>(s_.handle(req));
    if (req.method() == http::verb::head) res->body().clear();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec) return;
      if (!res->keep_alive()) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->read();
    });
  }

  beast::tcp_stream stream_;
  WebServer::Impl& s_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void WebServer::Impl::accept() {
  acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec || stopped_.load()) return;
    std::make_shared<HttpSession>(std::move(socket), *this)->read();
    accept();
  });
}

// ---- WebServer ----

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WebServer::~WebServer() { stop(); }

Result<std::unique_ptr<WebServer>> WebServer::start(Pipeline& pipeline, SnapshotChannel& snapshots, WebOptions o) noexcept {
  try {
    if (o.page_dir.empty()) o.page_dir = default_page_dir();
    if (o.three_dir.empty()) o.three_dir = "/usr/share/javascript/three";
    if (!std::filesystem::exists(o.page_dir / "index.html"))
      return fail(ErrorKind::io, fmt::format("web: {}: the page is missing (index.html)", o.page_dir.string()));
    if (!(o.update_hz >= 1.0 && o.update_hz <= 200.0)) return fail(ErrorKind::invalid, "web: update_hz must be 1..200");
    auto impl = std::make_unique<Impl>(pipeline, snapshots, std::move(o));
    impl->token_ = impl->o_.token.empty() ? new_web_token() : impl->o_.token;
    if (auto ok = impl->open(); !ok) return std::unexpected(ok.error());
    impl->run();
    return std::unique_ptr<WebServer>(new WebServer(std::move(impl)));
  } catch (const std::exception& e) {
    return fail(ErrorKind::internal, fmt::format("web: {}", e.what()));
  }
}

void WebServer::stop() noexcept {
  try {
    if (impl_) impl_->stop();
  } catch (...) {  // NOLINT(bugprone-empty-catch): stopping is best effort; the thread is joined above
  }
}

std::uint16_t WebServer::port() const noexcept { return impl_->port_; }
const std::string& WebServer::token() const noexcept { return impl_->token_; }
std::string WebServer::url() const {
  return fmt::format("http://{}/", Impl::endpoint_text(impl_->o_.listen.address, impl_->port_));
}

WebCounters WebServer::counters() const noexcept {
  const Impl& i = *impl_;
  WebCounters c;
  c.requests = i.requests_.load(std::memory_order_relaxed);
  c.refused = i.refused_.load(std::memory_order_relaxed);
  c.updates = i.updates_.load(std::memory_order_relaxed);
  c.sent = i.sent_.load(std::memory_order_relaxed);
  c.skipped = i.skipped_.load(std::memory_order_relaxed);
  c.dropped_clients = i.dropped_clients_.load(std::memory_order_relaxed);
  c.clients = i.client_count_.load(std::memory_order_relaxed);
  c.captures = i.captures_.load(std::memory_order_relaxed);
  return c;
}

std::filesystem::path default_page_dir() {
#ifdef OSTEON_INSTALLED_WEB
  if (std::filesystem::exists(std::filesystem::path(OSTEON_INSTALLED_WEB) / "index.html")) return OSTEON_INSTALLED_WEB;
#endif
#ifdef OSTEON_SOURCE_WEB
  return OSTEON_SOURCE_WEB;
#else
  return {};
#endif
}

std::string new_web_token() {
  std::array<unsigned char, 16> r{};
  std::size_t got = 0;
  while (got < r.size()) {
    const ssize_t n = getrandom(r.data() + got, r.size() - got, 0);
    if (n <= 0) throw std::runtime_error("getrandom failed");
    got += static_cast<std::size_t>(n);
  }
  std::string s;
  for (unsigned char ch : r) s += fmt::format("{:02x}", ch);
  return s;
}

}  // namespace osteon
