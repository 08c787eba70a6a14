#include "tpsc/primitives/detector.h"

#include <pcl/console/print.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <random>

#include "tpsc/sdk/pcl_interop.h"

namespace tpsc::primitives {
namespace {

using sdk::PclCloud;
using sdk::PclPoint;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// CPU time of the calling thread [ms]: timings that a loaded machine does not inflate.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

sdk::Vec3 v3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The input cloud as it is (sdk::PointCloud arrays, no copy): positions and normals, 3 floats
// per point (`n` null without normals).
struct View {
  const float* p = nullptr;
  const float* n = nullptr;
};

Eigen::Vector3d pt(const View& c, std::uint32_t i) {
  const float* q = c.p + 3 * static_cast<std::size_t>(i);
  return Eigen::Vector3d(q[0], q[1], q[2]);
}
Eigen::Vector3d nrm(const View& c, std::uint32_t i) {
  const float* q = c.n + 3 * static_cast<std::size_t>(i);
  return Eigen::Vector3d(q[0], q[1], q[2]);
}

// PCL prints an error for every failed segmentation; silence it around our calls.
struct QuietPcl {
  pcl::console::VERBOSITY_LEVEL old = pcl::console::getVerbosityLevel();
  QuietPcl() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(old); }
};

// Least squares plane (PCA) of points `idx`: normal (unit), centroid.
bool pca_plane(const View& c, const std::vector<std::uint32_t>& idx, Eigen::Vector3d& n,
               Eigen::Vector3d& centroid) {
  if (idx.size() < 3) return false;
  centroid.setZero();
  for (auto i : idx) centroid += pt(c, i);
  centroid /= static_cast<double>(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (auto i : idx) {
    const Eigen::Vector3d d = pt(c, i) - centroid;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success) return false;
  n = es.eigenvectors().col(0);
  return n.allFinite() && n.norm() > 0.5;
}

// Points of `pool` within `thr` of plane (n, d) whose normals (if any) are within `cos_ang`.
void plane_inliers(const View& c, bool normals, const std::vector<std::uint32_t>& pool,
                   const Eigen::Vector3d& n, double d, double thr, double cos_ang,
                   std::vector<std::uint32_t>& out) {
  out.clear();
  for (auto i : pool) {
    if (std::fabs(n.dot(pt(c, i)) + d) > thr) continue;
    if (normals && std::fabs(n.dot(nrm(c, i))) < cos_ang) continue;
    out.push_back(i);
  }
}

// A bounded plane primitive from its inliers: refined normal, centre and in-plane extent.
// `orient`: the normal is flipped to agree with it (zero: with the inliers' mean normal, or
// towards `viewpoint`).
bool make_plane(const View& c, bool normals, const std::vector<std::uint32_t>& inl,
                const Eigen::Vector3d& orient, const Eigen::Vector3d& viewpoint,
                sdk::Primitive& out) {
  Eigen::Vector3d n, centroid;
  if (!pca_plane(c, inl, n, centroid)) return false;
  Eigen::Vector3d ref = orient;
  if (ref.squaredNorm() == 0.0) {
    if (normals) {
      ref.setZero();
      for (auto i : inl) ref += nrm(c, i);
    }
    if (ref.squaredNorm() < 1e-12) ref = viewpoint - centroid;
  }
  if (n.dot(ref) < 0) n = -n;
  // In-plane principal axes of the inliers.
  Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  double rms2 = 0;
  for (auto i : inl) {
    const Eigen::Vector3d d = pt(c, i) - centroid;
    const Eigen::Vector2d q(a.dot(d), b.dot(d));
    cov += q * q.transpose();
    rms2 += std::pow(n.dot(d), 2);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  const Eigen::Vector2d e = es.eigenvectors().col(1);  // largest spread first
  Eigen::Vector3d u = (e.x() * a + e.y() * b).normalized();
  if (u.x() + 1e-3 * u.y() < 0) u = -u;  // deterministic sign
  const Eigen::Vector3d v = n.cross(u);
  double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
  for (auto i : inl) {
    const Eigen::Vector3d d = pt(c, i) - centroid;
    umin = std::min(umin, u.dot(d));
    umax = std::max(umax, u.dot(d));
    vmin = std::min(vmin, v.dot(d));
    vmax = std::max(vmax, v.dot(d));
  }
  const Eigen::Vector3d centre = centroid + 0.5 * (umin + umax) * u + 0.5 * (vmin + vmax) * v;
  out.kind = sdk::PrimitiveKind::Plane;
  out.point = v3(centre);
  out.direction = v3(n);
  out.u = v3(u);
  out.v = v3(v);
  out.half_u = std::max(1e-4, 0.5 * (umax - umin));
  out.half_v = std::max(1e-4, 0.5 * (vmax - vmin));
  out.fit_rms = std::sqrt(rms2 / static_cast<double>(inl.size()));
  out.inliers = static_cast<int>(inl.size());
  out.inlier_indices = inl;
  return true;
}

void cylinder_inliers(const View& c, bool normals, const std::vector<std::uint32_t>& pool,
                      const Eigen::Vector3d& p0, const Eigen::Vector3d& a, double r, double thr,
                      double cos_ang, std::vector<std::uint32_t>& out) {
  out.clear();
  for (auto i : pool) {
    const Eigen::Vector3d d = pt(c, i) - p0;
    const Eigen::Vector3d radial = d - d.dot(a) * a;
    const double rho = radial.norm();
    if (std::fabs(rho - r) > thr || rho < 1e-9) continue;
    if (normals && std::fabs(nrm(c, i).dot(radial) / rho) < cos_ang) continue;
    out.push_back(i);
  }
}

// The support lies below the predicted object centre (a lifted box's top face is no table).
bool below(const sdk::Primitive& sp, const std::array<double, 3>* centre, double clearance) {
  if (!centre) return true;
  const Eigen::Vector3d n(sp.direction[0], sp.direction[1], sp.direction[2]);
  const Eigen::Vector3d p(sp.point[0], sp.point[1], sp.point[2]);
  const Eigen::Vector3d c((*centre)[0], (*centre)[1], (*centre)[2]);
  return n.dot(c - p) >= clearance;
}

bool same_plane(const sdk::Primitive& a, const sdk::Primitive& b, double max_deg,
                double max_offset) {
  const Eigen::Vector3d na(a.direction[0], a.direction[1], a.direction[2]);
  const Eigen::Vector3d nb(b.direction[0], b.direction[1], b.direction[2]);
  const Eigen::Vector3d pa(a.point[0], a.point[1], a.point[2]);
  const Eigen::Vector3d pb(b.point[0], b.point[1], b.point[2]);
  return na.dot(nb) >= std::cos(max_deg * M_PI / 180.0) && std::fabs(na.dot(pb - pa)) <= max_offset;
}

// On a refresh, the support seen now and the cached one are the same plane when their normals
// and offsets agree: the extent becomes the union of both (the crop follows the object, so each
// refresh sees another part of the table).
void merge_extent(const sdk::Primitive& old, sdk::Primitive& now) {
  const Eigen::Vector3d n(now.direction[0], now.direction[1], now.direction[2]);
  const Eigen::Vector3d n0(old.direction[0], old.direction[1], old.direction[2]);
  const Eigen::Vector3d c(now.point[0], now.point[1], now.point[2]);
  const Eigen::Vector3d c0(old.point[0], old.point[1], old.point[2]);
  if (n.dot(n0) < std::cos(3.0 * M_PI / 180.0) || std::fabs(n.dot(c0 - c)) > 0.01) return;
  const Eigen::Vector3d u(now.u[0], now.u[1], now.u[2]), v(now.v[0], now.v[1], now.v[2]);
  const Eigen::Vector3d u0(old.u[0], old.u[1], old.u[2]), v0(old.v[0], old.v[1], old.v[2]);
  double umin = -now.half_u, umax = now.half_u, vmin = -now.half_v, vmax = now.half_v;
  for (int su = -1; su <= 1; su += 2)
    for (int sv = -1; sv <= 1; sv += 2) {
      const Eigen::Vector3d corner = c0 + su * old.half_u * u0 + sv * old.half_v * v0 - c;
      umin = std::min(umin, u.dot(corner));
      umax = std::max(umax, u.dot(corner));
      vmin = std::min(vmin, v.dot(corner));
      vmax = std::max(vmax, v.dot(corner));
    }
  now.point = v3(c + 0.5 * (umin + umax) * u + 0.5 * (vmin + vmax) * v);
  now.half_u = 0.5 * (umax - umin);
  now.half_v = 0.5 * (vmax - vmin);
}

// Refines a cylinder on its inliers: the axis is the direction the normals are orthogonal to
// (smallest eigenvector of Σ n nᵀ), the axis point the least-squares intersection of the normal
// lines, the radius the mean distance to the axis.
bool refine_cylinder(const View& c, const std::vector<std::uint32_t>& inl, Eigen::Vector3d& p0,
                     Eigen::Vector3d& a, double& r) {
  if (inl.size() < 10) return false;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (auto i : inl) {
    const Eigen::Vector3d n = nrm(c, i);
    S += n * n.transpose();
    mean += pt(c, i);
  }
  mean /= static_cast<double>(inl.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  if (es.info() != Eigen::Success) return false;
  Eigen::Vector3d a1 = es.eigenvectors().col(0);
  if (a1.dot(a) < 0) a1 = -a1;
  // Σ (I − n nᵀ − a aᵀ)(x − p) = 0 in the plane ⟂ a; pin the axial coordinate to the mean.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d Pa = Eigen::Matrix3d::Identity() - a1 * a1.transpose();
  for (auto i : inl) {
    Eigen::Vector3d n = Pa * nrm(c, i);
    const double nn = n.norm();
    if (nn < 1e-6) continue;
    n /= nn;
    const Eigen::Matrix3d Q = Pa - n * n.transpose();
    M += Q;
    rhs += Q * pt(c, i);
  }
  const double w = static_cast<double>(inl.size());
  M += w * a1 * a1.transpose();
  rhs += w * a1 * a1.dot(mean);
  const Eigen::Vector3d x = M.ldlt().solve(rhs);
  if (!x.allFinite() || !a1.allFinite()) return false;
  double sum = 0;
  for (auto i : inl) {
    const Eigen::Vector3d d = pt(c, i) - x;
    sum += (d - d.dot(a1) * a1).norm();
  }
  p0 = x;
  a = a1;
  r = sum / w;
  return std::isfinite(r);
}

bool make_cylinder(const View& c, const std::vector<std::uint32_t>& inl, const Eigen::Vector3d& p0,
                   const Eigen::Vector3d& a, double r, sdk::Primitive& p) {
  if (inl.empty()) return false;
  double hmin = 1e30, hmax = -1e30, rms2 = 0;
  for (auto i : inl) {
    const Eigen::Vector3d d = pt(c, i) - p0;
    const double h = d.dot(a);
    hmin = std::min(hmin, h);
    hmax = std::max(hmax, h);
    rms2 += std::pow((d - h * a).norm() - r, 2);
  }
  p = sdk::Primitive{};
  p.kind = sdk::PrimitiveKind::Cylinder;
  const double mid = 0.5 * (hmin + hmax);
  p.point = v3(p0 + mid * a);
  p.direction = v3(a);
  p.radius = r;
  p.h_min = hmin - mid;
  p.h_max = hmax - mid;
  p.u = v3(a.unitOrthogonal());
  p.v = v3(a.cross(a.unitOrthogonal()));
  p.fit_rms = std::sqrt(rms2 / static_cast<double>(inl.size()));
  p.inliers = static_cast<int>(inl.size());
  p.inlier_indices = inl;
  return true;
}

// RANSAC iterations that find an all-inlier minimal sample of size `s` with probability `p` when
// a fraction `w` of the points are inliers: log(1 - p) / log(1 - w^s) (the standard bound).
double ransac_bound(double w, int s, double p) {
  const double ws = std::pow(std::clamp(w, 0.0, 1.0), s);
  if (ws >= 1.0 - 1e-12) return 1.0;
  if (ws <= 1e-12) return 1e30;
  return std::log(1.0 - p) / std::log(1.0 - ws);
}

}  // namespace

bool fit_plane(const std::vector<float>& xyz, const std::vector<std::uint32_t>& indices,
               std::array<double, 3>& normal, std::array<double, 3>& centroid, double& rms) {
  if (indices.size() < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  auto P = [&](std::uint32_t i) {
    return Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  };
  for (auto i : indices) c += P(i);
  c /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (auto i : indices) cov += (P(i) - c) * (P(i) - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success) return false;
  const Eigen::Vector3d n = es.eigenvectors().col(0);
  rms = std::sqrt(std::max(0.0, es.eigenvalues()[0]) / static_cast<double>(indices.size()));
  normal = v3(n);
  centroid = v3(c);
  return n.allFinite();
}

namespace {

// The sample consensus engine the models share: the subsample of the points searched, the
// hypothesis scoring on it (method "fast") and PCL's segmentation (method "pcl").
struct Sampler {
  PclCloud::Ptr sub{new PclCloud};  // method "pcl" (and clouds without normals) only
  pcl::search::KdTree<PclPoint>::Ptr tree{new pcl::search::KdTree<PclPoint>};
  std::vector<std::uint32_t> valid, region, pool, inl, inl2, rest;
  // The subsample, structure of arrays (the scoring loops vectorise).
  std::vector<float> sx, sy, sz, snx, sny, snz;
  int iterations_run = 0;

  int sub_size() const { return static_cast<int>(sx.size()); }

  // Copies at most `max_points` of `from` (evenly strided) into the subsample; `pcl_copy`: into
  // the PCL cloud `sub` as well (PCL's sample consensus).
  void subsample(const View& c, const std::vector<std::uint32_t>& from, int max_points,
                 bool pcl_copy) {
    const std::size_t n = from.size();
    const std::size_t m =
        std::min<std::size_t>(n, static_cast<std::size_t>(std::max(1, max_points)));
    for (auto* v : {&sx, &sy, &sz, &snx, &sny, &snz}) v->resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = from[(k * n) / m];
      sx[k] = c.p[3 * i];
      sy[k] = c.p[3 * i + 1];
      sz[k] = c.p[3 * i + 2];
      snx[k] = c.n ? c.n[3 * i] : 0.f;
      sny[k] = c.n ? c.n[3 * i + 1] : 0.f;
      snz[k] = c.n ? c.n[3 * i + 2] : 0.f;
    }
    sub->clear();
    if (!pcl_copy) return;
    sub->resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      PclPoint& q = (*sub)[k];
      q.x = sx[k];
      q.y = sy[k];
      q.z = sz[k];
      q.normal_x = snx[k];
      q.normal_y = sny[k];
      q.normal_z = snz[k];
      q.curvature = 0.f;
    }
    sub->width = static_cast<std::uint32_t>(m);
    sub->height = 1;
  }

  // Points of the subsample within `t` of the plane n·x + d = 0 with normals within acos(ca).
  int count_plane(const Eigen::Vector3f& n, float d, float t, float ca) const {
    const int m = sub_size();
    const float nx = n.x(), ny = n.y(), nz = n.z();
    const float *X = sx.data(), *Y = sy.data(), *Z = sz.data();
    const float *NX = snx.data(), *NY = sny.data(), *NZ = snz.data();
    int count = 0;
    for (int j = 0; j < m; ++j) {
      const float e = nx * X[j] + ny * Y[j] + nz * Z[j] + d;
      const float cn = nx * NX[j] + ny * NY[j] + nz * NZ[j];
      const bool near = std::fabs(e) < t;
      const bool facing = std::fabs(cn) > ca;
      count += static_cast<int>(near & facing);  // branchless (clang: no '&' over calls)
    }
    return count;
  }

  // Points of the subsample within `t` of the cylinder (centre, unit axis a, radius r) whose
  // normals are within acos(ca) of the radial direction; squared distances only (no sqrt).
  int count_cylinder(const Eigen::Vector3f& centre, const Eigen::Vector3f& a, float r, float t,
                     float ca) const {
    const int m = sub_size();
    const float lo = std::max(0.f, r - t), hi = r + t;
    const float lo2 = lo * lo, hi2 = hi * hi, ca2 = ca * ca;
    const float cx = centre.x(), cy = centre.y(), cz = centre.z();
    const float ax = a.x(), ay = a.y(), az = a.z();
    const float *X = sx.data(), *Y = sy.data(), *Z = sz.data();
    const float *NX = snx.data(), *NY = sny.data(), *NZ = snz.data();
    int count = 0;
    for (int j = 0; j < m; ++j) {
      const float dx = X[j] - cx, dy = Y[j] - cy, dz = Z[j] - cz;
      const float h = dx * ax + dy * ay + dz * az;
      const float rx = dx - h * ax, ry = dy - h * ay, rz = dz - h * az;
      const float rho2 = rx * rx + ry * ry + rz * rz;
      const float cn = NX[j] * rx + NY[j] * ry + NZ[j] * rz;
      count += static_cast<int>((rho2 > lo2) & (rho2 < hi2) & (cn * cn > ca2 * rho2));
    }
    return count;
  }

  // Normal-aided RANSAC on the subsample (method "fast"): a plane hypothesis is one point and its
  // normal, a cylinder hypothesis two points with normals; scoring uses dot products only. With
  // `early_stop`, the loop ends once the standard bound for the best inlier fraction so far
  // (sample size 1 for a plane, 2 for a cylinder) is reached.
  bool fast_plane(double thr, double cos_ang, int iterations, bool early_stop, double probability,
                  std::mt19937& rng, Eigen::Vector3d& n_best, double& d_best,
                  const Eigen::Vector3f* axis = nullptr, double cos_axis = 0.0) {
    const int m = sub_size();
    if (m < 10) return false;
    std::uniform_int_distribution<int> pick(0, m - 1);
    int best = 0;
    double needed = 1e30;
    const float t = static_cast<float>(thr), ca = static_cast<float>(cos_ang);
    for (int it = 0; it < iterations && it < needed; ++it) {
      ++iterations_run;
      const auto k = static_cast<std::size_t>(pick(rng));
      const Eigen::Vector3f n(snx[k], sny[k], snz[k]);
      if (axis && std::fabs(n.dot(*axis)) < cos_axis) continue;
      const float d = -(n.x() * sx[k] + n.y() * sy[k] + n.z() * sz[k]);
      const int count = count_plane(n, d, t, ca);
      if (count > best) {
        best = count;
        n_best = n.cast<double>();
        d_best = d;
        if (early_stop) needed = ransac_bound(static_cast<double>(best) / m, 1, probability);
      }
    }
    return best >= 3;
  }

  bool fast_cylinder(const DetectorOptions& o, double cos_ang, std::mt19937& rng,
                     Eigen::Vector3d& p_best, Eigen::Vector3d& a_best, double& r_best) {
    const int m = sub_size();
    if (m < 10) return false;
    std::uniform_int_distribution<int> pick(0, m - 1);
    int best = 0;
    double needed = 1e30;
    const float t = static_cast<float>(o.distance_threshold), ca = static_cast<float>(cos_ang);
    const float sr2 = static_cast<float>(o.sample_radius * o.sample_radius);
    for (int it = 0; it < o.max_iterations && it < needed; ++it) {
      ++iterations_run;
      const auto k1 = static_cast<std::size_t>(pick(rng));
      const Eigen::Vector3f p1(sx[k1], sy[k1], sz[k1]);
      // The second sample near the first (same surface more likely), when sample_radius > 0.
      std::size_t k2 = k1;
      for (int tries = 0; tries < 8 && k2 == k1; ++tries) {
        const auto q = static_cast<std::size_t>(pick(rng));
        if (q == k1) continue;
        if (sr2 > 0 && (Eigen::Vector3f(sx[q], sy[q], sz[q]) - p1).squaredNorm() > 4 * sr2)
          continue;
        k2 = q;
      }
      if (k2 == k1) continue;
      const Eigen::Vector3f p2(sx[k2], sy[k2], sz[k2]);
      const Eigen::Vector3f n1(snx[k1], sny[k1], snz[k1]);
      const Eigen::Vector3f n2(snx[k2], sny[k2], snz[k2]);
      Eigen::Vector3f a = n1.cross(n2);
      if (a.norm() < 0.05f) continue;  // normals nearly parallel: no axis
      a.normalize();
      // Closest points of the normal lines p1 + s n1, p2 + u n2.
      const Eigen::Vector3f w0 = p1 - p2;
      const float b = n1.dot(n2), dd = n1.dot(w0), e = n2.dot(w0);
      const float den = 1.f - b * b;
      if (den < 1e-6f) continue;
      const float sc = (b * e - dd) / den, uc = (e - b * dd) / den;
      const Eigen::Vector3f centre = 0.5f * ((p1 + sc * n1) + (p2 + uc * n2));
      const Eigen::Vector3f r1v = (p1 - centre) - (p1 - centre).dot(a) * a;
      const float r = r1v.norm();
      if (r < o.radius_min || r > o.radius_max) continue;
      const int count = count_cylinder(centre, a, r, t, ca);
      if (count > best) {
        best = count;
        p_best = centre.cast<double>();
        a_best = a.cast<double>();
        r_best = r;
        if (o.early_stop) needed = ransac_bound(static_cast<double>(best) / m, 2, o.probability);
      }
    }
    return best >= 3;
  }

  // One RANSAC run on `sub`; false when nothing was found.
  bool ransac(int model, bool normals, const DetectorOptions& o, double thr, int iterations,
              const Eigen::Vector3f* axis, double eps_angle, Eigen::VectorXf& coef) {
    if (sub->size() < 10) return false;
    QuietPcl quiet;
    pcl::PointIndices inliers;
    pcl::ModelCoefficients mc;
    const bool local = o.sample_radius > 0 && model != pcl::SACMODEL_NORMAL_PARALLEL_PLANE &&
                       model != pcl::SACMODEL_PERPENDICULAR_PLANE;
    if (local) tree->setInputCloud(sub);
    if (normals) {
      pcl::SACSegmentationFromNormals<PclPoint, PclPoint> seg;
      seg.setModelType(model);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setDistanceThreshold(thr);
      seg.setNormalDistanceWeight(o.normal_distance_weight);
      seg.setMaxIterations(iterations);
      seg.setProbability(o.probability);
      seg.setOptimizeCoefficients(model == pcl::SACMODEL_CYLINDER);
      if (model == pcl::SACMODEL_CYLINDER) seg.setRadiusLimits(o.radius_min, o.radius_max);
      if (axis) {
        seg.setAxis(*axis);
        seg.setEpsAngle(eps_angle);
      }
      if (local) seg.setSamplesMaxDist(o.sample_radius, tree);
      seg.setInputCloud(sub);
      seg.setInputNormals(sub);
      seg.segment(inliers, mc);
    } else {
      pcl::SACSegmentation<PclPoint> seg;
      seg.setModelType(model);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setDistanceThreshold(thr);
      seg.setMaxIterations(iterations);
      seg.setProbability(o.probability);
      seg.setOptimizeCoefficients(false);
      if (axis) {
        seg.setAxis(*axis);
        seg.setEpsAngle(eps_angle);
      }
      if (local) seg.setSamplesMaxDist(o.sample_radius, tree);
      seg.setInputCloud(sub);
      seg.segment(inliers, mc);
    }
    if (inliers.indices.empty() || mc.values.empty()) return false;
    coef = Eigen::Map<const Eigen::VectorXf>(mc.values.data(),
                                             static_cast<Eigen::Index>(mc.values.size()));
    return coef.allFinite();
  }
};

}  // namespace

struct detail::Frame {
  View c;
  bool normals = false;
  bool fast = false;  // method "fast" (it needs normals)
  double cos_ang = 1.0;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();  // unit, or zero
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  int frame = 0;
};

namespace {

using detail::Frame;

// A plane (n, d) from PCL's coefficients, when they are one.
bool plane_of(const Eigen::VectorXf& coef, Eigen::Vector3d& n, double& d) {
  if (coef.size() < 4 || !(coef.head<3>().norm() > 1e-9)) return false;
  const double nn = coef.head<3>().norm();
  n = coef.head<3>().cast<double>() / nn;
  d = coef[3] / nn;
  return true;
}

// The support plane (SACMODEL_NORMAL_PARALLEL_PLANE / SACMODEL_PERPENDICULAR_PLANE along `up`,
// any plane without it) on a subsample of all valid points, refit on them by least squares,
// accepted when large enough, level, and below the predicted centre.
class SupportPlaneModel {
 public:
  explicit SupportPlaneModel(const DetectorOptions& o) : o_(o) {}

  // A new support; the `cached` one is replaced only by the same plane (the extents merged), or
  // once it no longer lies below the centre.
  std::optional<sdk::Primitive> find(const Frame& f, Sampler& im,
                                     const std::optional<sdk::Primitive>& cached,
                                     const std::array<double, 3>* centre,
                                     DetectorStats& stats) const {
    im.subsample(f.c, im.valid, o_.support_max_points, !f.fast);
    ++stats.attempts;
    Eigen::Vector3d n;
    double d = 0;
    if (!hypothesis(f, im, n, d)) return std::nullopt;
    const double thr = o_.support_distance_threshold;
    plane_inliers(f.c, f.normals, im.valid, n, d, thr, f.cos_ang, im.inl);
    Eigen::Vector3d n2 = n, cen;
    if (pca_plane(f.c, im.inl, n2, cen)) {
      if (n2.dot(n) < 0) n2 = -n2;
      plane_inliers(f.c, f.normals, im.valid, n2, -n2.dot(cen), thr, f.cos_ang, im.inl);
    }
    const bool have_up = f.up.squaredNorm() > 0;
    const bool tilt_ok = !have_up || std::fabs(n2.dot(f.up)) >= std::cos(o_.support_max_tilt);
    sdk::Primitive sp;
    if (static_cast<int>(im.inl.size()) < o_.support_min_inliers || !tilt_ok ||
        !make_plane(f.c, f.normals, im.inl, have_up ? f.up : Eigen::Vector3d::Zero(), f.viewpoint,
                    sp) ||
        std::min(sp.half_u, sp.half_v) < o_.support_min_half_extent ||
        !below(sp, centre, o_.support_clearance))
      return std::nullopt;
    if (cached && !same_plane(*cached, sp, 5.0, 0.03) &&
        below(*cached, centre, o_.support_clearance))
      return std::nullopt;
    sp.name = "support";
    if (cached) merge_extent(*cached, sp);
    return sp;
  }

 private:
  bool hypothesis(const Frame& f, Sampler& im, Eigen::Vector3d& n, double& d) const {
    const Eigen::Vector3f axis = f.up.cast<float>();
    const bool have_up = f.up.squaredNorm() > 0;
    if (f.fast) {
      std::mt19937 rng(0x5u + static_cast<std::uint32_t>(f.frame));
      return im.fast_plane(o_.support_distance_threshold, f.cos_ang, o_.support_iterations,
                           o_.early_stop, o_.probability, rng, n, d, have_up ? &axis : nullptr,
                           std::cos(o_.support_max_tilt));
    }
    const int model =
        f.normals ? (have_up ? pcl::SACMODEL_NORMAL_PARALLEL_PLANE : pcl::SACMODEL_NORMAL_PLANE)
                  : (have_up ? pcl::SACMODEL_PERPENDICULAR_PLANE : pcl::SACMODEL_PLANE);
    Eigen::VectorXf coef;
    return im.ransac(model, f.normals, o_, o_.support_distance_threshold, o_.support_iterations,
                     have_up ? &axis : nullptr, o_.support_max_tilt, coef) &&
           plane_of(coef, n, d);
  }

  const DetectorOptions& o_;
};

// An object face (SACMODEL_NORMAL_PLANE, SACMODEL_PLANE without normals): the best hypothesis of
// the subsample, its inliers in the whole pool, least-squares refits while they grow.
class PlaneModel {
 public:
  explicit PlaneModel(const DetectorOptions& o) : o_(o) {}

  bool find(const Frame& f, Sampler& im, std::mt19937& rng, sdk::Primitive& out) const {
    Eigen::Vector3d n;
    double d = 0;
    if (!hypothesis(f, im, rng, n, d)) return false;
    const double thr = o_.distance_threshold;
    plane_inliers(f.c, f.normals, im.pool, n, d, thr, f.cos_ang, im.inl);
    // A hypothesis from one noisy normal is tilted; its refit explains the whole face.
    for (int r = 0; r < std::max(1, o_.refine_iterations); ++r) {
      Eigen::Vector3d n2, cc;
      if (!pca_plane(f.c, im.inl, n2, cc)) break;
      plane_inliers(f.c, f.normals, im.pool, n2, -n2.dot(cc), thr, f.cos_ang, im.inl2);
      if (im.inl2.size() < im.inl.size()) break;
      const bool grew = im.inl2.size() > im.inl.size();
      std::swap(im.inl, im.inl2);
      if (!grew) break;
    }
    return static_cast<int>(im.inl.size()) >= o_.min_inliers &&
           make_plane(f.c, f.normals, im.inl, Eigen::Vector3d::Zero(), f.viewpoint, out);
  }

 private:
  bool hypothesis(const Frame& f, Sampler& im, std::mt19937& rng, Eigen::Vector3d& n,
                  double& d) const {
    if (f.fast)
      return im.fast_plane(o_.distance_threshold, f.cos_ang, o_.max_iterations, o_.early_stop,
                           o_.probability, rng, n, d);
    Eigen::VectorXf coef;
    return im.ransac(f.normals ? pcl::SACMODEL_NORMAL_PLANE : pcl::SACMODEL_PLANE, f.normals, o_,
                     o_.distance_threshold, o_.max_iterations, nullptr, 0.0, coef) &&
           plane_of(coef, n, d);
  }

  const DetectorOptions& o_;
};

// A round surface (SACMODEL_CYLINDER, needs normals): the best hypothesis within the radius
// limits, its inliers in the whole pool, refined once (axis from the normals, centre and radius
// by least squares), the axis pointing up.
class CylinderModel {
 public:
  explicit CylinderModel(const DetectorOptions& o) : o_(o) {}

  bool find(const Frame& f, Sampler& im, std::mt19937& rng, sdk::Primitive& out) const {
    Eigen::Vector3d p0, a;
    double r = 0;
    if (!hypothesis(f, im, rng, p0, a, r) || r < o_.radius_min || r > o_.radius_max) return false;
    const double thr = o_.distance_threshold;
    cylinder_inliers(f.c, f.normals, im.pool, p0, a, r, thr, f.cos_ang, im.inl);
    Eigen::Vector3d p1 = p0, a1 = a;
    double r1 = r;
    if (refine_cylinder(f.c, im.inl, p1, a1, r1) && r1 >= o_.radius_min && r1 <= o_.radius_max) {
      cylinder_inliers(f.c, f.normals, im.pool, p1, a1, r1, thr, f.cos_ang, im.inl2);
      if (im.inl2.size() >= im.inl.size()) {
        std::swap(im.inl, im.inl2);
        p0 = p1;
        a = a1;
        r = r1;
      }
    }
    if ((f.up.squaredNorm() > 0 ? a.dot(f.up) : a.z()) < 0) a = -a;
    return static_cast<int>(im.inl.size()) >= o_.min_inliers &&
           make_cylinder(f.c, im.inl, p0, a, r, out);
  }

 private:
  bool hypothesis(const Frame& f, Sampler& im, std::mt19937& rng, Eigen::Vector3d& p0,
                  Eigen::Vector3d& a, double& r) const {
    if (f.fast) return im.fast_cylinder(o_, f.cos_ang, rng, p0, a, r);
    Eigen::VectorXf coef;
    if (!im.ransac(pcl::SACMODEL_CYLINDER, f.normals, o_, o_.distance_threshold, o_.max_iterations,
                   nullptr, 0.0, coef) ||
        coef.size() < 7 || !(coef.segment<3>(3).norm() > 1e-9))
      return false;
    p0 = coef.head<3>().cast<double>();
    a = coef.segment<3>(3).cast<double>().normalized();
    r = coef[6];
    return true;
  }

  const DetectorOptions& o_;
};

// The finite points of `c` (with finite normals, when it has normals), in order.
void valid_points(const View& c, std::size_t n, std::vector<std::uint32_t>& out) {
  out.clear();
  out.reserve(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const float* p = c.p + 3 * static_cast<std::size_t>(i);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    if (c.n) {
      const float* q = c.n + 3 * static_cast<std::size_t>(i);
      if (!(std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]))) continue;
    }
    out.push_back(i);
  }
}

// `pool` without the indices `used` (both sorted ascending); `rest` is scratch.
void remove_sorted(std::vector<std::uint32_t>& pool, const std::vector<std::uint32_t>& used,
                   std::vector<std::uint32_t>& rest) {
  rest.clear();
  rest.reserve(pool.size());
  std::size_t j = 0;
  for (auto i : pool) {
    while (j < used.size() && used[j] < i) ++j;
    if (j < used.size() && used[j] == i) continue;
    rest.push_back(i);
  }
  pool.swap(rest);
}

}  // namespace

struct PrimitiveDetector::Impl : Sampler {};

PrimitiveDetector::PrimitiveDetector(DetectorOptions options)

    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {}
PrimitiveDetector::~PrimitiveDetector() = default;

void PrimitiveDetector::set_model(const sdk::ObjectModel* model) {
  if (!model) {
    model_planes_ = model_cylinders_ = -1;
    return;
  }
  model_planes_ = model_cylinders_ = 0;
  for (const auto& p : model->primitives) {
    model_planes_ += p.kind == sdk::PrimitiveKind::Plane;
    model_cylinders_ += p.kind == sdk::PrimitiveKind::Cylinder;
  }
}

sdk::PrimitiveSet PrimitiveDetector::detect(const sdk::PointCloud& cloud,
                                            const std::array<double, 3>* centre, int frame) {
  const auto t0 = Clock::now();
  const double cpu0 = thread_cpu_ms();
  const DetectorOptions& o = options_;
  stats_ = DetectorStats{};
  impl_->iterations_run = 0;
  sdk::PrimitiveSet out;
  out.frame_id = cloud.frame_id;
  out.stamp = cloud.stamp;

  Frame f;
  f.normals = cloud.has_normals();
  f.c = View{cloud.xyz.data(), f.normals ? cloud.normal.data() : nullptr};
  f.fast = o.method == "fast" && f.normals;
  f.cos_ang = std::cos(o.max_normal_angle);
  f.frame = frame;
  if (!cloud.viewpoints.empty()) {
    for (const auto& vp : cloud.viewpoints) f.viewpoint += Eigen::Vector3d(vp[0], vp[1], vp[2]);
    f.viewpoint /= static_cast<double>(cloud.viewpoints.size());
  }
  const Eigen::Vector3d up(o.up[0], o.up[1], o.up[2]);
  if (up.norm() > 1e-9) f.up = up.normalized();
  valid_points(f.c, cloud.size(), impl_->valid);

  refresh_support(f, centre, out);
  select_region(f, centre);
  extract(f, out);
  stats_.iterations = impl_->iterations_run;
  stats_.ms_total = ms_since(t0);
  stats_.cpu_ms_total = thread_cpu_ms() - cpu0;
  return out;
}

// 1. The support plane: detected on the first frame, refreshed every support_refresh frames. A
// cached support above the predicted object centre was an object face: forget it. While none is
// found, it is searched for every support_retry frames (the crop around a lifted object holds no
// table; searching every frame would cost the most where it finds nothing).
void PrimitiveDetector::refresh_support(const Frame& f, const std::array<double, 3>* centre,
                                        sdk::PrimitiveSet& out) {
  const DetectorOptions& o = options_;
  if (support_ && !below(*support_, centre, o.support_clearance)) support_.reset();
  const int frame = f.frame;
  if (frame < support_frame_ || frame < support_attempt_) support_frame_ = support_attempt_ = -1;
  const bool retry = !support_ && (support_attempt_ < 0 ||
                                   frame - support_attempt_ >= std::max(1, o.support_retry));
  std::vector<std::uint32_t> fresh;
  bool fresh_support = false;
  if (o.support && (retry || (support_ && o.support_refresh > 0 &&
                              frame - support_frame_ >= o.support_refresh))) {
    support_attempt_ = frame;
    const auto ts = Clock::now();
    stats_.support_refreshed = true;
    if (auto sp = SupportPlaneModel(o).find(f, *impl_, support_, centre, stats_)) {
      fresh = std::move(sp->inlier_indices);
      sp->inlier_indices.clear();  // indices are only valid for this frame's cloud
      support_ = std::move(sp);
      support_frame_ = frame;
      fresh_support = true;
    }
    stats_.ms_support = ms_since(ts);
  }
  if (support_) {
    out.items.push_back(*support_);
    if (fresh_support) out.items.back().inlier_indices = std::move(fresh);
  }
}

// 2. The region around the predicted position, without the support's points (and below it).
void PrimitiveDetector::select_region(const Frame& f, const std::array<double, 3>* centre) {
  const DetectorOptions& o = options_;
  Impl& im = *impl_;
  im.region.clear();
  const bool any =
      (o.planes && plane_cap() > 0) || (o.cylinders && f.normals && cylinder_cap() > 0);
  if (o.max_primitives > 0 && any) {
    Eigen::Vector3d cen = Eigen::Vector3d::Zero();
    const bool limit = centre && o.region_radius > 0;
    if (centre) cen = Eigen::Vector3d((*centre)[0], (*centre)[1], (*centre)[2]);
    Eigen::Vector3f sn = Eigen::Vector3f::Zero();
    float sd = 0;
    if (support_) {
      const Eigen::Vector3d n(support_->direction[0], support_->direction[1],
                              support_->direction[2]);
      sn = n.cast<float>();
      sd = static_cast<float>(
          -n.dot(Eigen::Vector3d(support_->point[0], support_->point[1], support_->point[2])));
    }
    const Eigen::Vector3f cf = cen.cast<float>();
    const float r2 = static_cast<float>(o.region_radius * o.region_radius);
    const float sthr = static_cast<float>(o.support_distance_threshold);
    im.region.reserve(im.valid.size());
    for (auto i : im.valid) {
      const Eigen::Map<const Eigen::Vector3f> p(f.c.p + 3 * static_cast<std::size_t>(i));
      if (limit && (p - cf).squaredNorm() > r2) continue;
      if (support_ && sn.dot(p) + sd < sthr) continue;
      im.region.push_back(i);
    }
  }
  stats_.region_points = static_cast<int>(im.region.size());
}

// Only the primitive kinds the tracked model has are searched for, at most as many as it has (a
// box has no cylinder, a ball neither planes nor cylinders): set_model().
int PrimitiveDetector::plane_cap() const {
  return model_planes_ < 0 ? options_.max_primitives : model_planes_;
}
int PrimitiveDetector::cylinder_cap() const {
  return model_cylinders_ < 0 ? options_.max_primitives : model_cylinders_;
}

// 3. Iterative extraction: per round, the best plane and the best cylinder hypothesis of the
// subsample are scored on the whole remaining region; the one explaining more points wins (a
// plane strip on a cylinder loses to the cylinder, a cylinder on a flat face to the plane); a
// cylinder must explain cylinder_preference times the plane's points (rounded box edges).
void PrimitiveDetector::extract(const Frame& f, sdk::PrimitiveSet& out) {
  const DetectorOptions& o = options_;
  Impl& im = *impl_;
  const PlaneModel plane_model(o);
  const CylinderModel cylinder_model(o);
  bool try_planes = o.planes && plane_cap() > 0;
  bool try_cyl = o.cylinders && f.normals && cylinder_cap() > 0;
  im.pool = im.region;
  int planes = 0, cylinders = 0;
  for (int k = 0; k < o.max_primitives && static_cast<int>(im.pool.size()) >= o.min_inliers &&
                  (try_planes || try_cyl);
       ++k) {
    im.subsample(f.c, im.pool, o.max_points, !f.fast);
    stats_.sample_points = std::max(stats_.sample_points, im.sub_size());
    std::mt19937 rng(
        static_cast<std::uint32_t>(0x9E3779B9u * static_cast<std::uint32_t>(f.frame + 1) +
                                   7919u * static_cast<std::uint32_t>(k)));
    sdk::Primitive best_plane, best_cyl;
    bool have_plane = false, have_cyl = false;
    if (try_planes) {
      ++stats_.attempts;
      have_plane = plane_model.find(f, im, rng, best_plane);
      if (!have_plane) try_planes = false;  // the largest plane left is too small
    }
    if (try_cyl) {
      ++stats_.attempts;
      have_cyl = cylinder_model.find(f, im, rng, best_cyl);
      if (!have_cyl && !have_plane) try_cyl = false;
    }
    if (have_cyl &&
        (!have_plane || best_cyl.inliers > o.cylinder_preference * best_plane.inliers)) {
      best_cyl.name = "cylinder" + std::to_string(cylinders++);
      out.items.push_back(std::move(best_cyl));
    } else if (have_plane) {
      best_plane.name = "plane" + std::to_string(planes++);
      out.items.push_back(std::move(best_plane));
    } else {
      break;
    }
    if (planes >= plane_cap()) try_planes = false;
    if (cylinders >= cylinder_cap()) try_cyl = false;
    remove_sorted(im.pool, out.items.back().inlier_indices, im.rest);
  }
}

}  // namespace tpsc::primitives
