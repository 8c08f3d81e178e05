#pragma once
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace osteon::test {

// A fresh folder per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "." + info->name();
    for (auto& ch : name)
      if (ch == '/' ) ch = '_';
    path_ = std::filesystem::temp_directory_path() / ("osteon-test-" + std::to_string(::getpid()) + "-" + name);
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  std::filesystem::path write(const std::string& name, const std::string& content) const {
    const auto p = path_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }

 private:
  std::filesystem::path path_;
};

inline void expect_near_vec(const glm::dvec3& a, const glm::dvec3& b, double tol, const std::string& what = "") {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

inline const BoneFrame& bone(const std::vector<BoneFrame>& frames, std::string_view name) {
  for (const auto& b : frames)
    if (b.name == name) return b;
  throw std::out_of_range(std::string(name));
}

inline double angle_deg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
}

// "A knee only": the anatomy with every region removed but the left knee's (femur_condyle_*_l,
// tibia_*_l); the mesh is kept whole.
inline Anatomy knee_only(Anatomy a) {
  std::erase_if(a.regions, [](const auto& r) {
    return !(r.first.starts_with("femur_condyle_") || r.first.starts_with("tibia_")) || !r.first.ends_with("_l");
  });
  return a;
}

// The skipped bones of the built-in recipe on knee_only(generate_skeleton().anatomy), exactly.
inline std::vector<SkippedBone> knee_only_skipped() {
  return {
      {"hips", {"pelvis", "l4_body", "ilium_l", "ilium_r"}},
      {"lower_spine", {"l4_body", "lumbar_spine", "ribs", "ilium_l", "ilium_r"}},
      {"chest", {"lumbar_spine", "ribs", "clavicle_sternal_l", "clavicle_sternal_r", "ribs_l", "ribs_r"}},
      {"shoulder_l", {"clavicle_sternal_l", "clavicle_acromial_l", "scapula_inferior_l", "scapula_superior_l"}},
      {"shoulder_r", {"clavicle_sternal_r", "clavicle_acromial_r", "scapula_inferior_r", "scapula_superior_r"}},
      {"upper_arm_l", {"humerus_head_l", "humerus_condyle_medial_l", "humerus_condyle_lateral_l"}},
      {"upper_arm_r", {"humerus_head_r", "humerus_condyle_medial_r", "humerus_condyle_lateral_r"}},
      {"forearm_l", {"ulna_trochlea_l", "ulna_head_l", "humerus_condyle_medial_l", "humerus_condyle_lateral_l"}},
      {"forearm_r", {"ulna_trochlea_r", "ulna_head_r", "humerus_condyle_lateral_r", "humerus_condyle_medial_r"}},
      {"thigh_l", {"femur_head_l"}},
      {"thigh_r", {"femur_head_r", "femur_condyle_medial_r", "femur_condyle_lateral_r"}},
      {"shin_r", {"tibia_intercondylar_r", "tibia_malleolus_r", "femur_condyle_lateral_r", "femur_condyle_medial_r"}},
  };
}

}  // namespace osteon::test
