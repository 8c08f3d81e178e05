#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/kernel_endpoints.hpp>

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/uhid.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace osteon {
namespace {

bool write_event(int fd, const uhid_event& ev) noexcept {
  const ssize_t n = ::write(fd, &ev, sizeof(ev));
  return n == static_cast<ssize_t>(sizeof(ev));
}

Result<void> write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
  f.flush();
  if (!f) return fail(ErrorKind::io, fmt::format("{}: cannot write '{}'", p.string(), text));
  return {};
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::string s;
  std::getline(f, s);
  return s;
}

}  // namespace

Result<std::unique_ptr<UhidDevice>> UhidDevice::open(const Options& options) {
  const int fd = ::open("/dev/uhid", O_RDWR | O_CLOEXEC);
  if (fd < 0)
    return fail(ErrorKind::io, fmt::format("/dev/uhid: cannot open: {} (no uhid in this kernel? the HIL VM has it)",
                                           std::strerror(errno)));
  std::unique_ptr<UhidDevice> d(new UhidDevice(fd, options));
  if (d->options_.descriptor.empty()) {
    const auto desc = reference_hid_descriptor();
    d->options_.descriptor.assign(desc.begin(), desc.end());
  }
  if (auto ok = d->create(); !ok) return std::unexpected(ok.error());
  return d;
}

UhidDevice::~UhidDevice() {
  if (created_) (void)destroy();
  if (fd_ >= 0) ::close(fd_);
}

Result<void> UhidDevice::create() {
  if (created_) return {};
  uhid_event ev{};
  ev.type = UHID_CREATE2;
  auto& c = ev.u.create2;
  std::snprintf(reinterpret_cast<char*>(c.name), sizeof(c.name), "%s", options_.name.c_str());
  std::snprintf(reinterpret_cast<char*>(c.uniq), sizeof(c.uniq), "%s", options_.uniq.c_str());
  std::snprintf(reinterpret_cast<char*>(c.phys), sizeof(c.phys), "osteon-mock");
  if (options_.descriptor.size() > sizeof(c.rd_data))
    return fail(ErrorKind::invalid, "uhid: report descriptor too long");
  c.rd_size = static_cast<__u16>(options_.descriptor.size());
  std::memcpy(c.rd_data, options_.descriptor.data(), options_.descriptor.size());
  c.bus = 0x03;  // BUS_USB
  c.vendor = options_.vendor;
  c.product = options_.product;
  c.version = 1;
  if (!write_event(fd_, ev)) return fail(ErrorKind::io, fmt::format("/dev/uhid: UHID_CREATE2 failed: {}", std::strerror(errno)));
  created_ = true;
  return {};
}

Result<void> UhidDevice::destroy() {
  if (!created_) return {};
  uhid_event ev{};
  ev.type = UHID_DESTROY;
  created_ = false;
  if (!write_event(fd_, ev)) return fail(ErrorKind::io, fmt::format("/dev/uhid: UHID_DESTROY failed: {}", std::strerror(errno)));
  return {};
}

bool UhidDevice::send(const HidReport& report) noexcept {
  if (!created_ || report.len > UHID_DATA_MAX) return false;
  uhid_event ev{};
  ev.type = UHID_INPUT2;
  ev.u.input2.size = report.len;
  std::memcpy(ev.u.input2.data, report.data, report.len);
  return write_event(fd_, ev);
}

Result<std::unique_ptr<GpioSimChip>> GpioSimChip::create(const std::string& name, unsigned lines) {
  const std::filesystem::path root = "/sys/kernel/config/gpio-sim";
  std::error_code ec;
  if (!std::filesystem::exists(root, ec))
    return fail(ErrorKind::io, fmt::format("{}: missing (configfs not mounted, or no gpio-sim module; the HIL VM has it)",
                                           root.string()));
  std::unique_ptr<GpioSimChip> chip(new GpioSimChip());
  chip->config_dir_ = (root / name).string();
  std::filesystem::create_directory(chip->config_dir_, ec);
  if (ec) return fail(ErrorKind::io, fmt::format("{}: cannot create: {}", chip->config_dir_, ec.message()));
  const auto bank = std::filesystem::path(chip->config_dir_) / "gpio-bank0";
  std::filesystem::create_directory(bank, ec);
  if (ec) return fail(ErrorKind::io, fmt::format("{}: cannot create: {}", bank.string(), ec.message()));
  if (auto ok = write_text(bank / "num_lines", std::to_string(lines)); !ok) return std::unexpected(ok.error());
  if (auto ok = write_text(bank / "label", name); !ok) return std::unexpected(ok.error());
  for (unsigned l = 0; l < lines; ++l) {
    const auto ld = bank / fmt::format("line{}", l);
    std::filesystem::create_directory(ld, ec);
    if (!ec) (void)write_text(ld / "name", fmt::format("{}-{}", name, l));
  }
  if (auto ok = write_text(std::filesystem::path(chip->config_dir_) / "live", "1"); !ok) return std::unexpected(ok.error());
  chip->device_ = read_text(std::filesystem::path(chip->config_dir_) / "dev_name");
  chip->chip_ = read_text(bank / "chip_name");
  for (unsigned l = 0; l < lines; ++l) {
    const auto pull = fmt::format("/sys/devices/platform/{}/{}/sim_gpio{}/pull", chip->device_, chip->chip_, l);
    const int fd = ::open(pull.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) return fail(ErrorKind::io, fmt::format("{}: cannot open: {}", pull, std::strerror(errno)));
    chip->pull_fds_.push_back(fd);
  }
  return chip;
}

GpioSimChip::~GpioSimChip() {
  for (int fd : pull_fds_) ::close(fd);
  if (config_dir_.empty()) return;
  (void)write_text(std::filesystem::path(config_dir_) / "live", "0");
  std::error_code ec;
  const auto bank = std::filesystem::path(config_dir_) / "gpio-bank0";
  for (const auto& e : std::filesystem::directory_iterator(bank, ec))
    if (e.is_directory()) std::filesystem::remove(e.path(), ec);
  std::filesystem::remove(bank, ec);
  std::filesystem::remove(config_dir_, ec);
}

bool GpioSimChip::set_level(unsigned line, bool high) noexcept {
  if (line >= pull_fds_.size()) return false;
  const char* v = high ? "pull-up" : "pull-down";
  return ::pwrite(pull_fds_[line], v, std::strlen(v), 0) == static_cast<ssize_t>(std::strlen(v));
}

}  // namespace osteon
