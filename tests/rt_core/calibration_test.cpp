#include "test_model.hpp"

#include <osteon/rt_core/calibration.hpp>

#include <cerrno>
#include <fstream>
#include <numbers>

namespace {
constexpr double kPi = std::numbers::pi;

double feed(const osteon::ChannelCalibration& c, osteon::ChannelState& s, double raw, std::int64_t t) {
  osteon::calibrate_reading(c, s, raw, t);
  return s.angle;
}

TEST(Calibration, AbsoluteEncoderRolloverIsUnwrapped) {
  osteon::ChannelCalibration c;
  c.counts_per_rev = 4096;
  osteon::ChannelState s;
  // Forward through the rollover: 4000 -> 4090 -> 10 -> 100 counts.
  EXPECT_NEAR(feed(c, s, 4000, 1), 2 * kPi * (4000.0 - 4096.0) / 4096.0, 1e-12);  // first: within half a turn of 0
  EXPECT_NEAR(feed(c, s, 4090, 2), 2 * kPi * (-6.0) / 4096.0, 1e-12);
  EXPECT_NEAR(feed(c, s, 10, 3), 2 * kPi * 10.0 / 4096.0, 1e-12);
  EXPECT_NEAR(feed(c, s, 100, 4), 2 * kPi * 100.0 / 4096.0, 1e-12);
  EXPECT_EQ(s.rollovers, 1u);
  // Several whole turns forward and back again stay continuous.
  double raw = 100;
  for (int i = 0; i < 3 * 4096 / 500; ++i) feed(c, s, raw = std::fmod(raw + 500, 4096), 10 + i);
  EXPECT_NEAR(s.angle, 2 * kPi * (100.0 + 500.0 * (3 * 4096 / 500)) / 4096.0, 1e-9);
  for (int i = 0; i < 3 * 4096 / 500; ++i) feed(c, s, raw = std::fmod(raw - 500 + 4096, 4096), 100 + i);
  EXPECT_NEAR(s.angle, 2 * kPi * 100.0 / 4096.0, 1e-9);
}

TEST(Calibration, GearDirectionAndZeroOffset) {
  osteon::ChannelCalibration c;
  c.counts_per_rev = 1000;
  c.gear_ratio = 4.0;
  c.direction = -1.0;
  c.zero_offset = 250;
  osteon::ChannelState s;
  EXPECT_NEAR(feed(c, s, 500, 1), -2 * kPi * 250.0 / 4000.0, 1e-12);
  EXPECT_NEAR(feed(c, s, 0, 2), 2 * kPi * 250.0 / 4000.0, 1e-12);
}

TEST(Calibration, IncrementalCounterWrapsAtItsWidth) {
  osteon::ChannelCalibration c;
  c.kind = osteon::ChannelKind::incremental;
  c.counter_bits = 16;
  c.counts_per_rev = 2000;  // x4 quadrature of a 500-line encoder
  osteon::ChannelState s;
  feed(c, s, 65000, 1);
  feed(c, s, 65500, 2);
  const double a = feed(c, s, 300, 3);  // 65536 + 300: forward by 336
  EXPECT_NEAR(a, 2 * kPi * (65536.0 + 300.0 - 0.0 - 65000.0 + 65000.0) / 2000.0, 1e-9);
  EXPECT_EQ(s.rollovers, 1u);
  EXPECT_NEAR(feed(c, s, 65300, 4), 2 * kPi * 65300.0 / 2000.0, 1e-9);  // and back
}

TEST(Calibration, LowpassFollowsItsTimeConstant) {
  osteon::ChannelCalibration c;
  c.kind = osteon::ChannelKind::angle;
  c.filter.kind = osteon::FilterKind::lowpass;
  c.filter.cutoff_hz = 10.0;
  osteon::ChannelState s;
  osteon::calibrate_reading(c, s, 0.0, 0);
  const double tau = 1.0 / (2 * kPi * 10.0);
  std::int64_t t = 0;
  while (t < static_cast<std::int64_t>(tau * 1e9)) osteon::calibrate_reading(c, s, 1.0, t += 100'000);  // 10 kHz
  EXPECT_NEAR(s.filtered, 1.0 - std::exp(-1.0), 0.01);
  EXPECT_EQ(s.angle, 1.0);
}

TEST(Calibration, OneEuroSmoothsNoiseAtRestAndFollowsFastMotion) {
  osteon::ChannelCalibration c;
  c.kind = osteon::ChannelKind::angle;
  c.filter = {.kind = osteon::FilterKind::one_euro, .min_cutoff_hz = 1.0, .beta = 1.0, .d_cutoff_hz = 1.0};
  osteon::ChannelState s;
  std::mt19937_64 g(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  double sq_raw = 0, sq_f = 0;
  for (int i = 0; i < 5000; ++i) {
    const double x = noise(g);
    osteon::calibrate_reading(c, s, x, i * 1'000'000LL);
    if (i > 1000) {
      sq_raw += x * x;
      sq_f += s.filtered * s.filtered;
    }
  }
  EXPECT_LT(std::sqrt(sq_f), 0.3 * std::sqrt(sq_raw));  // jitter at rest cut by more than 3x
  // A fast ramp (5 rad/s): the lag stays small because the cutoff rises with speed.
  double x = 0;
  for (int i = 5000; i < 5400; ++i) osteon::calibrate_reading(c, s, x += 0.005, i * 1'000'000LL);
  EXPECT_LT(std::abs(s.filtered - x), 0.05);
}

TEST(Calibration, FileRoundTripsExactly) {
  osteon::test::TempDir dir;
  const auto p = dir.path() / "cal.toml";
  osteon::CalibrationSet set{{{"knee_l", 1234.5}, {"hip \"odd\" name", -0.30000000000000004}}};
  ASSERT_TRUE(osteon::save_calibration(set, p));
  auto back = osteon::load_calibration(p);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->entries.size(), 2u);
  for (const auto& e : set.entries) {
    bool found = false;
    for (const auto& b : back->entries)
      if (b.channel == e.channel) {
        EXPECT_EQ(b.zero_offset, e.zero_offset);
        found = true;
      }
    EXPECT_TRUE(found) << e.channel;
  }
}

long half_then_fail(int fd, const void* data, unsigned long size) {
  static bool wrote = false;
  if (!wrote) {
    wrote = true;
    return static_cast<long>(::write(fd, data, size / 2));
  }
  errno = ENOSPC;
  return -1;
}

TEST(Calibration, AWriteFailingPartWayLeavesThePreviousFileIntact) {
  osteon::test::TempDir dir;
  const auto p = dir.path() / "cal.toml";
  ASSERT_TRUE(osteon::save_calibration({{{"knee_l", 100.0}}}, p));
  const auto before = std::filesystem::file_size(p);
  auto r = osteon::save_calibration({{{"knee_l", 200.0}, {"knee_r", 300.0}}}, p, {.write = &half_then_fail});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("previous file is unchanged"), std::string::npos) << r.error().message;
  EXPECT_EQ(std::filesystem::file_size(p), before);
  EXPECT_FALSE(std::filesystem::exists(p.string() + ".tmp"));
  auto back = osteon::load_calibration(p);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->entries.size(), 1u);
  EXPECT_EQ(back->entries[0].zero_offset, 100.0);
}

TEST(Calibration, TruncatedOrCorruptedFilesAreRefused) {
  osteon::test::TempDir dir;
  const auto p = dir.path() / "cal.toml";
  ASSERT_TRUE(osteon::save_calibration({{{"knee_l", 100.0}, {"knee_r", 7.0}}}, p));
  std::string text;
  {
    std::ifstream in(p);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (std::size_t cut : {text.size() - 2, text.size() - 12, text.size() - 30, text.size() / 2, std::size_t{5}}) {
    const auto q = dir.write("trunc.toml", text.substr(0, cut));
    auto r = osteon::load_calibration(q);
    EXPECT_FALSE(r) << "cut at " << cut;
    if (!r) {
      EXPECT_NE(r.error().message.find("trunc.toml"), std::string::npos);
    }
  }
  std::string flipped = text;
  flipped[flipped.find("100")] = '9';
  auto r = osteon::load_calibration(dir.write("flip.toml", flipped));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("checksum mismatch"), std::string::npos) << r.error().message;
  EXPECT_FALSE(osteon::load_calibration(dir.path() / "missing.toml"));
}

TEST(Calibration, AppliedToAModelByChannelName) {
  auto m = osteon::test::builtin_model();
  auto cal = osteon::apply_calibration(*m, {{{"knee_l", 1000.0}}}, "cal.toml");
  ASSERT_TRUE(cal) << cal.error().message;
  EXPECT_EQ(cal->channels[*cal->channel_index("knee_l")].zero_offset, 1000.0);
  auto bad = osteon::apply_calibration(*m, {{{"no_such_channel", 1.0}}}, "cal.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("channel 'no_such_channel'"), std::string::npos);
}

}  // namespace
