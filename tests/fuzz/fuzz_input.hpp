#pragma once
// A cursor over the fuzz input: take bytes, integers and the rest without reading past the end
// (what is missing reads as zero). Shared by the decoder targets.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

namespace osteon::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) noexcept : p_(data), n_(size) {}
  [[nodiscard]] bool empty() const noexcept { return i_ >= n_; }
  [[nodiscard]] std::size_t left() const noexcept { return n_ - i_; }
  std::uint8_t u8() noexcept { return i_ < n_ ? p_[i_++] : 0; }
  template <class T>
  T take() noexcept {
    T v{};
    const std::size_t k = std::min(sizeof(T), left());
    if (k != 0) std::memcpy(&v, p_ + i_, k);
    i_ += k;
    return v;
  }
  // Up to max bytes into dst; returns how many were copied.
  std::size_t bytes(std::uint8_t* dst, std::size_t max) noexcept {
    const std::size_t k = std::min(max, left());
    if (k != 0) std::memcpy(dst, p_ + i_, k);
    i_ += k;
    return k;
  }
  // Splits off a text of up to max bytes ending at the first "\n%%\n" (or the end).
  std::string_view text_until_separator() noexcept {
    const std::string_view all(reinterpret_cast<const char*>(p_ + i_), left());
    const auto sep = all.find("\n%%\n");
    const std::string_view t = sep == std::string_view::npos ? all : all.substr(0, sep);
    i_ += t.size() + (sep == std::string_view::npos ? 0 : 4);
    return t;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t i_ = 0;
};

}  // namespace osteon::fuzz
