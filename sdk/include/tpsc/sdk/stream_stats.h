// Count, total, mean, max and median of a stream of values (a stage's time per frame, a sink's
// frame interval) in bounded memory, for runs of any length (docs/reliability.md, "Soak"). Header
// only and not part of any interface, so it does not touch the plugin ABI.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace tpsc::sdk {

class StreamStats {
 public:
  // Up to `capacity` values (a power of two) the median is exact. Beyond, the sample keeps every
  // 2^k-th value (k grows by one each time the sample fills; at most `capacity` values), a
  // systematic sample of the whole run whose median follows the run's. Deterministic.
  explicit StreamStats(std::size_t capacity = std::size_t{1} << 13) : capacity_(capacity) {}

  void add(double v) {
    const std::uint64_t index = count_++;
    total_ += v;
    max_ = index == 0 ? v : std::max(max_, v);
    if (index % stride_ != 0) return;
    sample_.push_back(v);
    if (sample_.size() < capacity_) return;
    for (std::size_t i = 0; 2 * i < sample_.size(); ++i) sample_[i] = sample_[2 * i];
    sample_.resize((sample_.size() + 1) / 2);
    stride_ *= 2;
  }

  std::uint64_t count() const { return count_; }
  double total() const { return total_; }
  double mean() const { return count_ ? total_ / static_cast<double>(count_) : 0.0; }
  double max() const { return max_; }
  // The median of the sample: of every value while count() <= capacity (the mean of the two
  // middle ones for an even count), 0 for none.
  double median() const {
    if (sample_.empty()) return 0.0;
    std::vector<double> v = sample_;
    const std::size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + m, v.end());
    const double hi = v[m];
    if (v.size() % 2) return hi;
    return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + m));
  }
  std::size_t sample_size() const { return sample_.size(); }

 private:
  std::size_t capacity_;
  std::uint64_t count_ = 0, stride_ = 1;
  double total_ = 0.0, max_ = 0.0;
  std::vector<double> sample_;
};

}  // namespace tpsc::sdk
