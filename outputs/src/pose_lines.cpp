// Pose lines: JSONL, one object per kept frame (see pose_lines.hpp).
#include <osteon/outputs/pose_lines.hpp>

#include "threaded_output.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace osteon {
namespace {

// {:.17g}, plus ".0" when that reads as an integer (so that "-0.0" keeps its sign through a
// JSON parser, and every number is a JSON float); null for NaN / Inf.
void append_number(fmt::memory_buffer& out, double v) {
  if (!std::isfinite(v)) {
    out.append(std::string_view("null"));
    return;
  }
  char tmp[40];
  const auto r = fmt::format_to_n(tmp, sizeof tmp, "{:.17g}", v);
  const std::string_view s(tmp, r.size);
  out.append(s);
  if (s.find_first_of(".eE") == std::string_view::npos) out.append(std::string_view(".0"));
}

void append_json_string(fmt::memory_buffer& out, std::string_view s) {
  out.push_back('"');
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (u < 0x20) {
      fmt::format_to(std::back_inserter(out), "\\u{:04x}", static_cast<unsigned>(u));
    } else {
      out.push_back(c);
    }
  }
  out.push_back('"');
}

class PoseLinesOutput final : public detail::ThreadedOutput {
 public:
  PoseLinesOutput(PoseLinesOptions o, std::vector<std::string> names)
      : ThreadedOutput(std::move(names), o.rate_hz, o.ring_capacity), options_(std::move(o)) {
    // Names are constant: escape them once.
    for (const auto& n : bone_names()) {
      fmt::memory_buffer b;
      append_json_string(b, n);
      quoted_names_.emplace_back(b.data(), b.size());
    }
  }
  ~PoseLinesOutput() override { stop(); }
  std::string_view kind() const noexcept override { return "pose-lines"; }

 protected:
  Result<void> open() override {
    file_ = std::fopen(options_.path.c_str(), "wb");
    if (file_ == nullptr)
      return fail(ErrorKind::io, "pose-lines output " + options_.path + ": cannot create: " + std::strerror(errno));
    if (options_.buffer_bytes > 0) std::setvbuf(file_, nullptr, _IOFBF, options_.buffer_bytes);
    line_ = 0;
    return {};
  }

  void handle(const PoseFrame& frame) noexcept override {
    try {
      write_line(frame);
    } catch (...) {  // fmt's buffer could not grow: the line is lost, counted
      add(send_errors_);
    }
  }

  void idle() noexcept override {
    if (file_ != nullptr && std::fflush(file_) != 0) add(send_errors_);
  }

  void close() noexcept override {
    if (file_ == nullptr) return;
    if (std::fclose(file_) != 0) add(send_errors_);
    file_ = nullptr;
  }

 private:
  void write_line(const PoseFrame& frame) {
    if (line_ == 0) t_first_ns_ = frame.t_ns;
    buf_.clear();
    fmt::format_to(std::back_inserter(buf_), "{{\"seq\": {}, \"t\": ", line_);
    append_number(buf_, static_cast<double>(frame.t_ns - t_first_ns_) * 1e-9);
    buf_.append(std::string_view(", \"bones\": ["));
    const std::size_t n = frame.bone_count;
    for (std::size_t i = 0; i < n; ++i) {
      const PoseFrameBone& b = frame.bones[i];
      if (i != 0) buf_.append(std::string_view(", "));
      buf_.append(std::string_view("{\"name\": "));
      if (i < quoted_names_.size())
        buf_.append(std::string_view(quoted_names_[i]));
      else
        fmt::format_to(std::back_inserter(buf_), "\"bone_{}\"", i);
      buf_.append(std::string_view(", \"position\": ["));
      for (std::size_t k = 0; k < 3; ++k) {
        if (k != 0) buf_.append(std::string_view(", "));
        append_number(buf_, b.position[k]);
      }
      buf_.append(std::string_view("], \"rotation\": ["));
      for (std::size_t k = 0; k < 4; ++k) {
        if (k != 0) buf_.append(std::string_view(", "));
        append_number(buf_, b.rotation[k]);
      }
      buf_.append(std::string_view("], \"flags\": ["));
      bool first = true;
      const auto flag = [&](std::uint8_t bit, std::string_view name) {
        if ((b.flags & bit) == 0) return;
        if (!first) buf_.append(std::string_view(", "));
        first = false;
        buf_.push_back('"');
        buf_.append(name);
        buf_.push_back('"');
      };
      flag(kBoneStale, "stale");
      flag(kBoneClamped, "clamped");
      flag(kBoneFaulted, "fault");
      buf_.append(std::string_view("]}"));
    }
    buf_.append(std::string_view("]}\n"));
    if (std::fwrite(buf_.data(), 1, buf_.size(), file_) == buf_.size()) {
      ++line_;
      add(sent_);
    } else {
      add(send_errors_);
    }
  }

  PoseLinesOptions options_;
  std::vector<std::string> quoted_names_;
  std::FILE* file_ = nullptr;
  fmt::memory_buffer buf_;
  std::uint64_t line_ = 0;
  std::int64_t t_first_ns_ = 0;
};

}  // namespace

Result<std::unique_ptr<Output>> make_pose_lines_output(PoseLinesOptions options, std::vector<std::string> bone_names) {
  if (options.path.empty()) return fail(ErrorKind::invalid, "pose-lines output: no path given");
  return std::unique_ptr<Output>(std::make_unique<PoseLinesOutput>(std::move(options), std::move(bone_names)));
}

}  // namespace osteon
