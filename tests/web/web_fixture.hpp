#pragma once
// The operator page's test mannequin: the built-in skeleton driven by two mock mannequins (the
// knees on transport 1, every other joint on transport 0), each transport switchable down from
// the test (its frames are then lost and its link reads `down`): the stale-joint and
// transport-down tests. Shared by the C++ tests (web_test.cpp) and the browser tests' server
// (web_fixture.cpp).
#include <osteon/bridge/pipeline.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>

#include <fmt/format.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <memory>
#include <string>

namespace osteon::test {

inline std::string web_fixture_config(const std::filesystem::path& calibration_file, double rate_hz = 500.0) {
  return fmt::format(R"(format = "osteon-mannequin/1"
rig = "builtin"
[anatomy]
builtin = true
[loop]
rate_hz = {}
priority = 0
[calibration]
file = "{}"
[[transports]]
kind = "mock"
protocol = "reference"
joints = ["hips_flexion", "hips_obliquity", "hips_rotation", "lumbar_flexion", "lumbar_bending", "lumbar_rotation",
          "thoracic_a", "thoracic_b", "shoulder_elevation_l", "shoulder_protraction_l", "arm_flexion_l",
          "arm_abduction_l", "arm_rotation_l", "elbow_l", "pronation_l", "hip_flexion_l", "hip_abduction_l",
          "hip_rotation_l", "shoulder_elevation_r", "shoulder_protraction_r", "arm_flexion_r", "arm_abduction_r",
          "arm_rotation_r", "elbow_r", "pronation_r", "hip_flexion_r", "hip_abduction_r", "hip_rotation_r"]
[[transports]]
kind = "mock"
protocol = "reference"
joints = ["knee_l", "knee_r"]
[channel_defaults]
zero_offset = 2048
[channel_templates.reference]
kind = "absolute"
counts_per_rev = 4096
stale_timeout_ms = 50
[[channels]]
name = "elbow_l"
template = "reference"
[[channels]]
name = "elbow_r"
template = "reference"
)",
                     rate_hz, calibration_file.string());
}

// A mock mannequin's bus that the test can take down: while down, what the mannequin sends is
// lost and the link reads `down`.
class SwitchableBus final : public CanTransport {
 public:
  SwitchableBus(std::unique_ptr<CanTransport> inner, std::atomic<bool>& down) : inner_(std::move(inner)), down_(down) {}
  void advance(std::int64_t now_ns) noexcept override { inner_->advance(now_ns); }
  std::size_t receive(std::span<CanFrame> out) noexcept override {
    const std::size_t n = inner_->receive(out);
    return down_.load(std::memory_order_relaxed) ? 0 : n;
  }
  bool send(const CanFrame& f) noexcept override { return inner_->send(f); }
  bool post(const CanFrame& f) noexcept override { return inner_->post(f); }  // a wrapper forwards both
  [[nodiscard]] LinkState state() const noexcept override {
    return down_.load(std::memory_order_relaxed) ? LinkState::down : inner_->state();
  }
  [[nodiscard]] LinkCounters counters() const noexcept override { return inner_->counters(); }

 private:
  std::unique_ptr<CanTransport> inner_;
  std::atomic<bool>& down_;
};

class SwitchableMockTransports final : public TransportFactory {
 public:
  std::array<std::atomic<bool>, 4> down{};
  Result<std::unique_ptr<CanTransport>> can(std::size_t i, const SocketCanOptions& o) override { return base_.can(i, o); }
  Result<std::unique_ptr<HidTransport>> hid(std::size_t i, const HidOptions& o) override { return base_.hid(i, o); }
  Result<std::unique_ptr<GpioTransport>> gpio(std::size_t i, const GpioOptions& o) override { return base_.gpio(i, o); }
  Result<std::unique_ptr<CanTransport>> mock(std::size_t i, const MockMannequinSpec& spec) override {
    auto bus = make_mock_mannequin_bus(spec);
    if (!bus) return bus;
    return std::unique_ptr<CanTransport>(std::make_unique<SwitchableBus>(std::move(*bus), down.at(i)));
  }

 private:
  MockMannequinTransports base_;
};

}  // namespace osteon::test
