#include "osteon/hil_mocks/mock_transports.hpp"

#include <osteon/rt_core/clock.hpp>

#include <algorithm>
#include <ctime>

namespace osteon {
namespace {

// ---- per-type hooks ----

template <class R>
void flip_payload_bit(R& r, std::uint32_t bit) noexcept {
  if (r.len == 0) return;
  const std::uint32_t b = bit % (8U * r.len);
  r.data[b / 8] = static_cast<std::uint8_t>(r.data[b / 8] ^ (1U << (b % 8)));
}

void corrupt_item(CanFrame& f, std::uint32_t bit) noexcept {
  if (f.len == 0) {
    f.id ^= 1U << (bit % 11);  // an identifier bit of an empty frame
  } else {
    flip_payload_bit(f, bit);
  }
}
void corrupt_item(HidReport& r, std::uint32_t bit) noexcept {
  if (r.len == 0) {
    r.len = 1;  // an empty report gains a byte: still in bounds of data[]
    r.data[0] = static_cast<std::uint8_t>(1U << (bit % 8));
  } else {
    flip_payload_bit(r, bit);
  }
}
void corrupt_item(GpioEdge& e, std::uint32_t) noexcept { e.rising = e.rising != 0 ? 0 : 1; }

// Freeze: false = swallow the item; else `item` now carries the last value.
bool freeze_item(const CanFrame& last, bool have_last, CanFrame& item) noexcept {
  if (have_last) {
    const std::int64_t t = item.t_ns;
    item = last;
    item.t_ns = t;
  }
  return true;
}
bool freeze_item(const HidReport& last, bool have_last, HidReport& item) noexcept {
  if (have_last) {
    const std::int64_t t = item.t_ns;
    item = last;
    item.t_ns = t;
  }
  return true;
}
bool freeze_item(const GpioEdge&, bool, GpioEdge&) noexcept { return false; }  // a stuck line has no edges

std::int64_t monotonic_now() noexcept { return monotonic_ns(); }

}  // namespace

// ---- MockLink ----

template <class T>
MockLink<T>::MockLink(std::size_t capacity) : ring_(capacity) {}

template <class T>
bool MockLink<T>::take(std::atomic<std::uint32_t>& budget) noexcept {
  std::uint32_t v = budget.load(std::memory_order_relaxed);
  while (v > 0 && !budget.compare_exchange_weak(v, v - 1, std::memory_order_relaxed)) {
  }
  return v > 0;
}

template <class T>
std::int64_t MockLink<T>::now() const noexcept {
  const std::int64_t n = now_ns_.load(std::memory_order_relaxed);
  return n >= 0 ? n : monotonic_now();
}

template <class T>
void MockLink<T>::set_state(LinkState s) noexcept {
  const LinkState old = state_.exchange(s, std::memory_order_relaxed);
  if (old == s) return;
  AtomicLinkCounters::add(f_states_);
  if (!link_receives(old) && s == LinkState::up) AtomicLinkCounters::add(counters_.reconnects);
  if (s == LinkState::error_warning || s == LinkState::error_passive || s == LinkState::bus_off)
    AtomicLinkCounters::add(counters_.errors);
}

template <class T>
bool MockLink<T>::push(const T& item) noexcept {
  if (!link_receives(state_.load(std::memory_order_relaxed))) {
    AtomicLinkCounters::add(f_lost_);
    AtomicLinkCounters::add(counters_.dropped);
    return false;
  }
  if (!ring_.push(item)) {
    AtomicLinkCounters::add(f_overflowed_);
    AtomicLinkCounters::add(counters_.dropped);
    return false;
  }
  return true;
}

template <class T>
void MockLink<T>::lose_queued() noexcept {
  std::uint64_t lost = have_pending_ ? 1 : 0;
  have_pending_ = false;
  while (ring_.front() != nullptr) {
    ring_.pop();
    ++popped_;
    ++lost;
  }
  if (lost != 0) {
    AtomicLinkCounters::add(f_lost_, lost);
    AtomicLinkCounters::add(counters_.dropped, lost);
  }
}

template <class T>
std::size_t MockLink<T>::receive(std::span<T> out) noexcept {
  if (!link_receives(state_.load(std::memory_order_relaxed))) {
    lose_queued();
    return 0;
  }
  std::size_t n = 0;
  if (have_pending_ && n < out.size()) {
    out[n++] = pending_;
    have_pending_ = false;
  }
  const std::int64_t delay = delay_ns_.load(std::memory_order_relaxed);
  const std::int64_t t_now = delay > 0 ? now() : 0;
  const bool frozen = frozen_.load(std::memory_order_relaxed);
  while (n < out.size()) {
    const T* f = ring_.front();
    if (f == nullptr) break;
    if (delay > 0 && f->t_ns + delay > t_now) {
      if (held_mark_ != popped_) {
        held_mark_ = popped_;
        AtomicLinkCounters::add(f_delayed_);
      }
      break;  // the oldest is not due: everything behind it waits too
    }
    T item = *f;
    ring_.pop();
    ++popped_;
    if (delay > 0) item.t_ns += delay;
    if (take(drop_)) {
      AtomicLinkCounters::add(f_dropped_);
      AtomicLinkCounters::add(counters_.dropped);
      continue;
    }
    if (frozen) {
      AtomicLinkCounters::add(f_frozen_);
      if (!freeze_item(last_, have_last_, item)) continue;
    } else if (take(corrupt_)) {
      corrupt_item(item, corrupt_bit_.load(std::memory_order_relaxed));
      AtomicLinkCounters::add(f_corrupted_);
    }
    out[n++] = item;
    if (!frozen) {
      last_ = item;
      have_last_ = true;
    }
    if (take(duplicate_)) {
      AtomicLinkCounters::add(f_duplicated_);
      if (n < out.size()) {
        out[n++] = item;
      } else {
        pending_ = item;
        have_pending_ = true;
      }
    }
  }
  // Over the caller's budget: what is left stays queued for the next receive.
  if (n == out.size() && n > 0 && (have_pending_ || ring_.front() != nullptr))
    AtomicLinkCounters::add(counters_.budget_stops);
  AtomicLinkCounters::add(counters_.received, n);
  return n;
}

template <class T>
MockFaultCounters MockLink<T>::fault_counters() const noexcept {
  auto r = [](const std::atomic<std::uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  return {r(f_dropped_), r(f_delayed_), r(f_duplicated_), r(f_corrupted_), r(f_frozen_),
          r(glitches_),  r(f_overflowed_), r(f_lost_),    r(f_states_)};
}

template class MockLink<CanFrame>;
template class MockLink<HidReport>;
template class MockLink<GpioEdge>;

// ---- MockCanBus ----

MockCanBus::MockCanBus(std::size_t capacity) : rx_(capacity), tx_(capacity) {}

bool MockCanBus::send(const CanFrame& frame) noexcept {
  if (!link_receives(rx_.state())) return false;
  if (frame.len > ((frame.flags & kCanFd) != 0 ? 64 : 8)) return false;
  return tx_.push(frame);
}

bool MockCanBus::pop_sent(CanFrame& frame) noexcept {
  const CanFrame* f = tx_.front();
  if (f == nullptr) return false;
  frame = *f;
  tx_.pop();
  return true;
}

// ---- MockHidDevice ----

MockHidDevice::MockHidDevice(std::size_t capacity) : rx_(capacity) {}

// ---- MockGpioLines ----

MockGpioLines::MockGpioLines(std::size_t lines, std::size_t capacity) : rx_(capacity), levels_(lines, 0) {}

bool MockGpioLines::level(std::uint16_t line) const noexcept {
  return line < levels_.size() && levels_[line] != 0;
}

bool MockGpioLines::set_level(std::uint16_t line, bool high, std::int64_t t_ns) noexcept {
  if (line >= levels_.size()) return false;
  if ((levels_[line] != 0) == high) return true;  // no change, no edge
  levels_[line] = high ? 1 : 0;
  return rx_.push(GpioEdge{line, static_cast<std::uint8_t>(high ? 1 : 0), t_ns});
}

bool MockGpioLines::glitch(std::uint16_t line, std::int64_t t_ns, std::int64_t width_ns) noexcept {
  if (line >= levels_.size()) return false;
  const bool high = levels_[line] != 0;
  rx_.note_glitch();
  const bool a = rx_.push(GpioEdge{line, static_cast<std::uint8_t>(high ? 0 : 1), t_ns});
  const bool b = rx_.push(GpioEdge{line, static_cast<std::uint8_t>(high ? 1 : 0), t_ns + width_ns});
  return a && b;
}

}  // namespace osteon
