#pragma once
// The mock mannequin behind osteon::bridge's transport factory seam: a config's kind = "mock"
// transport becomes a MockMannequin (mock_mannequin.hpp) sending the reference protocol into an
// in-process MockCanBus in the cycle's own time (CanTransport::advance); every other kind is
// built by the wrapped factory (the real drivers by default). `osteon demo` is osteon::bridge +
// this factory + demo_config_text().
#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/mock_mannequin.hpp>

#include <memory>
#include <string_view>

namespace osteon {

class MockMannequinTransports final : public TransportFactory {
 public:
  explicit MockMannequinTransports(std::unique_ptr<TransportFactory> others = device_transports());
  Result<std::unique_ptr<CanTransport>> can(std::size_t index, const SocketCanOptions& o) override;
  Result<std::unique_ptr<HidTransport>> hid(std::size_t index, const HidOptions& o) override;
  Result<std::unique_ptr<GpioTransport>> gpio(std::size_t index, const GpioOptions& o) override;
  Result<std::unique_ptr<CanTransport>> mock(std::size_t index, const MockMannequinSpec& spec) override;

 private:
  std::unique_ptr<TransportFactory> others_;
};

// The mock mannequin of a spec on its own in-process bus: each advance(now) emits the frames of
// the motion at `now` (classic CAN or one CAN FD frame), receive() hands them to the cycle.
[[nodiscard]] Result<std::unique_ptr<CanTransport>> make_mock_mannequin_bus(const MockMannequinSpec& spec);

// The built-in demo (examples/demo-mannequin.toml): the generic skeleton, the mock mannequin
// walking, in process.
[[nodiscard]] std::string_view demo_config_text() noexcept;

}  // namespace osteon
