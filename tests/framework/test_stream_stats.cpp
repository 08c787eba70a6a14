// sdk::StreamStats: the stage and frame times of a run of any length in bounded memory, exact
// while the run is short.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "tpsc/sdk/stream_stats.h"

using tpsc::sdk::StreamStats;

TEST(StreamStats, MedianOfEvenAndOddCountsAndOfNone) {
  StreamStats none, odd, even;
  EXPECT_DOUBLE_EQ(none.median(), 0.0);
  EXPECT_DOUBLE_EQ(none.mean(), 0.0);
  for (double v : {3.0, 1.0, 2.0}) odd.add(v);
  for (double v : {4.0, 1.0, 3.0, 2.0}) even.add(v);
  EXPECT_DOUBLE_EQ(odd.median(), 2.0);
  EXPECT_DOUBLE_EQ(even.median(), 2.5);
  EXPECT_DOUBLE_EQ(even.mean(), 2.5);
  EXPECT_DOUBLE_EQ(even.max(), 4.0);
  EXPECT_EQ(even.count(), 4u);
}

TEST(StreamStats, CountTotalAndMaxStayExactBeyondTheSample) {
  StreamStats s(1024);
  double total = 0;
  for (int i = 0; i < 100000; ++i) {
    const double v = (i * 37 % 1000) * 0.01;
    s.add(v);
    total += v;
  }
  EXPECT_EQ(s.count(), 100000u);
  EXPECT_DOUBLE_EQ(s.total(), total);
  EXPECT_DOUBLE_EQ(s.mean(), total / 100000);
  EXPECT_DOUBLE_EQ(s.max(), 9.99);
}

TEST(StreamStats, SampleStaysWithinItsCapacityOverAMillionValues) {
  StreamStats s(1024);
  for (int i = 0; i < 1000000; ++i) {
    s.add(i);
    ASSERT_LE(s.sample_size(), 1024u) << "after " << i + 1 << " values";
  }
  EXPECT_GE(s.sample_size(), 512u);  // halved at most down to half its capacity
}

// Beyond the capacity the median is the median of every 2^k-th value. For a run that drifts (times
// rising linearly) it is the exact median to a tenth of a percent; for noisy times (uniform over
// 1 ms) it is a sample median of n values, whose standard error is 1/(2 sqrt(n)) ms: within three
// of them.
TEST(StreamStats, MedianBeyondTheCapacityFollowsTheWholeRun) {
  StreamStats drift(1024), noise(1u << 14);
  std::vector<double> all_drift, all_noise;
  std::uint64_t x = 12345;
  for (int i = 0; i < 300000; ++i) {
    drift.add(1.0 + 1e-5 * i);
    all_drift.push_back(1.0 + 1e-5 * i);
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;  // LCG: a noisy time around 2 ms
    const double v = 2.0 + static_cast<double>(x >> 11) / 9007199254740992.0;
    noise.add(v);
    all_noise.push_back(v);
  }
  StreamStats exact_drift(1u << 20), exact_noise(1u << 20);
  for (double v : all_drift) exact_drift.add(v);
  for (double v : all_noise) exact_noise.add(v);
  EXPECT_NEAR(drift.median(), exact_drift.median(), 1e-3 * exact_drift.median());
  const double n = static_cast<double>(noise.sample_size());
  EXPECT_NEAR(noise.median(), exact_noise.median(), 3.0 / (2.0 * std::sqrt(n)));
  EXPECT_LT(drift.sample_size(), 1024u);
}
