// Pose lines (JSONL), parsed back with nlohmann_json: values bit-identical after the round trip.
#include <osteon/outputs/pose_lines.hpp>

#include "test_frames.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <filesystem>
#include <fstream>
#include <random>

namespace {

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

std::filesystem::path temp_file(const char* stem) {
  return std::filesystem::temp_directory_path() / (std::string(stem) + "-" + std::to_string(::getpid()) + ".jsonl");
}

std::vector<nlohmann::json> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<nlohmann::json> v;
  std::string line;
  while (std::getline(in, line)) v.push_back(nlohmann::json::parse(line));
  return v;
}

TEST(PoseLines, EveryValueRoundTripsBitForBit) {
  const auto path = temp_file("osteon-poselines");
  const auto names = osteon::test::bone_names_n(13);
  auto out = osteon::make_pose_lines_output({.path = path.string()}, names);
  ASSERT_TRUE(out) << out.error().message;
  ASSERT_TRUE((*out)->start());
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<osteon::PoseFrame> sent;
  for (std::uint64_t s = 0; s < 200; ++s) {
    osteon::PoseFrame f = osteon::test::numbered_frame(1000 + s, 13);  // seq in the file restarts at 0
    f.t_ns = 5'000'000'123 + static_cast<std::int64_t>(s) * 1'000'000;
    for (std::size_t b = 0; b < 13; ++b) {
      for (auto& v : f.bones[b].position) v = u(rng);
      for (auto& v : f.bones[b].rotation) v = u(rng) * 1e-7;
    }
    f.bones[0].position = {-0.0, 0.1, 1.0 / 3.0};      // a signed zero, an integral value below
    f.bones[1].rotation = {1.0, 0.0, 5e-324, -1e300};  // a denormal, a huge one
    sent.push_back(f);
    ASSERT_TRUE((*out)->publish(f));
  }
  (*out)->stop();
  EXPECT_EQ((*out)->counters().sent, 200u);
  const auto lines = read_lines(path);
  ASSERT_EQ(lines.size(), 200u);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto& j = lines[i];
    EXPECT_EQ(j.at("seq").get<std::uint64_t>(), i);
    EXPECT_EQ(bits(j.at("t").get<double>()), bits(static_cast<double>(i) * 1'000'000 * 1e-9));
    ASSERT_EQ(j.at("bones").size(), 13u);
    for (std::size_t b = 0; b < 13; ++b) {
      const auto& jb = j["bones"][b];
      EXPECT_EQ(jb.at("name").get<std::string>(), names[b]);
      for (std::size_t k = 0; k < 3; ++k)
        EXPECT_EQ(bits(jb.at("position")[k].get<double>()), bits(sent[i].bones[b].position[k])) << i << " " << b;
      for (std::size_t k = 0; k < 4; ++k)
        EXPECT_EQ(bits(jb.at("rotation")[k].get<double>()), bits(sent[i].bones[b].rotation[k])) << i << " " << b;
      std::vector<std::string> flags;
      const auto fl = sent[i].bones[b].flags;
      if (fl & osteon::kBoneStale) flags.emplace_back("stale");
      if (fl & osteon::kBoneClamped) flags.emplace_back("clamped");
      if (fl & osteon::kBoneFaulted) flags.emplace_back("fault");
      EXPECT_EQ(jb.at("flags").get<std::vector<std::string>>(), flags);
    }
  }
  std::filesystem::remove(path);
}

TEST(PoseLines, ExactTextOfALine) {
  const auto path = temp_file("osteon-poselines-text");
  auto out = osteon::make_pose_lines_output({.path = path.string()}, {"hips", "we\"ird"});
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  osteon::PoseFrame f;
  f.bone_count = 2;
  f.t_ns = 10'000'000;
  f.bones[0].position = {0.0, 1.0, 0.25};
  f.bones[0].rotation = {1.0, 0.0, 0.0, 0.0};
  f.bones[1].position = {0.1, -2.5, 3.0};
  f.bones[1].flags = osteon::kBoneStale | osteon::kBoneClamped | osteon::kBoneFaulted;
  (*out)->publish(f);
  f.t_ns = 10'500'000;
  f.bones[1].flags = osteon::kBoneClamped;
  (*out)->publish(f);
  (*out)->stop();
  std::ifstream in(path);
  std::string l1, l2;
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(l1,
            R"({"seq": 0, "t": 0.0, "bones": [{"name": "hips", "position": [0.0, 1.0, 0.25], "rotation": [1.0, 0.0, 0.0, 0.0], "flags": []}, )"
            R"({"name": "we\"ird", "position": [0.10000000000000001, -2.5, 3.0], "rotation": [1.0, 0.0, 0.0, 0.0], "flags": ["stale", "clamped", "fault"]}]})");
  EXPECT_EQ(nlohmann::json::parse(l2).at("t").get<double>(), 500000.0 * 1e-9);
  EXPECT_EQ(nlohmann::json::parse(l2)["bones"][1]["flags"], nlohmann::json::parse(R"(["clamped"])"));
  std::filesystem::remove(path);
}

TEST(PoseLines, AnUnwritablePathFailsAtStart) {
  auto out = osteon::make_pose_lines_output({.path = "/nonexistent-dir/poses.jsonl"}, {"hips"});
  ASSERT_TRUE(out);
  auto r = (*out)->start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent-dir/poses.jsonl"), std::string::npos);
}

}  // namespace
