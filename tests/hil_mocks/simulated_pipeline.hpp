#pragma once
// The library's pipeline (osteon::Pipeline: its sources, decoders, remaps and cycle)
// built from one of the test mannequin configs (tests/data/mannequins/*.toml), every transport
// simulated by osteon::hil_mocks' SimulatedMannequin, run one cycle at a time in simulated time.
// It has no cycle code of its own: cycle() is Pipeline::cycle; what the tests check is what the
// library exposes (the pose state, the cycle snapshot, the sources' stats_json()).
#include <osteon/bridge/pipeline.hpp>
#include <osteon/hil_mocks/simulated_mannequin.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace osteon::test {

// The mannequins of the tests (tests/data/mannequins): the reference protocol over classic CAN,
// classic CAN + the left elbow on a GPIO quadrature encoder, CAN FD, HID, and mixed (CAN FD for
// the first 16 channels, HID for the others, the elbow on GPIO).
enum class Layout { can, can_gpio, canfd, hid, mixed_gpio };

[[nodiscard]] inline const char* config_file(Layout l) noexcept {
  switch (l) {
    case Layout::can: return "can.toml";
    case Layout::can_gpio: return "can-gpio.toml";
    case Layout::canfd: return "canfd.toml";
    case Layout::hid: return "hid.toml";
    case Layout::mixed_gpio: return "mixed-gpio.toml";
  }
  return "";
}

class SimulatedPipeline {
 public:
  explicit SimulatedPipeline(Layout layout, SimulatedMannequinOptions options = {}) : layout_(layout) {
    const auto path = std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/data/mannequins" / config_file(layout);
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path.string() + ": cannot read");
    std::ostringstream text;
    text << in.rdbuf();
    auto sim = SimulatedMannequin::create(text.str(), path.string(), std::move(options));
    if (!sim) throw std::runtime_error(sim.error().message);
    sim_ = std::move(*sim);
    auto p = Pipeline::parse(text.str(), path.string(), path.parent_path(), sim_.get());
    if (!p) throw std::runtime_error(p.error().message);
    pipeline_ = std::move(*p);
    // Incremental encoders count from where they are at power-up: install the zero a calibration
    // (`osteon calibrate --zero`) would capture, before the first cycle.
    const auto cal = sim_->power_up_calibration();
    if (!cal.entries.empty()) {
      Mannequin& m = pipeline_->mannequin();
      auto applied = apply_calibration(*m.model, cal, "power-up");
      if (!applied) throw std::runtime_error(applied.error().message);
      *m.model = std::move(*applied);
    }
  }

  // One cycle of the library at t_ns (the simulated devices emit what is due at t_ns first).
  std::size_t cycle(std::int64_t t_ns) noexcept { return last_readings_ = pipeline_->cycle(t_ns); }

  [[nodiscard]] Layout layout() const noexcept { return layout_; }
  [[nodiscard]] SimulatedMannequin& sim() noexcept { return *sim_; }
  [[nodiscard]] Pipeline& pipeline() noexcept { return *pipeline_; }
  [[nodiscard]] const SkeletonModel& model() const noexcept { return pipeline_->model(); }
  [[nodiscard]] const PoseState& state() const noexcept { return pipeline_->state(); }
  [[nodiscard]] StepStatus last_status() const noexcept {
    return static_cast<StepStatus>(pipeline_->mannequin().snapshot->status);
  }
  [[nodiscard]] std::size_t last_readings() const noexcept { return last_readings_; }
  [[nodiscard]] std::size_t channel(std::string_view name) const { return model().channel_index(name).value(); }

  // The config's first transport of a kind ("can", "hid", "gpio"), or none.
  [[nodiscard]] std::optional<std::size_t> find(std::string_view kind) const noexcept {
    for (std::size_t i = 0; i < sim_->link_count(); ++i)
      if (sim_->link(i).kind == kind) return i;
    return std::nullopt;
  }
  [[nodiscard]] bool has(std::string_view kind) const noexcept { return find(kind).has_value(); }
  [[nodiscard]] std::size_t index(std::string_view kind) const {
    if (auto i = find(kind)) return *i;
    throw std::out_of_range(std::string("no ") + std::string(kind) + " transport in " + config_file(layout_));
  }
  [[nodiscard]] MockCanBus& bus() { return sim_->can_bus(index("can")); }
  [[nodiscard]] MockHidDevice& hid() { return sim_->hid_device(index("hid")); }
  [[nodiscard]] MockGpioLines& lines() { return sim_->gpio_lines(index("gpio")); }

  // A source's counters (decoder and link) as `osteon run --stats` reports them.
  [[nodiscard]] nlohmann::json stats(std::size_t source) const {
    return nlohmann::json::parse(pipeline_->mannequin().sources.at(source)->stats_json());
  }
  [[nodiscard]] nlohmann::json can_stats() const { return stats(index("can")); }
  [[nodiscard]] nlohmann::json hid_stats() const { return stats(index("hid")); }
  [[nodiscard]] nlohmann::json quad_stats() const { return stats(index("gpio")).at("encoders").at(0); }

  // Readings a cycle brings: one per channel of each transport (of those whose link is up now).
  [[nodiscard]] std::size_t full_readings() const {
    std::size_t n = 0;
    for (std::size_t i = 0; i < sim_->link_count(); ++i) n += sim_->link(i).channels.size();
    return n;
  }
  [[nodiscard]] std::size_t up_readings() const {
    std::size_t n = 0;
    for (std::size_t i = 0; i < sim_->link_count(); ++i)
      if (pipeline_->mannequin().sources[i]->state() == LinkState::up) n += sim_->link(i).channels.size();
    return n;
  }

  // The scripted angle of channel c at t (radians), the decoded one, and one encoder step.
  [[nodiscard]] double script(std::size_t c, std::int64_t t_ns) const { return sim_->angle(c, t_ns); }
  [[nodiscard]] double decoded(std::size_t c) const { return state().channels[c].angle; }
  [[nodiscard]] double resolution(std::size_t c) const {
    const auto& cal = model().channels[c];
    return 2.0 * std::numbers::pi / (cal.counts_per_rev * cal.gear_ratio);
  }

 private:
  Layout layout_;
  std::unique_ptr<SimulatedMannequin> sim_;
  std::unique_ptr<Pipeline> pipeline_;
  std::size_t last_readings_ = 0;
};

}  // namespace osteon::test
