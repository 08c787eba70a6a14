// Hue/saturation binning of 8-bit RGB (docs/likelihood.md, "HSV and bins"): the one
// implementation for the CPU likelihoods (plugins/likelihood) and the CUDA kernels (cuda/), so that
// model and scene points get the same bin on the host and on the device. Computed in double; the
// CUDA library is compiled without multiply-add contraction, so the device rounds as the host.
#pragma once

#include <cstdint>

#include "tpsc/sdk/host_device.h"

namespace tpsc::sdk::color {

// HSV from 8-bit RGB: V = max, S = (max - min) / max (0 when max = 0), H in [0, 360): 0 when
// max = min; max = r (tested first): 60 ((g - b) / delta), +360 if < 0; else max = g:
// 60 ((b - r) / delta + 2); else: 60 ((r - g) / delta + 4).
TPSC_HD void rgb_to_hs(std::uint8_t r8, std::uint8_t g8, std::uint8_t b8, double& h, double& s) {
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double gb_max = g < b ? b : g;
  const double gb_min = b < g ? b : g;
  const double mx = r < gb_max ? gb_max : r;
  const double mn = gb_min < r ? gb_min : r;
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
TPSC_HD int hs_bin(std::uint8_t r, std::uint8_t g, std::uint8_t b, int hue_bins, int sat_bins) {
  double h = 0.0, s = 0.0;
  rgb_to_hs(r, g, b, h, s);
  int hb = static_cast<int>(h / 360.0 * hue_bins);
  int sb = static_cast<int>(s * sat_bins);
  hb = hb < hue_bins - 1 ? hb : hue_bins - 1;
  sb = sb < sat_bins - 1 ? sb : sat_bins - 1;
  return (hb > 0 ? hb : 0) * sat_bins + (sb > 0 ? sb : 0);
}

}  // namespace tpsc::sdk::color
