#pragma once
// A whole mannequin simulated behind a mannequin config's transports, as an osteon::bridge
// transport factory: every [[transports]] entry of the config (kind "can", "mock", "hid",
// "gpio", "cia406") gets the in-process mock transport of its kind (MockCanBus, MockHidDevice,
// MockGpioLines of mock_transports.hpp, with their fault injection) wrapped so that the
// cycle's advance(now) sets the link's clock to `now` and makes a MockMannequin
// (mock_mannequin.hpp) emit that transport's traffic due at `now`:
//   can / mock  the reference protocol, classic frames or the CAN FD frame per `fd`
//   hid         the reference HID report
//   gpio        x4 quadrature on each encoder's A, B, Z lines
//   cia406      one MockCia406Node per configured node (NMT, heartbeat, TPDO1 positions)
// Each transport has its own MockMannequin whose joints are exactly what the config's decoder
// of that transport expects (reference protocol joint k = the transport's `joints[k]`, or the
// rig's channel k when absent; the same for the reference HID map; the encoders' channels for
// GPIO; the nodes' channels for CiA 406), all following the same scripted motion by channel name
// (Motion::walking unless scripts are given). The library's sources and cycle (Pipeline::cycle,
// run_cycle) then run on it in simulated time, exactly as on a board.
//
// Usage: create() from the config text, pass it as the factory to Pipeline::parse (or
// parse_mannequin) with the same text. The mocks stay reachable here (fault injection);
// they are shared with the transports the pipeline owns, so either may be destroyed first.
#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/cia406_node.hpp>
#include <osteon/hil_mocks/mock_mannequin.hpp>
#include <osteon/hil_mocks/mock_transports.hpp>
#include <osteon/rt_core/calibration.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

struct SimulatedMannequinOptions {
  // The motion by rig channel (the config's [[channels]] order); empty: Motion::walking of the
  // rig's channel names.
  std::vector<JointScript> scripts;
  // When the GPIO lines take their first levels (the encoders' power-up): the edges from the
  // all-low lines a decoder assumes at start to that state are delivered at the first receive,
  // one at a time (so that they count as legal steps).
  std::int64_t power_up_ns = 0;
  std::size_t capacity = 4096;  // each mock link's ring (items)
};

class SimulatedMannequin final : public TransportFactory {
 public:
  // One config transport, as simulated.
  struct Link {
    std::size_t index = 0;              // position in [[transports]]
    std::string kind;                   // "can", "mock", "hid", "gpio", "cia406"
    bool fd = false;                    // can / mock: the CAN FD frame
    std::vector<std::string> channels;  // what it carries, in protocol (encoder, node) order
    bool opened = false;                // the factory built it (the pipeline owns the transport)
  };

  // Reads the config's rig and transports (the same text the pipeline is parsed from). Fails
  // for what it cannot simulate: a DBC protocol, a custom HID map, a reference joint that is
  // not a 12-bit absolute encoder, a GPIO encoder without a Z line or with a gear / direction.
  [[nodiscard]] static Result<std::unique_ptr<SimulatedMannequin>> create(std::string_view config_text,
                                                                          const std::string& source,
                                                                          SimulatedMannequinOptions options = {});
  ~SimulatedMannequin() override;
  SimulatedMannequin(const SimulatedMannequin&) = delete;
  SimulatedMannequin& operator=(const SimulatedMannequin&) = delete;

  // ---- TransportFactory ----
  Result<std::unique_ptr<CanTransport>> can(std::size_t index, const SocketCanOptions& o) override;
  Result<std::unique_ptr<HidTransport>> hid(std::size_t index, const HidOptions& o) override;
  Result<std::unique_ptr<GpioTransport>> gpio(std::size_t index, const GpioOptions& o) override;
  Result<std::unique_ptr<CanTransport>> mock(std::size_t index, const MockMannequinSpec& spec) override;

  // ---- what it built ----
  [[nodiscard]] const std::vector<std::string>& channel_names() const noexcept;  // the rig's, in order
  [[nodiscard]] std::size_t link_count() const noexcept;
  [[nodiscard]] const Link& link(std::size_t index) const;
  // The channel -> transport mapping: the transports (indices) carrying `channel` (empty: none,
  // the channel stays unseen).
  [[nodiscard]] std::vector<std::size_t> transports_of(std::string_view channel) const;
  // One line per transport: "transports[1] hid: hips_flexion, ...".
  [[nodiscard]] std::string describe() const;

  // ---- the mocks, for fault injection (throw std::out_of_range if `index` is no such kind) ----
  [[nodiscard]] MockCanBus& can_bus(std::size_t index);  // can, mock, cia406
  [[nodiscard]] MockHidDevice& hid_device(std::size_t index);
  [[nodiscard]] MockGpioLines& gpio_lines(std::size_t index);
  [[nodiscard]] MockMannequin& mannequin(std::size_t index);  // the one behind transport `index`

  // ---- mannequin faults by channel name, on every transport carrying it (false: none) ----
  bool freeze_joint(std::string_view channel, bool on, std::int64_t t_ns);
  bool set_status(std::string_view channel, std::uint8_t status);
  bool force_count(std::string_view channel, int count);  // -1: off

  // ---- the script ----
  // The scripted angle of a channel at t (radians): what the transport carrying it emits.
  [[nodiscard]] double angle(std::string_view channel, std::int64_t t_ns) const;
  [[nodiscard]] double angle(std::size_t channel, std::int64_t t_ns) const;
  // The x4 count a GPIO encoder's lines have reached (MockMannequin::quadrature_count).
  [[nodiscard]] std::int64_t quadrature_count(std::string_view channel) const;
  // The zero offsets of the GPIO (incremental) channels that make their decoded angle the
  // scripted one: what `osteon calibrate --zero` would capture at power-up if the joint were at
  // its scripted angle 0 then. Known once the pipeline built the GPIO transports.
  [[nodiscard]] CalibrationSet power_up_calibration() const;

  struct State;  // per transport, shared with the transports handed out

 private:
  SimulatedMannequin() = default;
  std::vector<std::string> names_;
  std::vector<ChannelCalibration> calibration_;
  std::vector<JointScript> scripts_;
  SimulatedMannequinOptions options_;
  std::vector<std::shared_ptr<State>> links_;
  [[nodiscard]] State& opened(std::size_t index, std::string_view want) const;
  Result<State*> prepare(std::size_t index, std::initializer_list<std::string_view> kinds) const;
  [[nodiscard]] Motion motion_of(const std::vector<std::string>& channels) const;
};

}  // namespace osteon
