// A lock-free latency histogram: log-spaced buckets (25% wide, 1 us to
// ~70 s), safe to record into from any thread, for the figures the server
// logs about itself (docs/benchmarks.md: submit latency inside the server).
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>

namespace capture::server {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 80;
  static constexpr double kFirstUs = 1.0;  ///< [us] upper edge of bucket 0
  static constexpr double kGrowth = 1.25;  ///< ratio of consecutive bucket edges

  void record(double seconds) {
    if (!(seconds >= 0.0)) seconds = 0.0;  // NaN or negative: a clock fault, counted at zero
    const double us = seconds * 1e6;
    int b = us <= kFirstUs ? 0 : static_cast<int>(std::ceil(std::log(us / kFirstUs) / std::log(kGrowth)));
    if (b >= kBuckets) b = kBuckets - 1;
    counts_[static_cast<std::size_t>(b)].fetch_add(1, std::memory_order_relaxed);
    double m = max_s_.load(std::memory_order_relaxed);
    while (seconds > m && !max_s_.compare_exchange_weak(m, seconds, std::memory_order_relaxed)) {
    }
  }
  std::uint64_t count() const {
    std::uint64_t n = 0;
    for (const auto& c : counts_) n += c.load(std::memory_order_relaxed);
    return n;
  }
  /// [s] the upper edge of the bucket holding quantile q (0 < q <= 1): an
  /// over-estimate by at most one bucket (25%). 0 when empty.
  double quantile(double q) const {
    const std::uint64_t n = count();
    if (n == 0) return 0.0;
    const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
    std::uint64_t seen = 0;
    for (int b = 0; b < kBuckets; ++b) {
      seen += counts_[static_cast<std::size_t>(b)].load(std::memory_order_relaxed);
      if (seen >= rank && seen > 0) return std::fmin(upper_edge(b), max());
    }
    return max();
  }
  double max() const { return max_s_.load(std::memory_order_relaxed); }
  /// [s] upper edge of bucket b.
  static double upper_edge(int b) { return kFirstUs * std::pow(kGrowth, b) * 1e-6; }

 private:
  std::array<std::atomic<std::uint64_t>, kBuckets> counts_{};
  std::atomic<double> max_s_{0.0};
};

}  // namespace capture::server
