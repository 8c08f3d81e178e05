#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/mock_mannequin.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace osteon {
namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

double Motion::angle(std::size_t joint, double t) const noexcept {
  if (joint >= joints_.size()) return 0.0;
  const JointScript& s = joints_[joint];
  if (!s.keys.empty()) {
    if (t <= s.keys.front().first) return s.keys.front().second;
    if (t >= s.keys.back().first) return s.keys.back().second;
    const auto it = std::upper_bound(s.keys.begin(), s.keys.end(), t,
                                     [](double x, const std::pair<double, double>& k) { return x < k.first; });
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double f = (t - a.first) / (b.first - a.first);
    return a.second + f * (b.second - a.second);
  }
  return s.offset + s.amplitude * std::sin(kTwoPi * s.frequency_hz * t + s.phase) + s.ramp_rad_per_s * t;
}

Motion Motion::walking(std::span<const std::string> names, double f) {
  std::vector<JointScript> j(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i];
    const bool left = n.ends_with("_l");
    const double side = left ? 0.0 : std::numbers::pi;  // left and right in antiphase
    JointScript& s = j[i];
    s.frequency_hz = f;
    if (n.starts_with("hip_flexion")) {
      s.amplitude = -25 * kDeg;  // flexion is negative about the thigh's x (see the rig)
      s.offset = -5 * kDeg;
      s.phase = side;
    } else if (n.starts_with("knee")) {
      s.offset = 30 * kDeg;
      s.amplitude = 28 * kDeg;
      s.phase = side + 1.2;
    } else if (n.starts_with("arm_flexion")) {
      s.amplitude = 20 * kDeg;
      s.phase = side + std::numbers::pi;  // arms swing against the legs
    } else if (n.starts_with("elbow")) {
      s.offset = 25 * kDeg;
      s.amplitude = 10 * kDeg;
      s.phase = side + std::numbers::pi;
    } else if (n == "hips_rotation" || n == "lumbar_rotation") {
      s.amplitude = 6 * kDeg;
    } else if (n == "hips_obliquity") {
      s.amplitude = 4 * kDeg;
      s.frequency_hz = 2 * f;
    } else if (n.starts_with("thoracic")) {
      s.amplitude = 3 * kDeg;
      s.phase = n.ends_with("_b") ? std::numbers::pi : 0.0;
    } else {
      s.frequency_hz = 0.0;
    }
  }
  return Motion(std::move(j));
}

Result<Motion> Motion::load_keyframes(const std::filesystem::path& csv, std::span<const std::string> names) {
  std::ifstream in(csv);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read keyframes", csv.string()));
  std::string line;
  if (!std::getline(in, line)) return fail(ErrorKind::parse, fmt::format("{}:1: empty keyframe file", csv.string()));
  std::vector<std::string> cols;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
  }
  if (cols.empty() || cols[0] != "t")
    return fail(ErrorKind::parse, fmt::format("{}:1: the header must start with 't'", csv.string()));
  std::vector<int> column_of(names.size(), -1);
  for (std::size_t k = 1; k < cols.size(); ++k) {
    const auto it = std::find(names.begin(), names.end(), cols[k]);
    if (it == names.end())
      return fail(ErrorKind::invalid, fmt::format("{}:1: column '{}' is not a channel", csv.string(), cols[k]));
    column_of[static_cast<std::size_t>(it - names.begin())] = static_cast<int>(k);
  }
  std::vector<JointScript> j(names.size());
  std::size_t line_no = 1;
  double last_t = -1e300;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<double> v;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      char* end = nullptr;
      const double x = std::strtod(c.c_str(), &end);
      if (end == c.c_str() || !std::isfinite(x))
        return fail(ErrorKind::parse, fmt::format("{}:{}: '{}' is not a number", csv.string(), line_no, c));
      v.push_back(x);
    }
    if (v.size() != cols.size())
      return fail(ErrorKind::parse, fmt::format("{}:{}: {} values, the header has {}", csv.string(), line_no, v.size(), cols.size()));
    if (v[0] <= last_t) return fail(ErrorKind::parse, fmt::format("{}:{}: times must increase", csv.string(), line_no));
    last_t = v[0];
    for (std::size_t i = 0; i < names.size(); ++i)
      if (column_of[i] > 0) j[i].keys.emplace_back(v[0], v[static_cast<std::size_t>(column_of[i])] * kDeg);
  }
  return Motion(std::move(j));
}

MockMannequin::MockMannequin(Motion motion, std::vector<EncoderModel> encoders)
    : motion_(std::move(motion)),
      encoders_(std::move(encoders)),
      counts_(encoders_.size(), 0),
      status_(encoders_.size(), 0),
      forced_(encoders_.size(), -1),
      frozen_(encoders_.size(), 0),
      frozen_count_(encoders_.size(), 0) {}

std::uint16_t MockMannequin::count(std::size_t j, double t) const noexcept {
  if (j >= encoders_.size()) return 0;
  if (forced_[j] >= 0) return static_cast<std::uint16_t>(forced_[j]);
  if (frozen_[j]) return frozen_count_[j];
  const EncoderModel& e = encoders_[j];
  double c = std::round(e.zero + e.direction * motion_.angle(j, t) / kTwoPi * e.counts_per_rev);
  c -= e.counts_per_rev * std::floor(c / e.counts_per_rev);
  return static_cast<std::uint16_t>(c);
}

void MockMannequin::freeze_joint(std::size_t j, bool on, double t) {
  if (j >= encoders_.size()) return;
  if (on) frozen_count_[j] = count(j, t);
  frozen_[j] = on ? 1 : 0;
}
void MockMannequin::set_status(std::size_t j, std::uint8_t s) {
  if (j < status_.size()) status_[j] = s;
}
void MockMannequin::force_count(std::size_t j, int c) {
  if (j < forced_.size()) forced_[j] = c;
}

void MockMannequin::fill_counts(double t) {
  for (std::size_t j = 0; j < encoders_.size(); ++j) counts_[j] = count(j, t);
}

template <class Sink>
std::size_t MockMannequin::emit_can_to(std::int64_t t_ns, bool fd, Sink&& sink) {
  fill_counts(static_cast<double>(t_ns) * 1e-9);
  const auto n = std::min(counts_.size(), kRefMaxJoints);
  const std::span<const std::uint16_t> c(counts_.data(), n);
  const std::span<const std::uint8_t> s(status_.data(), n);
  std::size_t accepted = 0;
  if (fd) {
    if (sink(encode_reference_canfd(c, s, can_counter_, t_ns))) ++accepted;
  } else {
    CanFrame frames[kRefGroups];
    const std::size_t k = encode_reference_can(c, s, can_counter_, frames, t_ns);
    for (std::size_t i = 0; i < k; ++i)
      if (sink(frames[i])) ++accepted;
  }
  can_counter_ = static_cast<std::uint8_t>((can_counter_ + 1) & 0x0F);
  return accepted;
}

std::size_t MockMannequin::emit_can(std::int64_t t_ns, MockCanBus& bus, bool fd) {
  return emit_can_to(t_ns, fd, [&](const CanFrame& f) { return bus.push(f); });
}
std::size_t MockMannequin::emit_can(std::int64_t t_ns, CanTransport& link, bool fd) {
  return emit_can_to(t_ns, fd, [&](const CanFrame& f) { return link.send(f); });
}

HidReport MockMannequin::hid_report(std::int64_t t_ns) {
  fill_counts(static_cast<double>(t_ns) * 1e-9);
  const auto n = std::min(counts_.size(), kRefMaxJoints);
  const HidReport r = encode_reference_hid(std::span<const std::uint16_t>(counts_.data(), n),
                                               std::span<const std::uint8_t>(status_.data(), n), hid_counter_, t_ns);
  hid_counter_ = static_cast<std::uint8_t>((hid_counter_ + 1) & 0x0F);
  return r;
}

bool MockMannequin::emit_hid(std::int64_t t_ns, MockHidDevice& device) { return device.push(hid_report(t_ns)); }

void MockMannequin::add_quadrature(std::size_t joint, std::uint16_t first_line, double cpr) {
  quads_.push_back({joint, first_line, cpr, 0, false});
}

std::int64_t MockMannequin::quadrature_count(std::size_t joint) const noexcept {
  for (const auto& q : quads_)
    if (q.joint == joint) return q.count;
  return 0;
}

std::size_t MockMannequin::emit_gpio(std::int64_t t_ns, MockGpioLines& lines) {
  std::size_t edges = 0;
  for (auto& q : quads_) {
    const double angle = motion_.angle(q.joint, static_cast<double>(t_ns) * 1e-9);
    const auto target = static_cast<std::int64_t>(std::llround(angle / kTwoPi * q.cpr));
    if (!q.started) {  // the decoder starts from the lines' initial levels: count 0 = state 00
      q.count = target;
      q.started = true;
      const auto ph = ((q.count % 4) + 4) % 4;  // Gray sequence 00, 10, 11, 01
      lines.set_level(q.line, ph == 1 || ph == 2, t_ns);
      lines.set_level(static_cast<std::uint16_t>(q.line + 1), ph == 2 || ph == 3, t_ns);
      continue;
    }
    const std::int64_t steps = target - q.count;
    const std::int64_t n = std::llabs(steps);
    for (std::int64_t k = 0; k < n; ++k) {
      const std::int64_t t = gpio_last_ns_ + (t_ns - gpio_last_ns_) * (k + 1) / (n + 1);
      q.count += steps > 0 ? 1 : -1;
      const auto ph = ((q.count % 4) + 4) % 4;
      const bool a = ph == 1 || ph == 2, b = ph == 2 || ph == 3;
      if (lines.level(q.line) != a) {
        lines.set_level(q.line, a, t);
        ++edges;
      }
      if (lines.level(static_cast<std::uint16_t>(q.line + 1)) != b) {
        lines.set_level(static_cast<std::uint16_t>(q.line + 1), b, t);
        ++edges;
      }
      const auto cpr = static_cast<std::int64_t>(q.cpr);
      if (((q.count % cpr) + cpr) % cpr == 0) {  // index pulse, a quarter step wide
        lines.set_level(static_cast<std::uint16_t>(q.line + 2), true, t);
        lines.set_level(static_cast<std::uint16_t>(q.line + 2), false, t + 1);
        edges += 2;
      }
    }
  }
  gpio_last_ns_ = t_ns;
  return edges;
}

}  // namespace osteon
