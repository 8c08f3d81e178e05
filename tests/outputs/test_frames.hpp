#pragma once
// Test frames for the outputs: every value known from (seq, bone, field).
#include <osteon/outputs/pose_frame.hpp>

#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace osteon::test {

inline std::vector<std::string> bone_names_n(std::size_t n) {
  static const char* builtin[] = {"hips",       "lower_spine", "chest",      "shoulder_l", "shoulder_r",
                                  "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r",  "thigh_l",
                                  "thigh_r",    "shin_l",      "shin_r"};
  std::vector<std::string> v;
  for (std::size_t i = 0; i < n; ++i) v.push_back(i < 13 ? builtin[i] : "bone_" + std::to_string(i));
  return v;
}

// Frame `seq` at 1 kHz (t_ns = seq ms), positions / rotations from seq and bone: not unit
// quaternions, but every value distinct and exact.
inline PoseFrame numbered_frame(std::uint64_t seq, std::size_t bones) {
  PoseFrame f;
  f.seq = seq;
  f.t_ns = static_cast<std::int64_t>(seq) * 1'000'000;
  f.t_ns_first = 0;
  f.wall_ns_first = 1'700'000'000'000'000'000;
  f.bone_count = static_cast<std::uint32_t>(bones);
  for (std::size_t b = 0; b < bones; ++b) {
    for (std::size_t k = 0; k < 3; ++k)
      f.bones[b].position[k] = static_cast<double>(seq * 1024 + b * 8 + k);
    for (std::size_t k = 0; k < 4; ++k)
      f.bones[b].rotation[k] = static_cast<double>(seq * 1024 + b * 8 + 3 + k);
    f.bones[b].flags = static_cast<std::uint8_t>((seq + b) % 8);
  }
  return f;
}

// Waits (generously: sanitizers, emulation) until pred() holds; returns whether it did.
inline bool wait_for(const std::function<bool()>& pred, std::chrono::seconds timeout = std::chrono::seconds(60)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace osteon::test
