// The browser tests' server (tests/web/browser_test.mjs): the web fixture's mannequin
// (web_fixture.hpp) in a Pipeline with the operator page on 127.0.0.1:<any free port>.
// Prints "url URL" and "token TOKEN" on stdout, then obeys lines on stdin:
//   down N | up N   take transport N down / bring it back
//   quit            (or end of input) stop
#include "web_fixture.hpp"

#include <osteon/web/server.hpp>

#include <cstdio>
#include <iostream>
#include <string>

int main(int argc, char** argv) {
  const std::filesystem::path cal = argc > 1 ? argv[1] : "/tmp/osteon-web-fixture-calibration.toml";
  osteon::test::SwitchableMockTransports transports;
  auto p = osteon::Pipeline::parse(osteon::test::web_fixture_config(cal), "<web fixture>", ".", &transports);
  if (!p) {
    std::fprintf(stderr, "web_fixture: %s\n", p.error().message.c_str());
    return 2;
  }
  auto reader = (*p)->add_snapshot_reader();
  osteon::WebOptions wo;
  wo.listen = {"127.0.0.1", 0};
  auto server = osteon::WebServer::start(**p, **reader, wo);
  if (!server) {
    std::fprintf(stderr, "web_fixture: %s\n", server.error().message.c_str());
    return 2;
  }
  if (auto ok = (*p)->start(); !ok) {
    std::fprintf(stderr, "web_fixture: %s\n", ok.error().message.c_str());
    return 2;
  }
  std::cout << "url " << (*server)->url() << "\ntoken " << (*server)->token() << std::endl;
  std::string cmd;
  std::size_t n = 0;
  while (std::cin >> cmd && cmd != "quit") {
    if ((cmd == "down" || cmd == "up") && std::cin >> n && n < transports.down.size()) {
      transports.down[n].store(cmd == "down");
      std::cout << "ok " << cmd << " " << n << std::endl;
    } else {
      std::cout << "error: down N | up N | quit" << std::endl;
    }
  }
  (*server)->stop();
  (*p)->stop();
  return 0;
}
