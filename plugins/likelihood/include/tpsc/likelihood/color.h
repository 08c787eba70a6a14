// Hue/saturation binning shared by the model and the scene (docs/likelihood.md, "Colour").
// The formula is spelled out so that the CUDA implementation can reproduce it bit for bit.
#pragma once

#include <algorithm>
#include <cstdint>

namespace tpsc::lik {

// HSV from 8-bit RGB, computed in double: V = max, S = (max - min) / max (0 when max = 0),
// H in [0, 360): 0 when max = min; max = r (tested first): 60 ((g - b) / delta), +360 if < 0;
// else max = g: 60 ((b - r) / delta + 2); else: 60 ((r - g) / delta + 4).
inline void rgb_to_hs(std::uint8_t r8, std::uint8_t g8, std::uint8_t b8, double& h, double& s) {
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double mx = std::max(r, std::max(g, b));
  const double mn = std::min(r, std::min(g, b));
  const double delta = mx - mn;
  s = mx > 0.0 ? delta / mx : 0.0;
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
}

// Bin index hue_bin * sat_bins + sat_bin, with hue_bin = min(H/360 * hue_bins, hue_bins - 1)
// and sat_bin = min(S * sat_bins, sat_bins - 1), both truncated towards zero (equal-width bins,
// lower edge inclusive).
inline int hs_bin(std::uint8_t r, std::uint8_t g, std::uint8_t b, int hue_bins, int sat_bins) {
  double h = 0, s = 0;
  rgb_to_hs(r, g, b, h, s);
  const int hb = std::min(static_cast<int>(h / 360.0 * hue_bins), hue_bins - 1);
  const int sb = std::min(static_cast<int>(s * sat_bins), sat_bins - 1);
  return std::max(0, hb) * sat_bins + std::max(0, sb);
}

}  // namespace tpsc::lik
