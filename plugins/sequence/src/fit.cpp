#include "tpsc/sequence/fit.h"

#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "tpsc/sdk/pcl_interop.h"

namespace tpsc::seq {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;

Eigen::Vector3d centroid_of(const sdk::PointCloud& c) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < c.size(); ++i)
    s += Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
  return c.size() ? Eigen::Vector3d(s / static_cast<double>(c.size())) : s;
}

void to_xyz_normals(const sdk::PointCloud& c, const std::vector<int>& idx, Cloud& xyz,
                    Normals& nrm) {
  xyz.clear();
  nrm.clear();
  for (int i : idx) {
    xyz.push_back(pcl::PointXYZ(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]));
    pcl::Normal n;
    n.normal_x = c.normal[3 * i];
    n.normal_y = c.normal[3 * i + 1];
    n.normal_z = c.normal[3 * i + 2];
    n.curvature = 0;
    nrm.push_back(n);
  }
}

struct Candidate {
  sdk::Primitive prim;
  std::vector<int> inliers;  // indices into the fitted cloud
};

void describe_plane(const sdk::PointCloud& c, const Eigen::Vector4d& coef,
                    const Eigen::Vector3d& outward_ref, bool toward_ref, Candidate& cand) {
  Eigen::Vector3d n = coef.head<3>().normalized();
  const double d = coef[3] / coef.head<3>().norm();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : cand.inliers)
    mean += Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
  mean /= static_cast<double>(cand.inliers.size());
  mean -= (n.dot(mean) + d) * n;  // onto the plane
  // Outward: towards the sensor (scans), or away from the object's centroid (models).
  const double s = n.dot(outward_ref - mean);
  if ((toward_ref && s < 0) || (!toward_ref && s > 0)) n = -n;
  // In-plane axes by PCA of the inliers.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double ss = 0;
  for (int i : cand.inliers) {
    const Eigen::Vector3d p(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
    const Eigen::Vector3d q = p - mean;
    cov += q * q.transpose();
    const double e = n.dot(p) - n.dot(mean);
    ss += e * e;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d u0 = es.eigenvectors().col(2);
  u0 = (u0 - u0.dot(n) * n).normalized();
  const Eigen::Vector3d v0 = n.cross(u0);
  // The bounding rectangle of least area over in-plane rotations (PCA alone is ill-defined for
  // square faces): 1-degree steps over 90 degrees.
  std::vector<Eigen::Vector2d> q2;
  q2.reserve(cand.inliers.size());
  for (int i : cand.inliers) {
    const Eigen::Vector3d q =
        Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]) - mean;
    q2.emplace_back(q.dot(u0), q.dot(v0));
  }
  double best = 1e300, best_a = 0;
  for (int step = 0; step < 90; ++step) {
    const double a = step * M_PI / 180.0, ca = std::cos(a), sa = std::sin(a);
    double a0 = 1e9, a1 = -1e9, b0 = 1e9, b1 = -1e9;
    for (const auto& q : q2) {
      const double x = ca * q.x() + sa * q.y(), y = -sa * q.x() + ca * q.y();
      a0 = std::min(a0, x);
      a1 = std::max(a1, x);
      b0 = std::min(b0, y);
      b1 = std::max(b1, y);
    }
    const double area = (a1 - a0) * (b1 - b0);
    if (area < best) {
      best = area;
      best_a = a;
    }
  }
  const Eigen::Vector3d u = (std::cos(best_a) * u0 + std::sin(best_a) * v0).normalized();
  const Eigen::Vector3d v = n.cross(u);
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (int i : cand.inliers) {
    const Eigen::Vector3d q =
        Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]) - mean;
    umin = std::min(umin, q.dot(u));
    umax = std::max(umax, q.dot(u));
    vmin = std::min(vmin, q.dot(v));
    vmax = std::max(vmax, q.dot(v));
  }
  const Eigen::Vector3d centre = mean + 0.5 * (umin + umax) * u + 0.5 * (vmin + vmax) * v;
  sdk::Primitive& p = cand.prim;
  p.kind = sdk::PrimitiveKind::Plane;
  p.point = {centre.x(), centre.y(), centre.z()};
  p.direction = {n.x(), n.y(), n.z()};
  p.u = {u.x(), u.y(), u.z()};
  p.v = {v.x(), v.y(), v.z()};
  p.half_u = 0.5 * (umax - umin);
  p.half_v = 0.5 * (vmax - vmin);
  p.inliers = static_cast<int>(cand.inliers.size());
  p.fit_rms = std::sqrt(ss / static_cast<double>(cand.inliers.size()));
}

void describe_cylinder(const sdk::PointCloud& c, const Eigen::VectorXf& coef, Candidate& cand) {
  Eigen::Vector3d a(coef[0], coef[1], coef[2]);
  Eigen::Vector3d dir = Eigen::Vector3d(coef[3], coef[4], coef[5]).normalized();
  const double r = std::fabs(coef[6]);
  double hmin = 1e9, hmax = -1e9, ss = 0, hsum = 0;
  for (int i : cand.inliers) {
    const Eigen::Vector3d q = Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]) - a;
    const double h = q.dot(dir);
    hsum += h;
    const double e = (q - h * dir).norm() - r;
    ss += e * e;
  }
  const double hmean = hsum / static_cast<double>(cand.inliers.size());
  a += hmean * dir;  // axis point level with the inliers' mean
  for (int i : cand.inliers) {
    const double h =
        (Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]) - a).dot(dir);
    hmin = std::min(hmin, h);
    hmax = std::max(hmax, h);
  }
  sdk::Primitive& p = cand.prim;
  p.kind = sdk::PrimitiveKind::Cylinder;
  p.point = {a.x(), a.y(), a.z()};
  p.direction = {dir.x(), dir.y(), dir.z()};
  p.radius = r;
  p.h_min = hmin;
  p.h_max = hmax;
  p.inliers = static_cast<int>(cand.inliers.size());
  p.fit_rms = std::sqrt(ss / static_cast<double>(cand.inliers.size()));
}

}  // namespace

void compute_normals(sdk::PointCloud& cloud, int k,
                     const std::optional<std::array<float, 3>>& viewpoint) {
  const std::size_t n = cloud.size();
  cloud.normal.assign(3 * n, 0.0f);
  if (n < 3) return;
  Cloud::Ptr xyz(new Cloud);
  xyz->resize(n);
  for (std::size_t i = 0; i < n; ++i)
    (*xyz)[i] = pcl::PointXYZ(cloud.xyz[3 * i], cloud.xyz[3 * i + 1], cloud.xyz[3 * i + 2]);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(xyz);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  ne.setSearchMethod(tree);
  ne.setKSearch(std::min<int>(k, static_cast<int>(n) - 1));
  const Eigen::Vector3d c = centroid_of(cloud);
  if (viewpoint) ne.setViewPoint((*viewpoint)[0], (*viewpoint)[1], (*viewpoint)[2]);
  Normals normals;
  ne.compute(normals);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3f nn(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
    if (!nn.allFinite() || nn.norm() < 1e-6f) nn = Eigen::Vector3f(0, 0, 1);
    nn.normalize();
    if (!viewpoint) {
      const Eigen::Vector3f p(cloud.xyz[3 * i], cloud.xyz[3 * i + 1], cloud.xyz[3 * i + 2]);
      if (nn.dot(p - c.cast<float>()) < 0) nn = -nn;
    }
    for (int j = 0; j < 3; ++j) cloud.normal[3 * i + j] = nn[j];
  }
}

bool fit_primitives(const sdk::PointCloud& in, const FitOptions& o, FitResult& out,
                    std::string& error) {
  out = FitResult{};
  // RANSAC's degenerate-sample messages are noise here; failures are reported by the caller.
  struct Quiet {
    pcl::console::VERBOSITY_LEVEL old = pcl::console::getVerbosityLevel();
    Quiet() { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); }
    ~Quiet() { pcl::console::setVerbosityLevel(old); }
  } quiet;
  if (in.size() < 30) {
    error = "fit: only " + std::to_string(in.size()) + " points (need at least 30)";
    return false;
  }
  // Downsample (keeps colours: the voxel grid averages every field).
  sdk::PointCloud& c = out.cloud;
  if (o.leaf > 0) {
    sdk::PclCloud::Ptr pc(new sdk::PclCloud);
    sdk::to_pcl(in, *pc);
    pcl::VoxelGrid<sdk::PclPoint> vg;
    vg.setInputCloud(pc);
    const float leaf = static_cast<float>(o.leaf);
    vg.setLeafSize(leaf, leaf, leaf);
    sdk::PclCloud down;
    vg.filter(down);
    c.frame_id = in.frame_id;
    c.viewpoints = in.viewpoints;
    sdk::from_pcl(down, c, false, in.has_colors(), false);
  } else {
    c = in;
  }
  compute_normals(c, 20, o.viewpoint);
  const std::size_t n = c.size();
  const int min_inliers = o.min_inliers > 0
                              ? o.min_inliers
                              : std::max(40, static_cast<int>(0.04 * static_cast<double>(n)));
  out.assignment.assign(n, -1);
  std::vector<int> remaining(n);
  for (std::size_t i = 0; i < n; ++i) remaining[i] = static_cast<int>(i);
  const Eigen::Vector3d ref =
      o.viewpoint ? Eigen::Vector3d((*o.viewpoint)[0], (*o.viewpoint)[1], (*o.viewpoint)[2])
                  : centroid_of(c);
  int planes = 0, cylinders = 0;
  while (static_cast<int>(out.primitives.size()) < o.max_primitives &&
         static_cast<int>(remaining.size()) >= min_inliers) {
    Cloud::Ptr xyz(new Cloud);
    Normals::Ptr nrm(new Normals);
    to_xyz_normals(c, remaining, *xyz, *nrm);
    std::optional<Candidate> plane, cyl;
    if (o.planes) {
      pcl::SACSegmentationFromNormals<pcl::PointXYZ, pcl::Normal> seg;
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_NORMAL_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setNormalDistanceWeight(o.normal_weight);
      seg.setDistanceThreshold(o.distance);
      seg.setMaxIterations(o.max_iterations);
      seg.setInputCloud(xyz);
      seg.setInputNormals(nrm);
      pcl::PointIndices inl;
      pcl::ModelCoefficients coef;
      seg.segment(inl, coef);
      if (static_cast<int>(inl.indices.size()) >= min_inliers && coef.values.size() == 4) {
        Candidate cand;
        for (int k : inl.indices) cand.inliers.push_back(remaining[static_cast<std::size_t>(k)]);
        describe_plane(
            c, Eigen::Vector4d(coef.values[0], coef.values[1], coef.values[2], coef.values[3]), ref,
            o.viewpoint.has_value(), cand);
        plane = cand;
      }
    }
    if (o.cylinders) {
      pcl::SACSegmentationFromNormals<pcl::PointXYZ, pcl::Normal> seg;
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_CYLINDER);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setNormalDistanceWeight(o.normal_weight);
      seg.setDistanceThreshold(o.distance);
      seg.setMaxIterations(o.max_iterations);
      seg.setRadiusLimits(o.min_radius, o.max_radius);
      seg.setInputCloud(xyz);
      seg.setInputNormals(nrm);
      pcl::PointIndices inl;
      pcl::ModelCoefficients coef;
      seg.segment(inl, coef);
      if (static_cast<int>(inl.indices.size()) >= min_inliers && coef.values.size() == 7) {
        const double r = std::fabs(coef.values[6]);
        if (r >= o.min_radius && r <= o.max_radius) {
          Candidate cand;
          for (int k : inl.indices) cand.inliers.push_back(remaining[static_cast<std::size_t>(k)]);
          Eigen::VectorXf cf(7);
          for (int k = 0; k < 7; ++k) cf[k] = coef.values[static_cast<std::size_t>(k)];
          describe_cylinder(c, cf, cand);
          cyl = cand;
        }
      }
    }
    Candidate* pick = nullptr;
    if (plane) pick = &*plane;
    if (cyl && (!plane || static_cast<double>(cyl->inliers.size()) >
                              o.cylinder_preference * static_cast<double>(plane->inliers.size())))
      pick = &*cyl;
    if (!pick) break;
    pick->prim.name = pick->prim.kind == sdk::PrimitiveKind::Plane
                          ? "plane" + std::to_string(planes++)
                          : "cylinder" + std::to_string(cylinders++);
    const int id = static_cast<int>(out.primitives.size());
    for (int i : pick->inliers) out.assignment[static_cast<std::size_t>(i)] = id;
    pick->prim.inlier_indices.assign(pick->inliers.begin(), pick->inliers.end());
    out.primitives.push_back(pick->prim);
    std::vector<int> rest;
    for (int i : remaining)
      if (out.assignment[static_cast<std::size_t>(i)] < 0) rest.push_back(i);
    remaining.swap(rest);
  }
  if (out.primitives.empty()) {
    error = "fit: no plane or cylinder with at least " + std::to_string(min_inliers) + " of " +
            std::to_string(n) + " points";
    return false;
  }
  return true;
}

}  // namespace tpsc::seq
