// Opt-in conversion between sdk::PointCloud and PCL's precompiled point type, for plugins that
// use PCL's algorithms. Not included by sdk.h: most plugins never pay for PCL's headers.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "tpsc/sdk/types.h"

namespace tpsc::sdk {

using PclPoint = pcl::PointXYZRGBNormal;
using PclCloud = pcl::PointCloud<PclPoint>;

// Missing normals become NaN, missing colours white. The sensor index goes into the point's
// curvature field (an integer-valued float) so that it survives PCL filters.
inline void to_pcl(const PointCloud& in, PclCloud& out) {
  const std::size_t n = in.size();
  out.clear();
  out.resize(n);
  out.width = static_cast<std::uint32_t>(n);
  out.height = 1;
  out.is_dense = true;
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    PclPoint& p = out[i];
    p.x = in.xyz[3 * i];
    p.y = in.xyz[3 * i + 1];
    p.z = in.xyz[3 * i + 2];
    if (normals) {
      p.normal_x = in.normal[3 * i];
      p.normal_y = in.normal[3 * i + 1];
      p.normal_z = in.normal[3 * i + 2];
    } else {
      p.normal_x = p.normal_y = p.normal_z = std::numeric_limits<float>::quiet_NaN();
    }
    if (colors) {
      p.r = in.rgb[3 * i];
      p.g = in.rgb[3 * i + 1];
      p.b = in.rgb[3 * i + 2];
    } else {
      p.r = p.g = p.b = 255;
    }
    p.a = 255;
    p.curvature = sensors ? static_cast<float>(in.sensor[i]) : 0.0f;
  }
}

// `like` supplies frame id, stamp and viewpoints; which optional channels are written is decided
// by `normals`, `colors` and `sensors`.
inline void from_pcl(const PclCloud& in, PointCloud& out, bool normals, bool colors,
                     bool sensors) {
  const std::size_t n = in.size();
  out.xyz.resize(3 * n);
  out.normal.resize(normals ? 3 * n : 0);
  out.rgb.resize(colors ? 3 * n : 0);
  out.sensor.resize(sensors ? n : 0);
  for (std::size_t i = 0; i < n; ++i) {
    const PclPoint& p = in[i];
    out.xyz[3 * i] = p.x;
    out.xyz[3 * i + 1] = p.y;
    out.xyz[3 * i + 2] = p.z;
    if (normals) {
      out.normal[3 * i] = p.normal_x;
      out.normal[3 * i + 1] = p.normal_y;
      out.normal[3 * i + 2] = p.normal_z;
    }
    if (colors) {
      out.rgb[3 * i] = p.r;
      out.rgb[3 * i + 1] = p.g;
      out.rgb[3 * i + 2] = p.b;
    }
    if (sensors) out.sensor[i] = static_cast<std::uint8_t>(std::lround(p.curvature));
  }
}

}  // namespace tpsc::sdk
