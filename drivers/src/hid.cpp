#include "osteon/drivers/hid.hpp"

#include "clock.hpp"

#include <fmt/format.h>
#include <hidapi.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <mutex>

namespace osteon {
namespace {

using Clock = std::chrono::steady_clock;

std::string narrow(const wchar_t* w) {
  if (w == nullptr) return "no reason given";
  std::string s;
  for (; *w != L'\0'; ++w) s.push_back(*w >= 0x20 && *w < 0x7f ? static_cast<char>(*w) : '?');
  return s;
}

std::string describe(const HidOptions& o) {
  if (!o.path.empty()) return fmt::format("HID device {}", o.path);
  if (!o.serial.empty()) return fmt::format("HID device {:04x}:{:04x}:{}", o.vendor_id, o.product_id, o.serial);
  return fmt::format("HID device {:04x}:{:04x}", o.vendor_id, o.product_id);
}

int hidapi_read(void* device, std::uint8_t* buffer, std::size_t length) noexcept {
  return hid_read_timeout(static_cast<hid_device*>(device), buffer, length, 0);
}
void hidapi_close(void* device) noexcept { hid_close(static_cast<hid_device*>(device)); }

HidBackend hidapi_backend(const HidOptions& o) {
  HidBackend b;
  b.open = [o](std::string& why) -> void* {
    hid_device* d = nullptr;
    if (!o.path.empty()) {
      d = hid_open_path(o.path.c_str());
    } else {
      std::wstring serial(o.serial.begin(), o.serial.end());
      d = hid_open(o.vendor_id, o.product_id, o.serial.empty() ? nullptr : serial.c_str());
    }
    if (d == nullptr) why = narrow(hid_error(nullptr));
    return d;
  };
  b.read = &hidapi_read;
  b.close = &hidapi_close;
  return b;
}

}  // namespace

std::int64_t hid_backoff_delay_ns(unsigned failures, std::int64_t min_ns, std::int64_t max_ns) noexcept {
  std::int64_t d = std::max<std::int64_t>(min_ns, 1);
  for (unsigned i = 0; i < failures && d < max_ns; ++i) d *= 2;
  return std::min(d, max_ns);
}

HidapiTransport::HidapiTransport(std::string description, const HidOptions& options, HidBackend backend,
                                 void* device)
    : description_(std::move(description)), options_(options), backend_(std::move(backend)), device_(device) {
  thread_ = std::thread([this] { reconnect_loop(); });
}

HidapiTransport::~HidapiTransport() {
  {
    std::lock_guard lk(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
  for (void* d : {device_, handoff_.exchange(nullptr), lost_.exchange(nullptr)})
    if (d != nullptr) backend_.close(d);
}

std::size_t HidapiTransport::receive(std::span<HidReport> out) noexcept {
  if (device_ == nullptr) {
    void* d = handoff_.exchange(nullptr, std::memory_order_acquire);
    if (d == nullptr) return 0;  // still reconnecting
    device_ = d;
    state_.store(LinkState::up, std::memory_order_relaxed);
    AtomicLinkCounters::add(counters_.reconnects);
  }
  const std::size_t want = std::clamp<std::size_t>(options_.report_bytes, 1, sizeof(HidReport::data));
  std::size_t n = 0;
  const std::int64_t now = detail::monotonic_ns();
  while (n < out.size()) {
    HidReport& r = out[n];
    const int got = backend_.read(device_, r.data, want);
    if (got == 0) break;
    if (got < 0) {
      AtomicLinkCounters::add(counters_.errors);
      state_.store(LinkState::down, std::memory_order_relaxed);
      lost_.store(device_, std::memory_order_release);  // the reconnect thread closes it
      device_ = nullptr;
      break;
    }
    const std::size_t len = std::min(static_cast<std::size_t>(got), want);
    r.len = static_cast<std::uint16_t>(len);
    std::memset(r.data + len, 0, sizeof(r.data) - len);
    r.t_ns = now;
    ++n;
  }
  if (n == out.size() && n > 0) AtomicLinkCounters::add(counters_.budget_stops);  // the rest stays queued
  AtomicLinkCounters::add(counters_.received, n);
  return n;
}

LinkState HidapiTransport::state() const noexcept { return state_.load(std::memory_order_relaxed); }
LinkCounters HidapiTransport::counters() const noexcept { return counters_.snapshot(); }

std::string HidapiTransport::last_error() const {
  std::lock_guard lk(mutex_);
  return last_error_;
}

void HidapiTransport::reconnect_loop() {
  const auto idle = std::chrono::nanoseconds(std::min<std::int64_t>(options_.backoff_min_ns, 10'000'000));
  std::unique_lock lk(mutex_);
  bool reconnecting = false;
  unsigned failures = 0;
  Clock::time_point next{};
  while (!stop_) {
    if (void* d = lost_.exchange(nullptr, std::memory_order_acquire)) {
      lk.unlock();
      backend_.close(d);
      lk.lock();
      reconnecting = true;
      failures = 0;
      next = Clock::now() + std::chrono::nanoseconds(
                                hid_backoff_delay_ns(0, options_.backoff_min_ns, options_.backoff_max_ns));
    }
    if (reconnecting && Clock::now() >= next) {
      lk.unlock();
      std::string why;
      void* d = backend_.open(why);  // may block: this is not the cycle's thread
      lk.lock();
      if (d != nullptr) {
        handoff_.store(d, std::memory_order_release);
        reconnecting = false;
      } else {
        failed_opens_.fetch_add(1);
        last_error_ = fmt::format("{}: cannot reopen: {}", description_, why);
        ++failures;
        next = Clock::now() + std::chrono::nanoseconds(hid_backoff_delay_ns(
                                  failures, options_.backoff_min_ns, options_.backoff_max_ns));
      }
      continue;
    }
    auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(idle);
    if (reconnecting) wait = std::min(wait, std::chrono::duration_cast<std::chrono::nanoseconds>(next - Clock::now()));
    wake_.wait_for(lk, wait, [this] { return stop_; });
  }
}

Result<std::unique_ptr<HidapiTransport>> open_hid(const HidOptions& options, HidBackend backend) {
  const std::string what = describe(options);
  if (options.path.empty() && options.vendor_id == 0 && options.product_id == 0)
    return fail(ErrorKind::invalid, what + ": give a /dev/hidrawN path or a vendor:product id");
  if (options.report_bytes == 0 || options.report_bytes > sizeof(HidReport::data))
    return fail(ErrorKind::invalid, fmt::format("{}: report_bytes must be 1..{}", what, sizeof(HidReport::data)));
  if (options.backoff_min_ns <= 0 || options.backoff_max_ns < options.backoff_min_ns)
    return fail(ErrorKind::invalid, what + ": need 0 < backoff_min_ns <= backoff_max_ns");
  if (!backend.open || backend.read == nullptr || backend.close == nullptr)
    return fail(ErrorKind::invalid, what + ": incomplete HID backend");
  std::string why;
  void* d = backend.open(why);
  if (d == nullptr) return fail(ErrorKind::io, fmt::format("{}: cannot open: {}", what, why));
  return std::make_unique<HidapiTransport>(what, options, std::move(backend), d);
}

Result<std::unique_ptr<HidapiTransport>> open_hid(const HidOptions& options) {
  static std::once_flag init;
  static int init_result = 0;
  std::call_once(init, [] { init_result = hid_init(); });
  if (init_result != 0)
    return fail(ErrorKind::io, fmt::format("{}: hid_init failed: {}", describe(options), narrow(hid_error(nullptr))));
  return open_hid(options, hidapi_backend(options));
}

}  // namespace osteon
