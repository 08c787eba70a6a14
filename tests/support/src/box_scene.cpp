#include "tpsc/testing/box_scene.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace tpsc::test_scene {

std::array<std::uint8_t, 3> face_color(int face) {
  static const std::array<std::uint8_t, 3> c[6] = {{{220, 40, 40}},  {{40, 200, 60}},
                                                   {{40, 80, 220}},  {{230, 210, 40}},
                                                   {{200, 60, 200}}, {{40, 200, 200}}};
  return c[face < 0 || face > 5 ? 0 : face];
}
std::array<std::uint8_t, 3> table_color() { return {{150, 120, 90}}; }

namespace {
Eigen::Quaterniond to_eigen(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
}
}  // namespace

sdk::RgbdFrame render(const BoxScene& sc, int index) {
  sdk::RgbdFrame f;
  f.index = index;
  f.stamp = index / 30.0;
  const Eigen::Vector3d half(sc.box_size[0] / 2, sc.box_size[1] / 2, sc.box_size[2] / 2);
  const Eigen::Quaterniond qb = to_eigen(sc.world_from_box.q);
  const Eigen::Vector3d tb(sc.world_from_box.t[0], sc.world_from_box.t[1], sc.world_from_box.t[2]);
  const Eigen::Matrix3d Rb = qb.toRotationMatrix();
  std::mt19937_64 rng(sc.seed * 7919 + static_cast<std::uint64_t>(index));
  std::normal_distribution<double> gauss(0.0, 1.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int c = 0; c < sc.cameras; ++c) {
    const double a = 2.0 * M_PI * c / std::max(1, sc.cameras) + 0.3;
    const Eigen::Vector3d eye(sc.camera_distance * std::cos(a), sc.camera_distance * std::sin(a),
                              sc.camera_height);
    const Eigen::Vector3d fwd = (Eigen::Vector3d(0, 0, 0.05) - eye).normalized();
    const Eigen::Vector3d right = fwd.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d down = fwd.cross(right);
    Eigen::Matrix3d Rc;
    Rc.col(0) = right;
    Rc.col(1) = down;
    Rc.col(2) = fwd;
    const Eigen::Quaterniond qc(Rc);
    sdk::Camera cam;
    cam.name = "cam" + std::to_string(c);
    cam.intrinsics.width = sc.width;
    cam.intrinsics.height = sc.height;
    cam.intrinsics.cx = sc.width / 2.0;
    cam.intrinsics.cy = sc.height / 2.0;
    cam.world_from_camera.t = {eye.x(), eye.y(), eye.z()};
    cam.world_from_camera.q = {qc.x(), qc.y(), qc.z(), qc.w()};
    sdk::PointCloud v;
    v.frame_id = cam.name;
    v.stamp = f.stamp;
    v.viewpoints = {{0.f, 0.f, 0.f}};
    const std::size_t np = static_cast<std::size_t>(sc.width) * sc.height;
    v.xyz.assign(3 * np, nan);
    v.rgb.assign(3 * np, 0);
    const auto& K = cam.intrinsics;
    // Ray in the box frame: o_b + t d_b.
    const Eigen::Vector3d ob = Rb.transpose() * (eye - tb);
    for (int y = 0; y < sc.height; ++y)
      for (int x = 0; x < sc.width; ++x) {
        const Eigen::Vector3d dc((x + 0.5 - K.cx) / K.fx, (y + 0.5 - K.cy) / K.fy, 1.0);
        const Eigen::Vector3d dw = Rc * dc;
        double best = std::numeric_limits<double>::infinity();
        std::array<std::uint8_t, 3> col{};
        // Table top.
        if (dw.z() < 0) {
          const double t = -eye.z() / dw.z();
          const Eigen::Vector3d p = eye + t * dw;
          if (std::fabs(p.x()) < 0.8 && std::fabs(p.y()) < 0.6) {
            best = t;
            col = table_color();
            // a faint checker texture so that colour is not constant
            if ((static_cast<int>(std::floor(p.x() * 10)) +
                 static_cast<int>(std::floor(p.y() * 10))) &
                1)
              for (auto& ch : col) ch = static_cast<std::uint8_t>(ch - 20);
          }
        }
        // Box (slab test in the box frame).
        const Eigen::Vector3d db = Rb.transpose() * dw;
        double t0 = -std::numeric_limits<double>::infinity(), t1 = -t0;
        int face = -1;
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::fabs(db[k]) < 1e-12) {
            if (std::fabs(ob[k]) > half[k]) hit = false;
            continue;
          }
          double ta = (-half[k] - ob[k]) / db[k], tb2 = (half[k] - ob[k]) / db[k];
          int fa = 2 * k + 1, fb = 2 * k;  // -k face, +k face
          if (ta > tb2) {
            std::swap(ta, tb2);
            std::swap(fa, fb);
          }
          if (ta > t0) {
            t0 = ta;
            face = fa;
          }
          t1 = std::min(t1, tb2);
          if (t0 > t1) hit = false;
        }
        if (hit && t0 > 0 && t0 < best) {
          best = t0;
          col = face_color(face);
        }
        if (!std::isfinite(best)) continue;
        double z = best;  // dc.z() == 1: the ray parameter is the depth
        if (sc.noise > 0) z += sc.noise * z * z * gauss(rng);
        const std::size_t i = static_cast<std::size_t>(y) * sc.width + x;
        v.xyz[3 * i] = static_cast<float>(dc.x() * z);
        v.xyz[3 * i + 1] = static_cast<float>(dc.y() * z);
        v.xyz[3 * i + 2] = static_cast<float>(z);
        v.rgb[3 * i] = col[0];
        v.rgb[3 * i + 1] = col[1];
        v.rgb[3 * i + 2] = col[2];
      }
    f.cameras.push_back(cam);
    f.views.push_back(std::move(v));
  }
  return f;
}

sdk::ObjectModel box_model(const std::array<double, 3>& size, double spacing) {
  sdk::ObjectModel m;
  m.name = "testbox";
  m.half_extent = {size[0] / 2, size[1] / 2, size[2] / 2};
  m.surface.frame_id = "object";
  for (int face = 0; face < 6; ++face) {
    const int k = face / 2;
    const double sgn = (face % 2 == 0) ? 1.0 : -1.0;
    const int u = (k + 1) % 3, w = (k + 2) % 3;
    const int nu = std::max(1, static_cast<int>(std::round(size[u] / spacing)));
    const int nw = std::max(1, static_cast<int>(std::round(size[w] / spacing)));
    const auto col = face_color(face);
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nw; ++j) {
        double p[3], n[3] = {0, 0, 0};
        p[k] = sgn * size[k] / 2;
        p[u] = (i + 0.5) / nu * size[u] - size[u] / 2;
        p[w] = (j + 0.5) / nw * size[w] - size[w] / 2;
        n[k] = sgn;
        for (int c = 0; c < 3; ++c) {
          m.surface.xyz.push_back(static_cast<float>(p[c]));
          m.surface.normal.push_back(static_cast<float>(n[c]));
          m.surface.rgb.push_back(col[c]);
        }
      }
  }
  return m;
}

}  // namespace tpsc::test_scene
