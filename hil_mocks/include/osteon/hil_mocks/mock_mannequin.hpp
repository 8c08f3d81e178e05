#pragma once
// A mock mannequin firmware: joints moving through a scripted motion (sinusoids, ramps, or a
// keyframe file), read by simulated encoders, sent in the osteon reference protocol
// (docs/protocol.md) through any transport: the in-process mocks (deterministic unit tests on
// any machine) or a real one (a SocketCAN socket on vcan0 in the hardware-in-the-loop VM).
// Faults at the mannequin: a frozen sensor, an encoder fault or magnet-range status bit, an
// out-of-range count. Faults on the wire (drop, delay, duplicate, corrupt, bus-off, unplug)
// belong to the mock transports.
#include <osteon/drivers/transport.hpp>
#include <osteon/hil_mocks/mock_transports.hpp>
#include <osteon/rt_core/error.hpp>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace osteon {

// One joint's angle over time (radians, seconds):
//   keys non-empty: linear interpolation of (t, angle) keys, held at the ends;
//   else offset + amplitude * sin(2 pi frequency_hz t + phase) + ramp_rad_per_s * t.
struct JointScript {
  double offset = 0.0;
  double amplitude = 0.0;
  double frequency_hz = 0.0;
  double phase = 0.0;
  double ramp_rad_per_s = 0.0;
  std::vector<std::pair<double, double>> keys;
};

class Motion {
 public:
  Motion() = default;
  explicit Motion(std::vector<JointScript> joints) : joints_(std::move(joints)) {}
  // A walking gait for the built-in mannequin's channels, by channel name (hips, knees, arms
  // and elbows swing in antiphase, the spine sways); channels it does not know stay at 0.
  static Motion walking(std::span<const std::string> channel_names, double stride_hz = 0.9);
  // Keyframes: CSV with a header `t,<channel>,<channel>,...`, t in seconds, angles in degrees.
  static Result<Motion> load_keyframes(const std::filesystem::path& csv, std::span<const std::string> channel_names);

  [[nodiscard]] double angle(std::size_t joint, double t_s) const noexcept;
  [[nodiscard]] std::size_t joints() const noexcept { return joints_.size(); }

 private:
  std::vector<JointScript> joints_;
};

// A simulated absolute encoder on a joint: count = zero + direction * angle / (2 pi) * counts_per_rev,
// wrapped to [0, counts_per_rev) and rounded to an integer (the encoder's resolution).
struct EncoderModel {
  double counts_per_rev = 4096.0;
  double zero = 0.0;
  double direction = 1.0;
};

class MockMannequin {
 public:
  MockMannequin(Motion motion, std::vector<EncoderModel> encoders);

  [[nodiscard]] std::size_t joints() const noexcept { return encoders_.size(); }
  // The count joint j's encoder reads at t (after freezes and forced values).
  [[nodiscard]] std::uint16_t count(std::size_t joint, double t_s) const noexcept;
  [[nodiscard]] const Motion& motion() const noexcept { return motion_; }

  // ---- mannequin faults ----
  void freeze_joint(std::size_t joint, bool on, double t_s);     // the sensor keeps its last count
  void set_status(std::size_t joint, std::uint8_t status);       // kJointEncoderFault | kJointMagnetRange
  void force_count(std::size_t joint, int count);                // -1: off; e.g. 0xFFFF out of range

  // ---- the reference protocol ----
  // Classic CAN (ceil(joints / 4) frames) or one CAN FD frame, through a mock bus (delivered to
  // the cycle) or any CanTransport (sent: a SocketCAN socket). Returns frames accepted.
  std::size_t emit_can(std::int64_t t_ns, MockCanBus& bus, bool fd = false);
  std::size_t emit_can(std::int64_t t_ns, CanTransport& link, bool fd = false);
  bool emit_hid(std::int64_t t_ns, MockHidDevice& device);
  [[nodiscard]] HidReport hid_report(std::int64_t t_ns);  // for real endpoints (uhid)

  // Quadrature encoders on GPIO lines first_line (A), +1 (B), +2 (Z): joint j's angle at
  // counts_per_rev x4 counts per turn, the index pulse once per turn at count 0 mod cpr.
  void add_quadrature(std::size_t joint, std::uint16_t first_line, double counts_per_rev);
  // Drives the lines from the last emitted time to t_ns (one A/B edge per count step, spread
  // evenly in time); returns edges queued.
  std::size_t emit_gpio(std::int64_t t_ns, MockGpioLines& lines);
  // The x4 count the quadrature encoder of `joint` has reached (what a decoder must count).
  [[nodiscard]] std::int64_t quadrature_count(std::size_t joint) const noexcept;

 private:
  template <class Sink>
  std::size_t emit_can_to(std::int64_t t_ns, bool fd, Sink&& sink);
  void fill_counts(double t_s);

  Motion motion_;
  std::vector<EncoderModel> encoders_;
  std::vector<std::uint16_t> counts_;
  std::vector<std::uint8_t> status_;
  std::vector<int> forced_;
  std::vector<std::uint8_t> frozen_;
  std::vector<std::uint16_t> frozen_count_;
  std::uint8_t can_counter_ = 0;
  std::uint8_t hid_counter_ = 0;
  struct Quad {
    std::size_t joint;
    std::uint16_t line;
    double cpr;
    std::int64_t count;  // x4 count reached
    bool started;
  };
  std::vector<Quad> quads_;
  std::int64_t gpio_last_ns_ = 0;
};

}  // namespace osteon
