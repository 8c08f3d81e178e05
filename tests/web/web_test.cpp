// The operator page's server (osteon::web) from outside, over loopback with plain sockets (an
// HTTP / WebSocket client the project did not build on Beast): the Host and Origin checks, the
// capture-zero token, and a client that stops reading (it never holds up the other clients, the
// server thread or the cycle). The browser tests are tests/web/browser_test.mjs.
#include "web_fixture.hpp"

#include <osteon/web/server.hpp>

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>
#include <thread>

namespace osteon {
namespace {

using namespace std::chrono_literals;

int connect_to(std::uint16_t port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void send_all(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
    ASSERT_GT(n, 0);
    off += static_cast<std::size_t>(n);
  }
}

// Reads until the end of the headers and then `Content-Length` bytes (or until closed, 5 s).
std::string read_response(int fd) {
  std::string r;
  char buf[4096];
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < until) {
    const auto end = r.find("\r\n\r\n");
    if (end != std::string::npos) {
      const auto cl = r.find("Content-Length: ");
      if (cl == std::string::npos || cl > end) return r;
      const std::size_t len = std::stoul(r.substr(cl + 16));
      if (r.size() >= end + 4 + len) return r;
    }
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    r.append(buf, static_cast<std::size_t>(n));
  }
  return r;
}

int status_of(const std::string& response) {
  return response.size() > 12 && response.starts_with("HTTP/1.") ? std::stoi(response.substr(9, 3)) : -1;
}

std::string request(std::uint16_t port, const std::string& text) {
  const int fd = connect_to(port);
  if (fd < 0) return {};
  send_all(fd, text);
  std::string r = read_response(fd);
  ::close(fd);
  return r;
}

std::string get(std::uint16_t port, const std::string& target, const std::string& host, const std::string& extra = "") {
  return request(port, "GET " + target + " HTTP/1.1\r\nHost: " + host + "\r\n" + extra + "Connection: close\r\n\r\n");
}

std::string upgrade_text(std::uint16_t port, const std::string& extra) {
  return "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
         "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
         "Sec-WebSocket-Version: 13\r\n" + extra + "\r\n";
}

// A WebSocket client that has done its handshake (-1 when refused).
int ws_connect(std::uint16_t port, const std::string& extra = "", int rcvbuf = 0) {
  const int fd = connect_to(port, rcvbuf);
  if (fd < 0) return -1;
  send_all(fd, upgrade_text(port, extra));
  std::string r;
  char ch = 0;
  while (r.find("\r\n\r\n") == std::string::npos && ::recv(fd, &ch, 1, 0) == 1) r += ch;  // not one byte more
  if (status_of(r) != 101) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Counts the server's (unmasked) WebSocket messages on `fd` for `d`; keeps the last one.
struct WsReader {
  int fd;
  std::string buf, last;
  std::size_t messages = 0;
  void read_for(std::chrono::milliseconds d) {
    const auto until = std::chrono::steady_clock::now() + d;
    char tmp[65536];
    while (std::chrono::steady_clock::now() < until) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::recv(fd, tmp, sizeof tmp, 0);
      if (n <= 0) return;
      buf.append(tmp, static_cast<std::size_t>(n));
      for (;;) {  // whole frames off the front
        if (buf.size() < 2) break;
        std::size_t len = static_cast<unsigned char>(buf[1]) & 0x7fU, head = 2;
        if (len == 126) {
          if (buf.size() < 4) break;
          len = (static_cast<std::size_t>(static_cast<unsigned char>(buf[2])) << 8U) | static_cast<unsigned char>(buf[3]);
          head = 4;
        } else if (len == 127) {
          if (buf.size() < 10) break;
          len = 0;
          for (int i = 0; i < 8; ++i) len = (len << 8U) | static_cast<unsigned char>(buf[2 + static_cast<std::size_t>(i)]);
          head = 10;
        }
        if (buf.size() < head + len) break;
        if ((static_cast<unsigned char>(buf[0]) & 0x0fU) == 1) {
          ++messages;
          last = buf.substr(head, len);
        }
        buf.erase(0, head + len);
      }
    }
  }
};

class WebServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("osteon-web-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (server_) server_->stop();
    if (p_) p_->stop();
    std::filesystem::remove_all(dir_);
  }
  void start(WebOptions wo = {}) {
    auto p = Pipeline::parse(test::web_fixture_config(dir_ / "calibration.toml"), "<web test>", ".", &transports_);
    ASSERT_TRUE(p) << p.error().message;
    p_ = std::move(*p);
    auto reader = p_->add_snapshot_reader();
    ASSERT_TRUE(reader);
    if (wo.listen.port == 0) wo.listen = {"127.0.0.1", 0};
    auto s = WebServer::start(*p_, **reader, wo);
    ASSERT_TRUE(s) << s.error().message;
    server_ = std::move(*s);
    ASSERT_TRUE(p_->start());
    port_ = server_->port();
    host_ = "127.0.0.1:" + std::to_string(port_);
  }
  std::filesystem::path dir_;
  test::SwitchableMockTransports transports_;
  std::unique_ptr<Pipeline> p_;
  std::unique_ptr<WebServer> server_;
  std::uint16_t port_ = 0;
  std::string host_;
};

TEST_F(WebServerTest, ServesThePageAndItsMetaOnlyToItsOwnHostAndOrigin) {
  start();
  const std::string page = get(port_, "/", host_);
  EXPECT_EQ(status_of(page), 200) << page;
  EXPECT_NE(page.find("<title>osteon"), std::string::npos);
  EXPECT_EQ(status_of(get(port_, "/", "localhost:" + std::to_string(port_))), 200);
  EXPECT_EQ(status_of(get(port_, "/three/build/three.module.js", host_)), 200);
  const std::string meta = get(port_, "/api/meta", host_);
  EXPECT_EQ(status_of(meta), 200);
  EXPECT_NE(meta.find("\"thigh_l\""), std::string::npos) << meta.substr(0, 400);
  // DNS rebinding: a name that is not ours; a port that is not ours; no Host at all.
  EXPECT_EQ(status_of(get(port_, "/", "evil.example:" + std::to_string(port_))), 403);
  EXPECT_EQ(status_of(get(port_, "/api/meta", "127.0.0.1:1")), 403);
  EXPECT_EQ(status_of(request(port_, "GET / HTTP/1.0\r\n\r\n")), 403);
  // Another site's page: its Origin.
  EXPECT_EQ(status_of(get(port_, "/api/meta", host_, "Origin: http://evil.example\r\n")), 403);
  EXPECT_EQ(status_of(get(port_, "/api/meta", host_, "Origin: http://" + host_ + "\r\n")), 200);
  // Out of the page's folder.
  EXPECT_EQ(status_of(get(port_, "/../CMakeLists.txt", host_)), 404);
  EXPECT_EQ(status_of(get(port_, "/three/../../../etc/passwd", host_)), 404);
  // The WebSocket upgrade: the same checks.
  EXPECT_EQ(status_of(request(port_, upgrade_text(port_, "Origin: http://evil.example\r\n"))), 403);
  const int ws = ws_connect(port_, "Origin: http://" + host_ + "\r\n");
  ASSERT_GE(ws, 0);
  WsReader r{ws};
  r.read_for(500ms);
  EXPECT_GT(r.messages, 0U);
  EXPECT_NE(r.last.find("\"bones\":[["), std::string::npos) << r.last.substr(0, 200);
  ::close(ws);
  EXPECT_EQ(server_->counters().refused, 5U);  // the Host and Origin refusals above
}

TEST_F(WebServerTest, CaptureZeroIsRefusedWithoutTheTokenAndAppliedWithIt) {
  start();
  std::this_thread::sleep_for(300ms);  // readings on every channel
  const auto post = [&](const std::string& extra) {
    return request(port_, "POST /api/capture-zero HTTP/1.1\r\nHost: " + host_ + "\r\n" + extra +
                              "Content-Length: 0\r\nConnection: close\r\n\r\n");
  };
  const auto file = dir_ / "calibration.toml";
  EXPECT_EQ(status_of(post("")), 403);
  EXPECT_EQ(status_of(post("X-Osteon-Token: " + std::string(32, '0') + "\r\n")), 403);
  EXPECT_EQ(status_of(post("X-Osteon-Token: " + server_->token().substr(0, 31) + "\r\n")), 403);
  EXPECT_FALSE(std::filesystem::exists(file));
  EXPECT_DOUBLE_EQ(p_->model().channels[0].zero_offset, 2048.0);
  // The right token, but from another site's page.
  EXPECT_EQ(status_of(post("Origin: http://evil.example\r\nX-Osteon-Token: " + server_->token() + "\r\n")), 403);
  EXPECT_FALSE(std::filesystem::exists(file));

  const std::string ok = post("X-Osteon-Token: " + server_->token() + "\r\n");
  ASSERT_EQ(status_of(ok), 200) << ok;
  EXPECT_NE(ok.find("\"captured\":30"), std::string::npos) << ok;
  auto cal = load_calibration(file);
  ASSERT_TRUE(cal) << cal.error().message;
  ASSERT_EQ(cal->entries.size(), 30U);
  // Applied, as SIGHUP does: the active model carries the file's zeros, and they are live
  // readings (the walking mannequin's counts, not the config's 2048 everywhere).
  const SkeletonModel& model = p_->model();
  std::size_t moved = 0;
  for (const auto& e : cal->entries) {
    const auto c = model.channel_index(e.channel);
    ASSERT_TRUE(c);
    EXPECT_DOUBLE_EQ(model.channels[*c].zero_offset, e.zero_offset) << e.channel;
    moved += std::abs(e.zero_offset - 2048.0) > 1.0 ? 1U : 0U;
  }
  EXPECT_GT(moved, 5U);
  EXPECT_EQ(server_->counters().captures, 1U);
}

TEST_F(WebServerTest, AClientThatStopsReadingNeverHoldsUpTheOthersOrTheCycle) {
  WebOptions wo;
  wo.stall_timeout_ms = 1500;
  start(wo);
  // The stalled client: handshake, a tiny receive buffer, then it never reads again.
  const int stalled = ws_connect(port_, "", 2048);
  ASSERT_GE(stalled, 0);
  const int live = ws_connect(port_);
  ASSERT_GE(live, 0);
  WsReader r{live};
  const std::uint64_t cycles0 = p_->stats().cycles.load();
  const auto t0 = std::chrono::steady_clock::now();
  // Until the stalled client was dropped (its send buffer filled, then stall_timeout_ms), at
  // least 3 s, at most 15 s.
  do {
    r.read_for(500ms);
  } while ((std::chrono::steady_clock::now() - t0 < 3s || server_->counters().dropped_clients == 0) &&
           std::chrono::steady_clock::now() - t0 < 15s);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::uint64_t cycles = p_->stats().cycles.load() - cycles0;
  const WebCounters c = server_->counters();
  // The stalled client's sends backed up (skipped), then it was dropped; the live client kept
  // getting updates all along, and the 500 Hz cycle kept running.
  EXPECT_GT(c.skipped, 0U);
  EXPECT_EQ(c.dropped_clients, 1U);
  EXPECT_GT(static_cast<double>(r.messages), 10.0 * s) << r.messages << " messages in " << s << " s";
  EXPECT_GT(static_cast<double>(cycles), 0.5 * 500.0 * s) << cycles << " cycles in " << s << " s";
  ::close(stalled);
  ::close(live);
}

TEST(WebListen, ParsesAddressAndPort) {
  auto a = parse_web_listen("8080");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->address, "127.0.0.1");
  EXPECT_EQ(a->port, 8080);
  a = parse_web_listen("0.0.0.0:80");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->address, "0.0.0.0");
  a = parse_web_listen("[::1]:9000");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->address, "::1");
  EXPECT_EQ(a->port, 9000);
  EXPECT_FALSE(parse_web_listen("localhost:80"));
  EXPECT_FALSE(parse_web_listen("127.0.0.1:70000"));
  EXPECT_FALSE(parse_web_listen("127.0.0.1:"));
  EXPECT_FALSE(parse_web_listen(""));
}

}  // namespace
}  // namespace osteon
