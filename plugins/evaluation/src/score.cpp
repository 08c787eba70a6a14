#include "tpsc/evaluation/score.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace tpsc::eval {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Quaterniond to_eigen(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
}
Eigen::Vector3d to_eigen(const sdk::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

}  // namespace

std::vector<StampedPose> read_tum(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<StampedPose> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ss(line);
    double v[8];
    for (int i = 0; i < 8; ++i) {
      if (!(ss >> v[i]))
        throw std::runtime_error(path + ":" + std::to_string(lineno) +
                                 ": expected 8 numbers 't tx ty tz qx qy qz qw'");
      if (!std::isfinite(v[i]))
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": non-finite number");
    }
    std::string extra;
    if (ss >> extra)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": more than 8 values");
    const double n = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
    if (n < 1e-9)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": zero quaternion");
    StampedPose p;
    p.stamp = v[0];
    p.pose.t = {v[1], v[2], v[3]};
    p.pose.q = {v[4] / n, v[5] / n, v[6] / n, v[7] / n};
    out.push_back(p);
  }
  return out;
}

std::string tum_line(double stamp, const sdk::Pose& p) {
  char b[256];
  std::snprintf(b, sizeof b, "%.6f %.6f %.6f %.6f %.8f %.8f %.8f %.8f\n", stamp, p.t[0], p.t[1],
                p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
  return b;
}

void write_tum_line(std::FILE* f, double stamp, const sdk::Pose& pose) {
  const std::string s = tum_line(stamp, pose);
  std::fputs(s.c_str(), f);
}

std::vector<std::pair<std::size_t, std::size_t>> associate(const std::vector<StampedPose>& gt,
                                                           const std::vector<StampedPose>& est,
                                                           double max_dt) {
  std::vector<std::size_t> order(gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return gt[a].stamp < gt[b].stamp; });
  std::vector<bool> used(gt.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t e = 0; e < est.size(); ++e) {
    const double s = est[e].stamp;
    auto it = std::lower_bound(order.begin(), order.end(), s,
                               [&](std::size_t a, double v) { return gt[a].stamp < v; });
    std::size_t best = gt.size();
    double bd = std::numeric_limits<double>::infinity();
    const auto pos = static_cast<std::size_t>(it - order.begin());
    for (std::size_t j = pos; j < order.size() && gt[order[j]].stamp - s <= max_dt; ++j) {
      const double d = std::fabs(gt[order[j]].stamp - s);
      if (!used[order[j]] && d < bd) {
        bd = d;
        best = order[j];
      }
    }
    for (std::size_t j = pos; j-- > 0 && s - gt[order[j]].stamp <= max_dt;) {
      const double d = std::fabs(gt[order[j]].stamp - s);
      if (!used[order[j]] && d < bd) {
        bd = d;
        best = order[j];
      }
    }
    if (best < gt.size()) {
      used[best] = true;
      out.emplace_back(best, e);
    }
  }
  return out;
}

FrameError frame_error(const sdk::Pose& gt, const sdk::Pose& est, const Symmetry& sym,
                       double stamp) {
  FrameError fe;
  fe.stamp = stamp;
  const Eigen::Quaterniond qg = to_eigen(gt.q).normalized(), qe = to_eigen(est.q).normalized();
  // Translation, world frame; symmetric directions (object axes moved by the true rotation)
  // removed.
  Eigen::Vector3d dt(est.t[0] - gt.t[0], est.t[1] - gt.t[1], est.t[2] - gt.t[2]);
  {
    Eigen::Matrix3d B;
    int nb = 0;
    for (const auto& a : sym.translation_axes) {
      Eigen::Vector3d d = qg * to_eigen(a);
      if (d.norm() < 1e-9) continue;
      for (int k = 0; k < nb; ++k) d -= B.col(k).dot(d) * B.col(k);
      if (d.norm() < 1e-6 || nb == 3) continue;
      B.col(nb++) = d.normalized();
    }
    Eigen::Vector3d removed = Eigen::Vector3d::Zero();
    for (int k = 0; k < nb; ++k) removed += B.col(k).dot(dt) * B.col(k);
    fe.sym_t = removed.norm();
    dt -= removed;
  }
  // Rotation: E = R_gt^T R_est (object frame). For a symmetry axis a (object frame) the object
  // looks the same under R_est Rot(a, phi): E = swing * twist(a), the twist is removed.
  Eigen::Quaterniond E = (qg.conjugate() * qe).normalized();
  if (E.w() < 0) E.coeffs() = -E.coeffs();
  std::vector<Eigen::Vector3d> axes;
  for (const auto& a : sym.rotation_axes) {
    const Eigen::Vector3d v = to_eigen(a);
    if (v.norm() < 1e-9) continue;
    const Eigen::Vector3d u = v.normalized();
    bool parallel = false;
    for (const auto& b : axes) parallel = parallel || std::fabs(b.dot(u)) > 1 - 1e-9;
    if (!parallel) axes.push_back(u);
  }
  Eigen::Quaterniond swing = E;
  if (axes.size() >= 2) {  // two independent continuous symmetries generate SO(3)
    swing = Eigen::Quaterniond::Identity();
    fe.sym_r = 2 * std::atan2(E.vec().norm(), std::fabs(E.w()));
  } else if (axes.size() == 1) {
    const Eigen::Vector3d& a = axes[0];
    const Eigen::Vector3d p = E.vec().dot(a) * a;
    Eigen::Quaterniond twist(E.w(), p.x(), p.y(), p.z());
    if (twist.norm() < 1e-12) {
      twist = Eigen::Quaterniond::Identity();  // 180 deg swing: twist undefined, take none
    } else {
      twist.normalize();
    }
    swing = (E * twist.conjugate()).normalized();
    fe.sym_r = 2 * std::atan2(twist.vec().norm(), std::fabs(twist.w()));
  }
  if (swing.w() < 0) swing.coeffs() = -swing.coeffs();
  const double s = swing.vec().norm();
  const double angle = 2 * std::atan2(s, swing.w());
  Eigen::Vector3d rv =
      s < 1e-15 ? Eigen::Vector3d(2 * swing.vec()) : Eigen::Vector3d(swing.vec() / s * angle);
  for (int k = 0; k < 3; ++k) {
    fe.t[k] = dt[k];
    fe.r[k] = rv[k];
  }
  fe.t_norm = dt.norm();
  fe.r_angle = rv.norm();
  fe.tracked = fe.t_norm < kTrackedTranslation && fe.r_angle * kRadToDeg < kTrackedRotationDeg;
  return fe;
}

void SummaryAccumulator::add(const FrameError& e) {
  for (int k = 0; k < 3; ++k) {
    st_[k] += e.t[k] * e.t[k];
    sr_[k] += e.r[k] * e.r[k];
  }
  ssr_ += e.sym_r * e.sym_r;
  sst_ += e.sym_t * e.sym_t;
  sum_t_mm_ += e.t_norm * 1e3;
  sum_r_deg_ += e.r_angle * kRadToDeg;
  max_t_mm_ = std::max(max_t_mm_, e.t_norm * 1e3);
  max_r_deg_ = std::max(max_r_deg_, e.r_angle * kRadToDeg);
  tracked_ += e.tracked ? 1 : 0;
  ++frames_;
}

Summary SummaryAccumulator::summary() const {
  Summary s;
  s.frames = frames_;
  if (frames_ == 0) return s;
  const double n = static_cast<double>(frames_);
  for (int k = 0; k < 3; ++k) {
    s.rms_mm[k] = std::sqrt(st_[k] / n) * 1e3;
    s.rms_deg[k] = std::sqrt(sr_[k] / n) * kRadToDeg;
  }
  s.rms_deg_symmetry = std::sqrt(ssr_ / n) * kRadToDeg;
  s.rms_mm_symmetry = std::sqrt(sst_ / n) * 1e3;
  s.mean_t_mm = sum_t_mm_ / n;
  s.mean_r_deg = sum_r_deg_ / n;
  s.max_t_mm = max_t_mm_;
  s.max_r_deg = max_r_deg_;
  s.tracked_fraction = tracked_ / n;
  return s;
}

Summary summarize(const std::vector<FrameError>& errors) {
  SummaryAccumulator acc;
  for (const auto& e : errors) acc.add(e);
  return acc.summary();
}

ScoreResult score(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                  const Symmetry& sym, double max_dt) {
  ScoreResult r;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  for (const auto& [g, e] : associate(gt, est, max_dt))
    r.errors.push_back(frame_error(gt[g].pose, est[e].pose, sym, est[e].stamp));
  r.summary = summarize(r.errors);
  return r;
}

std::string summary_json(const Summary& s) {
  // Key order as printed since the first version; non-finite values dump as null.
  nlohmann::ordered_json j;
  j["frames"] = s.frames;
  j["rms_mm"] = {{"x", s.rms_mm[0]}, {"y", s.rms_mm[1]}, {"z", s.rms_mm[2]}};
  j["rms_deg"] = {{"roll", s.rms_deg[0]}, {"pitch", s.rms_deg[1]}, {"yaw", s.rms_deg[2]}};
  j["rms_deg_symmetry"] = s.rms_deg_symmetry;
  j["rms_mm_symmetry"] = s.rms_mm_symmetry;
  j["mean_mm"] = s.mean_t_mm;
  j["max_mm"] = s.max_t_mm;
  j["mean_deg"] = s.mean_r_deg;
  j["max_deg"] = s.max_r_deg;
  j["tracked_fraction"] = s.tracked_fraction;
  return j.dump();  // numbers only: no string to be invalid UTF-8
}

std::string summary_text(const Summary& s) {
  char b[1024];
  std::snprintf(b, sizeof b,
                "frames            %d\n"
                "rms_mm   x y z    %.2f %.2f %.2f\n"
                "rms_deg  r p y    %.2f %.2f %.2f\n"
                "symmetry          %.2f deg, %.2f mm (removed)\n"
                "mean/max          %.2f / %.2f mm, %.2f / %.2f deg\n"
                "tracked_fraction  %.4f\n",
                s.frames, s.rms_mm[0], s.rms_mm[1], s.rms_mm[2], s.rms_deg[0], s.rms_deg[1],
                s.rms_deg[2], s.rms_deg_symmetry, s.rms_mm_symmetry, s.mean_t_mm, s.max_t_mm,
                s.mean_r_deg, s.max_r_deg, s.tracked_fraction);
  return b;
}

}  // namespace tpsc::eval
