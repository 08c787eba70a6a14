// sdk::color::hs_bin, the hue/saturation binning that the CPU likelihoods and the CUDA kernels
// share: the documented formula, the former CPU implementation's bins for every 8-bit RGB, and an
// exact integer reference of the rule.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <utility>
#include <vector>

#include "tpsc/sdk/color.h"

namespace {

using tpsc::sdk::color::hs_bin;

// The (hue_bins, sat_bins) pairs checked: the default, the largest, a single bin, and odd counts
// whose edges fall on exact hues and saturations (6 hue bins: 60 degree edges).
const std::vector<std::pair<int, int>> kBinCounts = {{8, 8},  {64, 64}, {1, 1},  {6, 5},
                                                     {12, 4}, {7, 3},   {30, 17}};

// plugins/likelihood/include/tpsc/likelihood/color.h as it was before host and device shared one
// implementation, verbatim (std::max / std::min): the bins every model and scene had.
int former_cpu_bin(std::uint8_t r8, std::uint8_t g8, std::uint8_t b8, int hue_bins, int sat_bins) {
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double mx = std::max(r, std::max(g, b));
  const double mn = std::min(r, std::min(g, b));
  const double delta = mx - mn;
  const double s = mx > 0.0 ? delta / mx : 0.0;
  double h;
  if (delta <= 0.0) {
    h = 0.0;
  } else if (r >= g && r >= b) {
    h = 60.0 * ((g - b) / delta);
    if (h < 0.0) h += 360.0;
  } else if (g >= b) {
    h = 60.0 * ((b - r) / delta + 2.0);
  } else {
    h = 60.0 * ((r - g) / delta + 4.0);
  }
  if (h >= 360.0) h -= 360.0;
  const int hb = std::min(static_cast<int>(h / 360.0 * hue_bins), hue_bins - 1);
  const int sb = std::min(static_cast<int>(s * sat_bins), sat_bins - 1);
  return std::max(0, hb) * sat_bins + std::max(0, sb);
}

// The rule in integers: H / 360 = num / (6 delta) and S = delta / max exactly, so a bin is a
// floor of a fraction. `edge` tells whether a value lies exactly on a bin's lower edge (the
// fraction is an integer), where double rounding may land just below it.
struct ExactBin {
  int hue = 0, sat = 0;
  bool hue_edge = false, sat_edge = false;
};

ExactBin exact_bin(int r, int g, int b, int hue_bins, int sat_bins) {
  const int mx = std::max(r, std::max(g, b)), mn = std::min(r, std::min(g, b));
  const int delta = mx - mn;
  ExactBin e;
  if (mx > 0) {
    e.sat = std::min(delta * sat_bins / mx, sat_bins - 1);
    e.sat_edge = delta > 0 && delta * sat_bins % mx == 0;
  }
  if (delta > 0) {
    int num = 0;  // H / 60 = num / delta, in [0, 6)
    if (r == mx)
      num = g - b < 0 ? g - b + 6 * delta : g - b;
    else if (g == mx)
      num = b - r + 2 * delta;
    else
      num = r - g + 4 * delta;
    e.hue = std::min(num * hue_bins / (6 * delta), hue_bins - 1);
    e.hue_edge = num > 0 && num * hue_bins % (6 * delta) == 0;
  }
  return e;
}

TEST(HueSaturationBins, FollowTheDocumentedFormula) {
  EXPECT_EQ(hs_bin(255, 0, 0, 8, 8), 0 * 8 + 7);    // red: h 0, s 1
  EXPECT_EQ(hs_bin(0, 255, 0, 8, 8), 2 * 8 + 7);    // green: h 120 -> bin 2
  EXPECT_EQ(hs_bin(0, 0, 255, 8, 8), 5 * 8 + 7);    // blue: h 240 -> bin 5
  EXPECT_EQ(hs_bin(255, 255, 255, 8, 8), 0);        // white: h 0, s 0
  EXPECT_EQ(hs_bin(0, 0, 0, 8, 8), 0);              // black
  EXPECT_EQ(hs_bin(255, 0, 1, 8, 8), 7 * 8 + 7);    // h just below 360
  EXPECT_EQ(hs_bin(128, 64, 64, 8, 8), 0 * 8 + 4);  // s = 0.5 -> lower edge inclusive
}

TEST(HueSaturationBins, AreTheFormerCpuBinsForEveryRgb) {
  for (const auto& [hb, sb] : kBinCounts) {
    int differ = 0;
    for (int rgb = 0; rgb < (1 << 24); ++rgb) {
      const auto r = static_cast<std::uint8_t>(rgb >> 16), g = static_cast<std::uint8_t>(rgb >> 8),
                 b = static_cast<std::uint8_t>(rgb);
      if (hs_bin(r, g, b, hb, sb) != former_cpu_bin(r, g, b, hb, sb) && ++differ <= 3)
        ADD_FAILURE() << "rgb " << int(r) << " " << int(g) << " " << int(b) << ", bins " << hb
                      << "x" << sb << ": " << hs_bin(r, g, b, hb, sb) << " vs "
                      << former_cpu_bin(r, g, b, hb, sb);
    }
    EXPECT_EQ(differ, 0) << hb << "x" << sb;
  }
}

TEST(HueSaturationBins, MatchTheExactRuleOffTheBinEdgesAndAtMostOneBinLowOnThem) {
  for (const auto& [hb, sb] : kBinCounts) {
    int on_edge_low = 0;
    for (int rgb = 0; rgb < (1 << 24); rgb += 7) {  // every 7th colour: all r, g, b residues
      const int r = rgb >> 16, g = (rgb >> 8) & 255, b = rgb & 255;
      const ExactBin e = exact_bin(r, g, b, hb, sb);
      const int bin = hs_bin(static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g),
                             static_cast<std::uint8_t>(b), hb, sb);
      const int hue = bin / sb, sat = bin % sb;
      const bool hue_ok = hue == e.hue || (e.hue_edge && hue == e.hue - 1);
      const bool sat_ok = sat == e.sat || (e.sat_edge && sat == e.sat - 1);
      ASSERT_TRUE(hue_ok && sat_ok)
          << "rgb " << r << " " << g << " " << b << ", bins " << hb << "x" << sb << ": hue " << hue
          << " sat " << sat << ", exact " << e.hue << " " << e.sat;
      on_edge_low += (hue != e.hue) + (sat != e.sat);
    }
    std::printf("%dx%d bins: %d values one bin below an exact lower edge (double rounding)\n", hb,
                sb, on_edge_low);
  }
}

}  // namespace
