// Every input a fuzzer ever crashed or hung on (tests/fuzz/regressions/) stays a test: each
// must now give a clear error, quickly, without a crash. The file name says which reader.
#include "test_util.hpp"

#include <osteon/rt_core/calibration.hpp>
#include <osteon/rt_core/rig_config.hpp>

#include <sstream>

namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(FuzzRegression, EveryRecordedInputIsAClearErrorNow) {
  const auto dir = std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/fuzz/regressions";
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.is_directory()) continue;  // regressions/<target>/: replayed by FuzzReplay.<target>
    const auto p = e.path();
    const std::string name = p.filename().string();
    std::string message;
    if (p.extension() == ".ply" || p.extension() == ".obj" || p.extension() == ".stl") {
      auto m = osteon::load_mesh(p);
      ASSERT_FALSE(m) << name;
      message = m.error().message;
    } else if (name.starts_with("recipe")) {
      auto r = osteon::parse_recipe(read(p), name);
      ASSERT_FALSE(r) << name;
      message = r.error().message;
    } else if (name.starts_with("manifest")) {
      auto a = osteon::parse_anatomy(read(p), name, dir);
      ASSERT_FALSE(a) << name;
      message = a.error().message;
    } else if (name.starts_with("rig")) {
      auto r = osteon::parse_rig_config(read(p), name);
      ASSERT_FALSE(r) << name;
      message = r.error().message;
    } else if (name.starts_with("calibration")) {
      auto c = osteon::parse_calibration(read(p), name);
      ASSERT_FALSE(c) << name;
      message = c.error().message;
    } else {
      FAIL() << "no reader for " << name;
    }
    EXPECT_NE(message.find(name), std::string::npos) << message;
    ++n;
  }
  EXPECT_GE(n, 3u);
}

}  // namespace
