#include <osteon/rt_core/calibration.hpp>

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Wraps d into [-m/2, m/2).
double wrap_half(double d, double m) noexcept {
  if (d >= 0.5 * m || d < -0.5 * m) d -= m * std::floor(d / m + 0.5);
  return d;
}

double lowpass_alpha(double cutoff_hz, double dt) noexcept {
  const double tau = 1.0 / (kTwoPi * cutoff_hz);
  return 1.0 / (1.0 + tau / dt);
}

}  // namespace

void calibrate_reading(const ChannelCalibration& cal, ChannelState& s, double raw, std::int64_t t_ns) noexcept {
  if (!std::isfinite(raw)) {
    s.faulted = true;
    return;
  }
  const ChannelState before = s;  // restored when this reading's results are not finite
  const bool first = !s.seen;
  switch (cal.kind) {
    case ChannelKind::absolute: {
      const double n = cal.counts_per_rev;
      if (first) {
        s.unwrapped = cal.zero_offset + wrap_half(raw - cal.zero_offset, n);
      } else {
        double d = raw - s.last_raw;
        if (d >= 0.5 * n || d < -0.5 * n) {
          d = wrap_half(d, n);
          ++s.rollovers;
        }
        s.unwrapped += d;
      }
      s.angle = cal.direction * kTwoPi * (s.unwrapped - cal.zero_offset) / (n * cal.gear_ratio);
      break;
    }
    case ChannelKind::incremental: {
      const double m = std::ldexp(1.0, static_cast<int>(cal.counter_bits));
      if (first) {
        s.unwrapped = raw;
      } else {
        double d = raw - s.last_raw;
        if (d >= 0.5 * m || d < -0.5 * m) {
          d = wrap_half(d, m);
          ++s.rollovers;
        }
        s.unwrapped += d;
      }
      s.angle = cal.direction * kTwoPi * (s.unwrapped - cal.zero_offset) / (cal.counts_per_rev * cal.gear_ratio);
      break;
    }
    case ChannelKind::angle:
      s.unwrapped = raw;
      s.angle = cal.direction * (raw - cal.zero_offset) / cal.gear_ratio;
      break;
  }
  const double dt = first ? 0.0 : static_cast<double>(t_ns - s.last_ns) * 1e-9;
  if (first || !(dt > 0.0) || cal.filter.kind == FilterKind::none) {
    if (first || cal.filter.kind == FilterKind::none) {
      s.filtered = s.angle;
      s.speed = 0.0;
    }
  } else if (cal.filter.kind == FilterKind::lowpass) {
    s.filtered += lowpass_alpha(cal.filter.cutoff_hz, dt) * (s.angle - s.filtered);
  } else {  // One Euro filter
    const double dx = (s.angle - s.filtered) / dt;
    s.speed += lowpass_alpha(cal.filter.d_cutoff_hz, dt) * (dx - s.speed);
    const double cutoff = cal.filter.min_cutoff_hz + cal.filter.beta * std::abs(s.speed);
    s.filtered += lowpass_alpha(cutoff, dt) * (s.angle - s.filtered);
  }
  // A finite but absurd value (e.g. 1e192 counts) can overflow the unwrapping or the filter's
  // speed to inf and then NaN, which would poison the channel for good: such a reading is a
  // fault, and the channel keeps its previous state.
  if (!std::isfinite(s.unwrapped) || !std::isfinite(s.angle) || !std::isfinite(s.filtered) || !std::isfinite(s.speed)) {
    s = before;
    s.faulted = true;
    return;
  }
  s.last_raw = raw;
  s.last_ns = t_ns;
  s.seen = true;
  s.faulted = false;
}

// ---- the calibration file ----

namespace {

constexpr std::string_view kCalFormat = "osteon-calibration/1";
constexpr std::string_view kCrcPrefix = "# osteon-crc32: ";

std::uint32_t crc_of(std::string_view body) {
  return static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
}

std::string quote(std::string_view s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

}  // namespace

Result<void> save_calibration(const CalibrationSet& set, const std::filesystem::path& path, const FileOps& ops) {
  std::string body = fmt::format("format = \"{}\"\n\n", kCalFormat);
  for (const auto& e : set.entries) {
    if (!std::isfinite(e.zero_offset))
      return fail(ErrorKind::invalid, fmt::format("{}: channel '{}': non-finite zero offset", path.string(), e.channel));
    body += fmt::format("[channels.{}]\nzero_offset = {:.17g}\n\n", quote(e.channel), e.zero_offset);
  }
  const std::string text = body + fmt::format("{}{:08x}\n", kCrcPrefix, crc_of(body));

  // Atomic replace: write a temporary file next to the target, fsync it, rename over the
  // target, fsync the folder. A failure at any point leaves the previous file intact.
  const std::filesystem::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(ErrorKind::io, fmt::format("{}: cannot create: {}", tmp.string(), std::strerror(errno)));
  auto write_fn = ops.write != nullptr ? ops.write : +[](int f, const void* d, unsigned long n) -> long {
    return static_cast<long>(::write(f, d, n));
  };
  std::size_t done = 0;
  while (done < text.size()) {
    const long n = write_fn(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return fail(ErrorKind::io, fmt::format("{}: write failed after {} of {} bytes: {}; the previous file is "
                                             "unchanged",
                                             path.string(), done, text.size(), std::strerror(err)));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return fail(ErrorKind::io, fmt::format("{}: fsync failed: {}", tmp.string(), std::strerror(errno)));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return fail(ErrorKind::io, fmt::format("{}: rename failed: {}", path.string(), std::strerror(err)));
  }
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

Result<CalibrationSet> parse_calibration(const std::string& text, const std::string& source) {
  const auto pos = text.rfind(kCrcPrefix);
  if (pos == std::string::npos || (pos > 0 && text[pos - 1] != '\n'))
    return fail(ErrorKind::parse, fmt::format("{}: no checksum line: truncated or not an osteon calibration file", source));
  const std::string_view body(text.data(), pos);
  const std::string hex = text.substr(pos + kCrcPrefix.size(), 8);
  std::uint32_t stored = 0;
  if (hex.size() != 8 || std::sscanf(hex.c_str(), "%8x", &stored) != 1)
    return fail(ErrorKind::parse, fmt::format("{}: malformed checksum line", source));
  if (stored != crc_of(body))
    return fail(ErrorKind::parse, fmt::format("{}: checksum mismatch: the file is corrupted", source));
  toml::table doc;
  try {
    doc = toml::parse(body, source);
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  if (doc["format"].value<std::string>() != std::string(kCalFormat))
    return fail(ErrorKind::invalid, fmt::format("{}: key 'format' must be \"{}\"", source, kCalFormat));
  CalibrationSet set;
  if (const auto* channels = doc["channels"].as_table()) {
    for (const auto& [name, node] : *channels) {
      const auto* t = node.as_table();
      const auto z = t ? (*t)["zero_offset"].value<double>() : std::nullopt;
      if (!z || !std::isfinite(*z))
        return fail(ErrorKind::invalid, fmt::format("{}:{}: channel '{}': key 'zero_offset' must be a finite number",
                                                    source, node.source().begin.line, name.str()));
      set.entries.push_back({std::string(name.str()), *z});
    }
  }
  return set;
}

Result<CalibrationSet> load_calibration(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read calibration file", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_calibration(ss.str(), path.string());
}

}  // namespace osteon
