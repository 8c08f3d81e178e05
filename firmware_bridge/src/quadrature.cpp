#include <osteon/firmware_bridge/quadrature.hpp>

#include <algorithm>

namespace osteon {

QuadratureDecoder::QuadratureDecoder(const QuadratureConfig& config, bool a, bool b) noexcept
    : cfg_(config), state_(static_cast<std::uint8_t>((b ? 2 : 0) | (a ? 1 : 0))) {
  cfg_.velocity_edges = std::clamp(cfg_.velocity_edges, 1u, 8u);
}

void QuadratureDecoder::record(std::int64_t t_ns) noexcept {
  ring_head_ = (ring_head_ + 1u) % static_cast<unsigned>(t_ring_.size());
  t_ring_[ring_head_] = t_ns;
  c_ring_[ring_head_] = count_;
  ring_n_ = std::min<unsigned>(ring_n_ + 1, static_cast<unsigned>(t_ring_.size()));
}
void QuadratureDecoder::unrecord() noexcept {
  if (ring_n_ == 0) return;
  ring_head_ = (ring_head_ + static_cast<unsigned>(t_ring_.size()) - 1) % static_cast<unsigned>(t_ring_.size());
  --ring_n_;
}

void QuadratureDecoder::on_edge(const GpioEdge& e) noexcept {
  if (cfg_.line_z >= 0 && e.line == static_cast<std::uint16_t>(cfg_.line_z)) {
    ++counters_.edges;
    if (e.rising != 0) {
      ++counters_.index_pulses;
      index_count_ = count_;
      index_t_ns_ = e.t_ns;
      if (!homed_) {
        homed_ = true;
        home_count_ = count_;
      }
    }
    return;
  }
  std::uint8_t bit = 0;
  if (e.line == cfg_.line_a) {
    bit = 1;
  } else if (e.line == cfg_.line_b) {
    bit = 2;
  } else {
    ++counters_.other_lines;
    return;
  }
  ++counters_.edges;
  const std::uint8_t next = e.rising != 0 ? static_cast<std::uint8_t>(state_ | bit) : static_cast<std::uint8_t>(state_ & ~bit);
  if (next == state_) {
    ++counters_.missed_edges;
    return;
  }
  // Simultaneous with the previous edge of the other line: one two-step change.
  if (have_last_ && e.t_ns == last_t_ns_ && e.line != last_line_ && last_delta_ != kQuadIllegal) {
    const std::int8_t combined = kQuadTable[static_cast<std::size_t>((state_before_last_ << 2) | next)];
    if (combined == kQuadIllegal) {
      if (last_delta_ != 0) {  // undo the first half
        count_ -= cfg_.reverse ? -last_delta_ : last_delta_;
        --counters_.counted;
        unrecord();
      }
      ++counters_.illegal;
      state_ = next;
      last_delta_ = kQuadIllegal;  // a third simultaneous edge is judged on its own
      last_line_ = e.line;
      return;
    }
  }
  const std::int8_t d = kQuadTable[static_cast<std::size_t>((state_ << 2) | next)];  // +-1: one line changed
  state_before_last_ = state_;
  state_ = next;
  last_delta_ = d;
  last_line_ = e.line;
  last_t_ns_ = e.t_ns;
  have_last_ = true;
  count_ += cfg_.reverse ? -d : d;
  ++counters_.counted;
  record(e.t_ns);
}

double QuadratureDecoder::velocity(std::int64_t now_ns) const noexcept {
  if (ring_n_ < 2) return 0.0;
  const auto size = static_cast<unsigned>(t_ring_.size());
  const std::int64_t t_last = t_ring_[ring_head_];
  if (now_ns - t_last > cfg_.velocity_timeout_ns) return 0.0;
  // The run of newest edges in one direction; the interval that crosses a reversal is not a
  // speed. With the whole ring in one direction its oldest edge starts the timing too.
  unsigned run = 0;
  std::int64_t dir = 0;
  for (unsigned k = 0; k + 1 < ring_n_; ++k) {
    const unsigned i = (ring_head_ + size - k) % size;
    const unsigned j = (i + size - 1) % size;
    const std::int64_t d = c_ring_[i] - c_ring_[j];
    if (k == 0) dir = d;
    if (d != dir) break;
    ++run;
  }
  const unsigned intervals = run == ring_n_ - 1 ? run : (run == 0 ? 0 : run - 1);
  const unsigned used = std::min(cfg_.velocity_edges, intervals);
  if (used == 0 || dir == 0) return 0.0;
  const unsigned first = (ring_head_ + size - used) % size;
  const double dc = static_cast<double>(c_ring_[ring_head_] - c_ring_[first]);
  const std::int64_t dt_edges = t_last - t_ring_[first];
  const std::int64_t since = now_ns - t_last;
  // Slower than the edges say once the next edge is overdue (LinuxCNC's rule).
  const double per_edge_ns = static_cast<double>(dt_edges) / static_cast<double>(used);
  if (dt_edges <= 0) return 0.0;
  if (static_cast<double>(since) > per_edge_ns) return static_cast<double>(dir) * 1e9 / static_cast<double>(since);
  return dc * 1e9 / static_cast<double>(dt_edges);
}

std::size_t QuadratureDecoder::readings(std::span<Reading> out, std::int64_t now_ns) noexcept {
  const std::uint64_t faults = counters_.illegal + counters_.missed_edges;
  const std::uint8_t flags = faults != faults_reported_ ? kReadingFault : std::uint8_t{0};
  faults_reported_ = faults;
  std::size_t n = 0;
  if (n < out.size()) out[n++] = Reading{cfg_.channel, flags, static_cast<double>(position()), now_ns};
  if (cfg_.velocity_channel >= 0 && n < out.size())
    out[n++] = Reading{static_cast<std::uint16_t>(cfg_.velocity_channel), flags, velocity(now_ns), now_ns};
  return n;
}

}  // namespace osteon
