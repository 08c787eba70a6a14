// Synthetic data for the CUDA tests and their CPU references: a box-shaped object model with
// normals and per-face colours, a scene with the object at a pose (plus a table and clutter) seen
// from three viewpoints, and particles around the pose. Deterministic (fixed seeds).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "tpsc/cuda/gpu.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/types.h"

#define TPSC_REQUIRE_GPU()                                                                \
  do {                                                                                    \
    std::string why_;                                                                     \
    if (!tpsc::cuda::device_available(&why_)) GTEST_SKIP() << "no CUDA device: " << why_; \
  } while (0)

namespace tpsc::test {

inline void add_point(sdk::PointCloud& c, const float p[3], const float n[3],
                      const std::uint8_t rgb[3]) {
  c.xyz.insert(c.xyz.end(), p, p + 3);
  c.normal.insert(c.normal.end(), n, n + 3);
  c.rgb.insert(c.rgb.end(), rgb, rgb + 3);
}

// Box of half extents (hx, hy, hz), about `per_face_side`^2 points per face.
inline sdk::PointCloud box_surface(float hx, float hy, float hz, int side, std::uint32_t seed,
                                   float jitter = 0.0f) {
  sdk::PointCloud c;
  c.frame_id = "object";
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> nz(0.0f, 1.0f);
  const std::uint8_t colors[6][3] = {{200, 40, 40},  {40, 200, 40},  {40, 40, 200},
                                     {200, 200, 40}, {200, 40, 200}, {40, 200, 200}};
  const float h[3] = {hx, hy, hz};
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2;
    const float sign = (f % 2) ? -1.0f : 1.0f;
    for (int i = 0; i < side * side; ++i) {
      float p[3], n[3] = {0, 0, 0};
      for (int k = 0; k < 3; ++k) p[k] = u(g) * h[k];
      p[axis] = sign * h[axis];
      n[axis] = sign;
      if (jitter > 0)
        for (int k = 0; k < 3; ++k) p[k] += jitter * nz(g);
      add_point(c, p, n, colors[f]);
    }
  }
  return c;
}

inline sdk::ObjectModel box_model(int side = 13) {
  sdk::ObjectModel m;
  m.name = "box";
  m.surface = box_surface(0.035f, 0.035f, 0.1f, side, 7);  // 6 * 169 = 1014 points
  m.half_extent = {0.035, 0.035, 0.1};
  return m;
}

inline void transform(const sdk::Pose& pose, const float in[3], float out[3], bool vector) {
  double q[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]}, R[9];
  sdk::geom::quat_to_matrix(q, R);
  for (int r = 0; r < 3; ++r) {
    double v = R[3 * r] * in[0] + R[3 * r + 1] * in[1] + R[3 * r + 2] * in[2];
    if (!vector) v += pose.t[r];
    out[r] = static_cast<float>(v);
  }
}

inline sdk::Pose pose_rpy(double x, double y, double z, double roll, double pitch, double yaw) {
  const double w[3] = {roll, pitch, yaw};
  // Rotation vector, good enough for test poses.
  sdk::Pose p;
  p.t = {x, y, z};
  double q[4];
  sdk::geom::quat_from_rotvec(w, q);
  p.q = {q[0], q[1], q[2], q[3]};
  return p;
}

// The object (densely sampled, 1 mm noise) at `pose`, a table at z = 0 and `clutter` random points
// in a 2 x 2 x 1 m room; three viewpoints. ~ (6 * dense^2 + table + clutter) points.
inline sdk::PointCloud make_scene(const sdk::Pose& pose, int dense, int table_side, int clutter,
                                  std::uint32_t seed, bool normals = true, bool colors = true) {
  sdk::PointCloud c;
  const sdk::PointCloud obj = box_surface(0.035f, 0.035f, 0.1f, dense, seed, 0.001f);
  for (std::size_t i = 0; i < obj.size(); ++i) {
    float p[3], n[3];
    transform(pose, &obj.xyz[3 * i], p, false);
    transform(pose, &obj.normal[3 * i], n, true);
    add_point(c, p, n, &obj.rgb[3 * i]);
  }
  std::mt19937 g(seed + 1);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const std::uint8_t grey[3] = {120, 120, 120}, wood[3] = {150, 100, 50};
  for (int i = 0; i < table_side * table_side; ++i) {
    const float p[3] = {static_cast<float>(pose.t[0]) + 0.5f * u(g),
                        static_cast<float>(pose.t[1]) + 0.5f * u(g), 0.0005f * u(g)};
    const float n[3] = {0, 0, 1};
    add_point(c, p, n, wood);
  }
  for (int i = 0; i < clutter; ++i) {
    const float p[3] = {u(g), u(g), 0.5f + 0.5f * u(g)};
    float n[3] = {u(g), u(g), u(g)};
    const float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) + 1e-6f;
    for (float& v : n) v /= l;
    add_point(c, p, n, grey);
  }
  c.viewpoints = {{1.0f, 0.0f, 0.8f}, {-0.5f, 0.9f, 0.8f}, {-0.5f, -0.9f, 0.8f}};
  c.sensor.assign(c.size(), 0);
  if (!normals) c.normal.clear();
  if (!colors) c.rgb.clear();
  return c;
}

inline sdk::ParticleSet particles_around(const sdk::Pose& pose, std::size_t n, double st, double sr,
                                         std::uint32_t seed) {
  sdk::ParticleSet ps;
  ps.resize(n);
  std::mt19937 g(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  const double q0[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]};
  for (std::size_t i = 0; i < n; ++i) {
    const double w[3] = {sr * N(g), sr * N(g), sr * N(g)};
    double dq[4], q[4];
    sdk::geom::quat_from_rotvec(w, dq);
    sdk::geom::quat_mul(dq, q0, q);
    for (int k = 0; k < 3; ++k) ps.t[3 * i + k] = static_cast<float>(pose.t[k] + st * N(g));
    for (int k = 0; k < 4; ++k) ps.q[4 * i + k] = static_cast<float>(q[k]);
  }
  return ps;
}

}  // namespace tpsc::test
