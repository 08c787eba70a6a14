// What the two PointCloud2 fuzz targets hold every decoded cloud to.
#pragma once

#include <cmath>
#include <cstdint>

#include "fuzz_util.h"
#include "tpsc/dds/dds.h"

namespace tpsc::fuzz {

// A cloud read_cloud() accepted from `m`: xyz (and rgb, when present) three values per point, at
// most width x height points, every coordinate finite.
inline void require_consistent_cloud(const tpsc::dds::CloudMessage& m,
                                     const tpsc::sdk::PointCloud& out) {
  const std::size_t n = out.size();
  TPSC_FUZZ_REQUIRE(out.xyz.size() == 3 * n);
  TPSC_FUZZ_REQUIRE(n <= std::uint64_t{m.width} * m.height);
  TPSC_FUZZ_REQUIRE(out.rgb.empty() || out.rgb.size() == 3 * n);
  for (float v : out.xyz) TPSC_FUZZ_REQUIRE(std::isfinite(v));
}

}  // namespace tpsc::fuzz
