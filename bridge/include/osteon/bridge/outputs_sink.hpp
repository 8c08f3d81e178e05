#pragma once
// The loop's hand-off to the simulator outputs (osteon::outputs): each cycle's pose becomes one
// PoseFrame, published to every output (each copies it into its own lock-free ring, or its
// shared memory seqlock; the I/O happens on the outputs' own threads).
#include <osteon/bridge/bridge.hpp>

#include <osteon/outputs/openigtlink.hpp>
#include <osteon/outputs/output.hpp>
#include <osteon/outputs/pose_frame.hpp>
#include <osteon/outputs/pose_lines.hpp>
#include <osteon/outputs/shm.hpp>
#include <osteon/outputs/udp.hpp>

#include <fmt/format.h>

#include <charconv>
#include <chrono>
#include <thread>
#include <memory>
#include <string>
#include <vector>

namespace osteon {

class OutputsSink final : public PoseSink {
 public:
  static Result<std::uint16_t> port_of(std::string_view flag, std::string_view text) {
    unsigned v = 0;
    auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || p != text.data() + text.size() || v > 65535)
      return fail(ErrorKind::invalid, fmt::format("{} {}: not a port number", flag, text));
    return static_cast<std::uint16_t>(v);
  }
  static Result<std::unique_ptr<OutputsSink>> create(const OutputFlags& f, const SkeletonModel& model) {
    auto sink = std::unique_ptr<OutputsSink>(new OutputsSink());
    auto add = [&](Result<std::unique_ptr<Output>> o) -> Result<void> {
      if (!o) return std::unexpected(o.error());
      if (auto ok = (*o)->start(); !ok) return std::unexpected(ok.error());
      sink->outputs_.push_back(std::move(*o));
      return {};
    };
    const auto& names = model.bone_names;
    if (!f.poses.empty())
      if (auto ok = add(make_pose_lines_output({.path = f.poses}, names)); !ok) return std::unexpected(ok.error());
    if (!f.udp.empty()) {
      const auto colon = f.udp.rfind(':');
      if (colon == std::string::npos) return fail(ErrorKind::invalid, fmt::format("--udp {}: expected HOST:PORT", f.udp));
      UdpOptions u;
      u.host = f.udp.substr(0, colon);
      auto port = port_of("--udp", std::string_view(f.udp).substr(colon + 1));
      if (!port) return std::unexpected(port.error());
      u.port = *port;
      if (auto ok = add(make_udp_output(u, names)); !ok) return std::unexpected(ok.error());
    }
    if (!f.igtl.empty()) {
      OpenIGTLinkOptions o;
      const auto colon = f.igtl.rfind(':');
      if (colon != std::string::npos) o.bind_address = f.igtl.substr(0, colon);
      auto port = port_of("--igtl", colon == std::string::npos ? std::string_view(f.igtl) : std::string_view(f.igtl).substr(colon + 1));
      if (!port) return std::unexpected(port.error());
      o.port = *port;
      if (auto ok = add(make_openigtlink_output(o, names)); !ok) return std::unexpected(ok.error());
    }
    if (!f.shm.empty())
      if (auto ok = add(make_shm_output({.name = f.shm}, names)); !ok) return std::unexpected(ok.error());
    return sink;
  }
  ~OutputsSink() override { stop(); }
  void stop() noexcept {
    for (auto& o : outputs_) o->stop();
  }
  void publish(const CycleSnapshot& s) noexcept override {
    pose_frame(s, frame_);
    for (auto& o : outputs_) o->publish(frame_);
  }
  // The outputs' PoseFrame of a snapshot: seq from 0 per sink, the first frame's monotonic and
  // wall-clock times (the same values the cycle's state holds: bit for bit).
  void pose_frame(const CycleSnapshot& s, PoseFrame& f) noexcept {
    if (next_seq_ == 0) {
      t_first_ = s.t_ns;
      wall_first_ = s.wall_ns;
    }
    f.seq = next_seq_++;
    f.t_ns = s.t_ns;
    f.t_ns_first = t_first_;
    f.wall_ns_first = wall_first_;
    f.bone_count = s.bone_count;
    for (std::uint32_t b = 0; b < s.bone_count; ++b)
      f.bones[b] = {s.bones[b].position, s.bones[b].orientation, s.bones[b].flags};
  }
  void wait_for_room() override {
    for (auto& o : outputs_) {
      if (o->kind() != "pose-lines" && o->kind() != "udp") continue;  // (shm never queues; OpenIGTLink serves whoever keeps up)
      for (int i = 0; i < 20000; ++i) {  // at most 2 s, then the frame may be dropped (and counted)
        const auto c = o->counters();
        if (c.published - std::min(c.published, c.sent + c.send_errors) < 32) break;
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
    }
  }
  [[nodiscard]] const std::vector<std::unique_ptr<Output>>& outputs() const noexcept { return outputs_; }

 private:
  OutputsSink() = default;
  std::vector<std::unique_ptr<Output>> outputs_;
  std::uint64_t next_seq_ = 0;
  std::int64_t t_first_ = 0, wall_first_ = 0;
  PoseFrame frame_{};
};

}  // namespace osteon
