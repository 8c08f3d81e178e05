#pragma once
// The mock mannequin's real kernel endpoints, for the hardware-in-the-loop VM
// (../shared/notes/hil-vm.md): a uhid device (the reference HID report descriptor) and gpio-sim
// lines (driven through their sysfs pulls). CAN needs nothing here: the mannequin sends through
// osteon's own SocketCAN transport on vcan0 (MockMannequin::emit_can(t, CanTransport&)).
// These need /dev/uhid and configfs gpio-sim: on the build hosts they fail to open with a clear
// error; the HIL suite exercises them.
#include <osteon/drivers/transport.hpp>
#include <osteon/rt_core/error.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace osteon {

// A virtual USB HID device through /dev/uhid. create() is a plug, destroy() an unplug.
class UhidDevice {
 public:
  struct Options {
    std::string name = "osteon mock mannequin";
    std::uint32_t vendor = 0x1209;   // pid.codes test VID
    std::uint32_t product = 0x0057;
    std::string uniq = "osteon-mock-1";  // the serial hidapi reports
    std::vector<std::uint8_t> descriptor;  // empty: the reference protocol's
  };
  [[nodiscard]] static Result<std::unique_ptr<UhidDevice>> open(const Options& options);
  ~UhidDevice();
  UhidDevice(const UhidDevice&) = delete;
  UhidDevice& operator=(const UhidDevice&) = delete;

  [[nodiscard]] Result<void> create();   // plug (done by open)
  [[nodiscard]] Result<void> destroy();  // unplug
  [[nodiscard]] bool created() const noexcept { return created_; }
  // One input report (UHID_INPUT2); false when not plugged or the write failed.
  bool send(const HidReport& report) noexcept;

 private:
  explicit UhidDevice(int fd, Options options) : fd_(fd), options_(std::move(options)) {}
  int fd_ = -1;
  Options options_;
  bool created_ = false;
};

// gpio-sim: a simulated chip made through configfs; set_level() writes the line's pull, which
// the kernel turns into an edge event for whoever requested the line (osteon's GPIO driver).
class GpioSimChip {
 public:
  [[nodiscard]] static Result<std::unique_ptr<GpioSimChip>> create(const std::string& name, unsigned lines);
  ~GpioSimChip();  // removes the chip
  GpioSimChip(const GpioSimChip&) = delete;
  GpioSimChip& operator=(const GpioSimChip&) = delete;

  [[nodiscard]] const std::string& chip_name() const noexcept { return chip_; }  // gpiochipN
  bool set_level(unsigned line, bool high) noexcept;

 private:
  GpioSimChip() = default;
  std::string config_dir_, device_, chip_;
  std::vector<int> pull_fds_;
};

}  // namespace osteon
