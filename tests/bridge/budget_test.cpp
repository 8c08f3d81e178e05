// The work budgets' config keys (README, "Work budgets"; docs/mannequin-config.md): parsed per
// transport, checked with file, line and key, printed by `osteon check --print` and read back the
// same; and shown in `osteon run --stats` beside the counters of receives that stopped at them.
#include "../anatomy/test_util.hpp"

#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/simulated_mannequin.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

namespace {

using osteon::ConfigReport;
using osteon::test::TempDir;

const std::string kHead = "format = \"osteon-mannequin/1\"\nrig = \"builtin\"\n[anatomy]\nbuiltin = true\n";  // lines 1-4

const std::string kTransports =
    "[[transports]]\n"                    // 5
    "kind = \"can\"\n"
    "interface = \"vcan0\"\n"
    "max_frames = 16\n"                   // 8
    "max_error_frames = 8\n"
    "[[transports]]\n"                    // 10
    "kind = \"hid\"\n"
    "device = \"1209:0057\"\n"
    "max_reports = 4\n"                   // 13
    "[[transports]]\n"
    "kind = \"gpio\"\n"
    "chip = \"gpiochip0\"\n"
    "max_edges = 100\n"                   // 17
    "encoders = [{ channel = \"elbow_l\", a = 0, b = 1, z = 2 }]\n";

TEST(ConfigBudget, TheKeysParseAndCheckPrintRoundTripsThem) {
  TempDir dir;
  const auto p = dir.write("budget.toml", kHead + kTransports);
  ConfigReport r1;
  auto m1 = osteon::load_mannequin(p, r1, false);
  ASSERT_TRUE(m1) << m1.error().message;
  for (const char* key : {"max_frames = 16", "max_error_frames = 8", "max_reports = 4", "max_edges = 100"})
    EXPECT_NE(r1.resolved.find(key), std::string::npos) << key << " not in\n" << r1.resolved;
  const auto printed = dir.write("printed.toml", r1.resolved);
  ConfigReport r2;
  auto m2 = osteon::load_mannequin(printed, r2, false);
  ASSERT_TRUE(m2) << m2.error().message;
  for (const char* key : {"max_frames = 16", "max_error_frames = 8", "max_reports = 4", "max_edges = 100"})
    EXPECT_NE(r2.resolved.find(key), std::string::npos) << key;
}

TEST(ConfigBudget, ABadBudgetIsAnErrorNamingFileLineAndKey) {
  TempDir dir;
  struct Case {
    std::string text;
    std::string key;
    std::size_t line;
  };
  const Case cases[] = {
      {"[[transports]]\nkind = \"can\"\ninterface = \"vcan0\"\nmax_frames = 0\n", "transports[0].max_frames", 8},
      {"[[transports]]\nkind = \"can\"\ninterface = \"vcan0\"\nmax_frames = 100000\n", "transports[0].max_frames", 8},
      {"[[transports]]\nkind = \"can\"\ninterface = \"vcan0\"\nmax_error_frames = \"many\"\n",
       "transports[0].max_error_frames", 8},
      {"[[transports]]\nkind = \"mock\"\nmax_error_frames = 4\n", "transports[0].max_error_frames", 7},
      {"[[transports]]\nkind = \"hid\"\ndevice = \"1209:0057\"\nmax_reports = -1\n", "transports[0].max_reports", 8},
      {"[[transports]]\nkind = \"gpio\"\nchip = \"gpiochip0\"\nmax_edges = 1.5\n"
       "encoders = [{ channel = \"elbow_l\", a = 0, b = 1 }]\n",
       "transports[0].max_edges", 8},
  };
  for (const Case& c : cases) {
    const auto p = dir.write("bad.toml", kHead + c.text);
    ConfigReport rep;
    auto m = osteon::load_mannequin(p, rep, false);
    ASSERT_FALSE(m) << c.text;
    ASSERT_EQ(rep.errors.size(), 1u) << c.text;
    EXPECT_EQ(rep.errors[0].key, c.key) << rep.errors[0].message;
    EXPECT_EQ(rep.errors[0].line, c.line) << rep.errors[0].message;
    EXPECT_EQ(rep.errors[0].file, p.string());
  }
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void insert_after(std::string& s, const std::string& line, const std::string& add) {
  const auto at = s.find(line);
  ASSERT_NE(at, std::string::npos) << line;
  s.insert(at + line.size(), add);
}

TEST(ConfigBudget, StatsShowEachSourcesBudgetAndItsStops) {
  std::string text = slurp(std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/data/mannequins/mixed-gpio.toml");
  insert_after(text, "kind = \"can\"\n", "max_frames = 16\nmax_error_frames = 8\n");
  insert_after(text, "kind = \"hid\"\n", "max_reports = 4\n");
  insert_after(text, "kind = \"gpio\"\n", "max_edges = 100\n");
  auto sim = osteon::SimulatedMannequin::create(text, "budget.toml");
  ASSERT_TRUE(sim) << sim.error().message;
  auto m = osteon::parse_mannequin(text, "budget.toml", ".", true, sim->get());
  ASSERT_TRUE(m) << m.error().message;
  osteon::LoopStats stats;
  const auto j = nlohmann::json::parse(osteon::stats_json(*m, stats, {}));
  const auto& s = j.at("sources");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].at("counters").at("budget").at("max_frames"), 16);
  EXPECT_EQ(s[0].at("counters").at("budget").at("max_error_frames"), 8);
  EXPECT_EQ(s[1].at("counters").at("budget").at("max_reports"), 4);
  EXPECT_EQ(s[2].at("counters").at("budget").at("max_edges"), 100);
  for (const auto& src : s) {
    EXPECT_EQ(src.at("counters").at("budget_stops"), 0);
    EXPECT_EQ(src.at("counters").at("error_budget_stops"), 0);
    EXPECT_TRUE(src.at("counters").contains("dropped"));  // SO_RXQ_OVFL, unchanged name
  }
  EXPECT_EQ(s[2].at("counters").at("misordered"), 0);
  EXPECT_EQ(j.at("sleep_errors"), 0);
}

}  // namespace
