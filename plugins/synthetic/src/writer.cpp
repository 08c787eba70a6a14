// Writing a synthetic sequence to disk (PCL io for the clouds).
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "tpsc/synthetic/synthetic.h"

namespace tpsc::synthetic {

void write_frame_pcd(const std::string& dir, const sdk::RgbdFrame& frame) {
  for (std::size_t c = 0; c < frame.views.size(); ++c) {
    const sdk::PointCloud& v = frame.views[c];
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    cloud.resize(v.size());
    cloud.width = static_cast<std::uint32_t>(v.size());
    cloud.height = 1;
    cloud.is_dense = true;
    const bool colors = v.has_colors();
    for (std::size_t i = 0; i < v.size(); ++i) {
      auto& p = cloud[i];
      p.x = v.xyz[3 * i];
      p.y = v.xyz[3 * i + 1];
      p.z = v.xyz[3 * i + 2];
      p.r = colors ? v.rgb[3 * i] : 255;
      p.g = colors ? v.rgb[3 * i + 1] : 255;
      p.b = colors ? v.rgb[3 * i + 2] : 255;
      p.a = 255;
    }
    char name[64];
    std::snprintf(name, sizeof name, "/cloud_%04d_cam%zu.pcd", frame.index, c);
    const std::string path = dir + name;
    if (cloud.empty()) {
      // PCL refuses to write empty clouds; write a valid empty PCD by hand.
      std::ofstream out(path);
      out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\n"
             "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 0\nHEIGHT 1\n"
             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n";
      if (!out) throw std::runtime_error(path + ": cannot write");
      continue;
    }
    if (pcl::io::savePCDFileBinary(path, cloud) < 0)
      throw std::runtime_error(path + ": cannot write");
  }
}

void write_cameras_yaml(const std::string& path, const std::vector<sdk::Camera>& cameras) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out << "# Cameras of the synthetic scene. world_from_camera maps camera-frame points (x right,\n"
         "# y down, z forward) into the world frame (z up); q is x y z w.\ncameras:\n";
  char buf[512];
  for (const auto& c : cameras) {
    const auto& K = c.intrinsics;
    const auto& p = c.world_from_camera;
    std::snprintf(buf, sizeof buf,
                  "  - name: %s\n    width: %d\n    height: %d\n    fx: %.6f\n    fy: %.6f\n"
                  "    cx: %.6f\n    cy: %.6f\n    world_from_camera:\n"
                  "      t: [%.9f, %.9f, %.9f]\n      q: [%.9f, %.9f, %.9f, %.9f]\n",
                  c.name.c_str(), K.width, K.height, K.fx, K.fy, K.cx, K.cy, p.t[0], p.t[1], p.t[2],
                  p.q[0], p.q[1], p.q[2], p.q[3]);
    out << buf;
  }
}

std::string tum_line(double stamp, const sdk::Pose& p) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f", stamp, p.t[0], p.t[1],
                p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
  return buf;
}

}  // namespace tpsc::synthetic
