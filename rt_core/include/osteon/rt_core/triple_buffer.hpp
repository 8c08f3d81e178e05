#pragma once
// A lock-free triple buffer: one writer publishes the latest value, one reader takes the latest
// published value. Neither ever blocks or waits for the other (wait-free: one atomic exchange
// each), the reader never sees a torn value, and a slow reader only misses intermediate values.
// Storage is three T allocated once, in the constructor.
#include <atomic>
#include <cstdint>
#include <memory>

namespace osteon {

template <class T>
class TripleBuffer {
 public:
  TripleBuffer() : slots_(std::make_unique<T[]>(3)) {}
  // Writer: fill back(), then publish(). back() is the writer's until publish().
  [[nodiscard]] T& back() noexcept { return slots_[back_]; }
  void publish() noexcept {
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
    published_.fetch_add(1, std::memory_order_release);
  }
  // Reader: takes the newest published value if there is one it has not taken yet; returns
  // whether front() changed. front() is the reader's until the next take().
  bool take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    return true;
  }
  [[nodiscard]] const T& front() const noexcept { return slots_[front_]; }
  // How many values were published (any thread).
  [[nodiscard]] std::uint64_t published() const noexcept { return published_.load(std::memory_order_acquire); }

 private:
  static constexpr std::uint8_t kFresh = 4, kIndex = 3;
  std::unique_ptr<T[]> slots_;
  std::uint8_t back_ = 0;   // writer only
  std::uint8_t front_ = 1;  // reader only
  std::atomic<std::uint8_t> middle_{2};
  std::atomic<std::uint64_t> published_{0};
};

}  // namespace osteon
