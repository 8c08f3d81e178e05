#pragma once
// An in-process mannequin bench: the mock mannequin -> mock transports (CAN, HID, GPIO) ->
// decoders (the reference DBC, the reference HID map, a quadrature decoder) -> rt_core step.
// The same cycle code a board runs, on any machine, deterministic (simulated time).
#include "../rt_core/test_model.hpp"

#include <osteon/firmware_bridge/can_decoder.hpp>
#include <osteon/firmware_bridge/hid_map.hpp>
#include <osteon/firmware_bridge/quadrature.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/mock_mannequin.hpp>

#include <array>
#include <optional>

namespace osteon::test {

// mixed: as the HIL's mixed scenario, CAN FD for the first kMixedCanChannels channels and HID for
// the others, at once (with gpio: the elbow on GPIO too).
enum class Transport { can, canfd, hid, mixed };
inline constexpr std::size_t kMixedCanChannels = 16;

struct MannequinBench {
  static constexpr double kZero = 2048.0;       // every absolute encoder's zero count
  static constexpr double kQuadCpr = 2000.0;    // 500-line encoder, x4
  std::vector<std::string> names;               // channel names, model order
  std::unique_ptr<SkeletonModel> model;
  std::unique_ptr<PoseState> state;
  std::unique_ptr<MockMannequin> mannequin;
  MockCanBus bus{4096};
  MockHidDevice hid{4096};
  MockGpioLines lines{3, 1 << 16};
  std::optional<CanDecoder> can;
  std::optional<HidDecoder> hid_decoder;
  std::optional<QuadratureDecoder> quad;
  Transport transport;
  bool gpio_elbow;
  std::size_t elbow = 0;  // channel index of elbow_l (the GPIO one when gpio_elbow)
  std::array<CanFrame, 64> frames{};
  std::array<HidReport, 16> reports{};
  std::array<GpioEdge, 4096> edges{};
  std::array<Reading, 512> readings{};
  StepStatus last_status = StepStatus::ok;

  MannequinBench(Transport t, bool gpio) : transport(t), gpio_elbow(gpio) {
    auto rig = parse_rig_config(builtin_rig_text(), "<builtin rig>");
    if (!rig) throw std::runtime_error(rig.error().message);
    // The reference protocol carries 12-bit absolute counts: every channel becomes one, no
    // smoothing (so the recovered angles can be compared with the script exactly).
    for (auto& c : rig->channels) {
      c.calibration = ChannelCalibration{};
      c.calibration.counts_per_rev = 4096;
      c.calibration.zero_offset = kZero;
    }
    if (gpio) {  // elbow_l moves to the last channel, on a GPIO quadrature encoder
      auto it = std::find_if(rig->channels.begin(), rig->channels.end(), [](const auto& c) { return c.name == "elbow_l"; });
      ChannelConfig e = *it;
      rig->channels.erase(it);
      e.calibration.kind = ChannelKind::incremental;
      e.calibration.counts_per_rev = kQuadCpr;
      e.calibration.counter_bits = 62;
      e.calibration.zero_offset = 0.0;  // set after the first edges: "this is where we started"
      rig->channels.push_back(e);
    }
    auto m = build_skeleton_model(builtin_bones(0.01), *rig);
    if (!m) throw std::runtime_error(m.error().message);
    model = std::make_unique<SkeletonModel>(std::move(*m));
    names = model->channel_names;
    elbow = *model->channel_index("elbow_l");
    mannequin = std::make_unique<MockMannequin>(
        Motion::walking(names), std::vector<EncoderModel>(names.size(), {4096.0, kZero, 1.0}));
    const std::size_t can_joints = gpio ? names.size() - 1 : names.size();
    const auto dir = std::filesystem::path(OSTEON_SOURCE_DIR) / "firmware_bridge/data";
    auto dbc = load_dbc(dir / "osteon-mannequin.dbc");
    if (!dbc) throw std::runtime_error(dbc.error().message);
    auto dec = CanDecoder::create(*dbc, reference_can_config(can_joints, 0, t == Transport::canfd || t == Transport::mixed));
    if (!dec) throw std::runtime_error(dec.error().message);
    can.emplace(std::move(*dec));
    auto map = load_hid_map(dir / "osteon-mannequin-hid.toml");
    if (!map) throw std::runtime_error(map.error().message);
    hid_decoder.emplace(std::move(*map));
    if (gpio) {
      mannequin->add_quadrature(elbow, 0, kQuadCpr);
      mannequin->emit_gpio(0, lines);  // initial levels
      QuadratureConfig qc;
      qc.line_a = 0;
      qc.line_b = 1;
      qc.line_z = 2;
      qc.channel = static_cast<std::uint16_t>(elbow);
      quad.emplace(qc, lines.level(0), lines.level(1));
      lines.receive(edges);  // the initial levels are not motion
      // Calibrated at start: the decoder's 0 is the joint's angle at power-up.
      auto cal = apply_calibration(*model, {{{"elbow_l", -static_cast<double>(mannequin->quadrature_count(elbow))}}}, "start");
      model = std::make_unique<SkeletonModel>(std::move(*cal));
    }
    state = std::make_unique<PoseState>(*model);
    bus.link().set_now(0);
    hid.link().set_now(0);
    lines.link().set_now(0);
  }

  // One 1 kHz cycle at t_ns: the mannequin sends, the cycle receives, decodes and steps.
  void cycle(std::int64_t t_ns) {
    bus.link().set_now(t_ns);
    hid.link().set_now(t_ns);
    lines.link().set_now(t_ns);
    switch (transport) {
      case Transport::can: mannequin->emit_can(t_ns, bus, false); break;
      case Transport::canfd: mannequin->emit_can(t_ns, bus, true); break;
      case Transport::hid: mannequin->emit_hid(t_ns, hid); break;
      case Transport::mixed:
        mannequin->emit_can(t_ns, bus, true);
        mannequin->emit_hid(t_ns, hid);
        break;
    }
    if (gpio_elbow) mannequin->emit_gpio(t_ns, lines);
    std::size_t n = 0;
    const std::span<Reading> out(readings);
    if (transport == Transport::hid || transport == Transport::mixed) {
      const std::size_t k = hid.receive(reports);
      for (std::size_t i = 0; i < k; ++i) n += hid_decoder->decode(reports[i], out.subspan(n));
    }
    const std::size_t from_hid = n;
    if (transport != Transport::hid) {
      const std::size_t k = bus.receive(frames);
      for (std::size_t i = 0; i < k; ++i) n += can->decode(frames[i], out.subspan(n));
    }
    if (transport == Transport::mixed) {  // each channel from its own transport only
      std::size_t kept = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (i < from_hid ? readings[i].channel >= kMixedCanChannels && !(gpio_elbow && readings[i].channel == elbow)
                         : readings[i].channel < kMixedCanChannels)
          readings[kept++] = readings[i];
      n = kept;
    }
    if (gpio_elbow) {
      const std::size_t e = lines.receive(edges);
      quad->on_edges(std::span<const GpioEdge>(edges.data(), e));
      n += quad->readings(out.subspan(n), t_ns);
    }
    // Only channels of the model: the HID map carries 32 joints, this rig has 30.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (readings[i].channel < model->channel_count) readings[kept++] = readings[i];
    last_status = step(*model, *state, std::span<const Reading>(readings.data(), kept), t_ns);
  }

  // The scripted angle of channel c at t (radians), and the decoded one.
  [[nodiscard]] double script(std::size_t c, std::int64_t t_ns) const { return mannequin->motion().angle(c, static_cast<double>(t_ns) * 1e-9); }
  [[nodiscard]] double decoded(std::size_t c) const { return state->channels[c].angle; }
  [[nodiscard]] double resolution(std::size_t c) const {
    return 2.0 * std::numbers::pi / (gpio_elbow && c == elbow ? kQuadCpr : 4096.0);
  }
};

}  // namespace osteon::test
