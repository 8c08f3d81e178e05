#pragma once
// The operator page (README, "The operator page"): an HTTP + WebSocket server (Boost.Beast, in
// one source file) on its own thread, not real-time. It takes the cycle's snapshot from a
// snapshot reader of its own (Pipeline::add_snapshot_reader: a lock-free triple buffer the cycle
// never waits on) and sends it to every browser at `update_hz`; a client that does not keep up
// gets the newest snapshot once its previous one went out (the ones in between are skipped and
// counted), and one that stops reading for `stall_timeout_ms` is dropped. Serves the page
// (web/page, installed with osteon) and three.js from Debian's libjs-three. Every request and
// WebSocket upgrade must carry a Host this server answers to and, if it has one, an Origin of
// that host (no use from another site's page). Read-only but for one action: POST
// /api/capture-zero with the token printed at start (header X-Osteon-Token).
#include <osteon/bridge/bridge.hpp>
#include <osteon/bridge/pipeline.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

namespace osteon {

struct WebOptions {
  WebListen listen;                 // address and port (0: any free port; port() tells)
  std::filesystem::path page_dir;   // index.html, app.js, style.css (empty: default_page_dir())
  std::filesystem::path three_dir;  // three.js (empty: /usr/share/javascript/three)
  std::string token;                // the capture-zero token (empty: a new random one)
  double update_hz = 40.0;          // WebSocket updates per second
  int stall_timeout_ms = 10'000;    // a client whose send has not completed this long is dropped
  std::size_t max_clients = 32;     // WebSocket clients at once (more are refused)
};

struct WebCounters {
  std::uint64_t requests = 0;   // HTTP requests answered (WebSocket upgrades included)
  std::uint64_t refused = 0;    // refused for their Host or Origin, or a bad token
  std::uint64_t updates = 0;    // snapshots taken and encoded
  std::uint64_t sent = 0;       // WebSocket messages sent (summed over clients)
  std::uint64_t skipped = 0;    // updates a client did not get: its previous send was still going
  std::uint64_t dropped_clients = 0;  // clients closed for not reading (stall_timeout_ms)
  std::uint64_t clients = 0;    // WebSocket clients now
  std::uint64_t captures = 0;   // calibration zeros captured
};

class WebServer {
 public:
  // Binds and starts the server thread. `snapshots` is a reader of `pipeline`'s that only this
  // server takes from. Both must outlive the server.
  [[nodiscard]] static Result<std::unique_ptr<WebServer>> start(Pipeline& pipeline, SnapshotChannel& snapshots,
                                                                WebOptions options) noexcept;
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;
  void stop() noexcept;  // closes every connection, joins the thread; idempotent
  [[nodiscard]] std::uint16_t port() const noexcept;
  [[nodiscard]] const std::string& token() const noexcept;
  [[nodiscard]] std::string url() const;  // http://ADDR:PORT/
  [[nodiscard]] WebCounters counters() const noexcept;

  class Impl;

 private:
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Where the page's files are: the installed ${datadir}/osteon/web, else the source tree's web/page.
[[nodiscard]] std::filesystem::path default_page_dir();
// 128 random bits as 32 hex digits (getrandom).
[[nodiscard]] std::string new_web_token();

}  // namespace osteon
