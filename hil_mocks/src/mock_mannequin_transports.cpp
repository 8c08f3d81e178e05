#include <osteon/hil_mocks/mock_mannequin_transports.hpp>

#include <osteon/hil_mocks/mock_transports.hpp>

namespace osteon {

namespace {

class MockMannequinBus final : public CanTransport {
 public:
  MockMannequinBus(std::unique_ptr<MockMannequin> m, bool fd) : m_(std::move(m)), fd_(fd) {}
  void advance(std::int64_t now_ns) noexcept override { m_->emit_can(now_ns, bus_, fd_); }
  std::size_t receive(std::span<CanFrame> out) noexcept override { return bus_.receive(out); }
  bool send(const CanFrame& frame) noexcept override { return bus_.send(frame); }
  [[nodiscard]] LinkState state() const noexcept override { return bus_.state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return bus_.counters(); }

 private:
  std::unique_ptr<MockMannequin> m_;
  bool fd_;
  MockCanBus bus_{256};
};

}  // namespace

Result<std::unique_ptr<CanTransport>> make_mock_mannequin_bus(const MockMannequinSpec& spec) {
  Motion motion = Motion::walking(spec.joints);
  if (!spec.keyframes.empty()) {
    auto k = Motion::load_keyframes(spec.keyframes, spec.joints);
    if (!k) return std::unexpected(k.error());
    motion = std::move(*k);
  }
  std::vector<EncoderModel> enc;
  enc.reserve(spec.joints.size());
  for (std::size_t j = 0; j < spec.joints.size(); ++j)
    enc.push_back({4096.0, j < spec.zero_counts.size() ? spec.zero_counts[j] : 0.0,
                   j < spec.directions.size() ? spec.directions[j] : 1.0});
  auto m = std::make_unique<MockMannequin>(std::move(motion), std::move(enc));
  return std::unique_ptr<CanTransport>(std::make_unique<MockMannequinBus>(std::move(m), spec.fd));
}

MockMannequinTransports::MockMannequinTransports(std::unique_ptr<TransportFactory> others)
    : others_(std::move(others)) {}

Result<std::unique_ptr<CanTransport>> MockMannequinTransports::can(std::size_t index, const SocketCanOptions& o) {
  return others_->can(index, o);
}
Result<std::unique_ptr<HidTransport>> MockMannequinTransports::hid(std::size_t index, const HidOptions& o) {
  return others_->hid(index, o);
}
Result<std::unique_ptr<GpioTransport>> MockMannequinTransports::gpio(std::size_t index, const GpioOptions& o) {
  return others_->gpio(index, o);
}
Result<std::unique_ptr<CanTransport>> MockMannequinTransports::mock(std::size_t, const MockMannequinSpec& spec) {
  return make_mock_mannequin_bus(spec);
}

}  // namespace osteon
