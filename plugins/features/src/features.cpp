// Local-feature candidates (features.h): voxel grid, normals, support removal, clusters, then
// FPFH + SampleConsensusPrerejective per cluster.
#include "tpsc/features/features.h"

#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "tpsc/preprocess/preprocess.h"

namespace tpsc::features {

namespace {

using PointN = pcl::PointNormal;
using CloudN = pcl::PointCloud<PointN>;
using Fpfh = pcl::FPFHSignature33;
using FpfhCloud = pcl::PointCloud<Fpfh>;

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("tpsc.pose_detector.features: " + what);
}

CloudN::Ptr to_pcl(const sdk::PointCloud& c) {
  CloudN::Ptr out(new CloudN);
  out->resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    PointN& p = (*out)[i];
    p.x = c.xyz[3 * i];
    p.y = c.xyz[3 * i + 1];
    p.z = c.xyz[3 * i + 2];
    p.normal_x = c.normal[3 * i];
    p.normal_y = c.normal[3 * i + 1];
    p.normal_z = c.normal[3 * i + 2];
    p.curvature = 0.0f;
  }
  out->width = static_cast<std::uint32_t>(out->size());
  out->height = 1;
  return out;
}

bool finite_feature(const Fpfh& f) {
  float sum = 0.0f;
  for (float v : f.histogram) {
    if (!std::isfinite(v)) return false;
    sum += v;
  }
  return sum > 0.0f;
}

// Distance of each feature from the cloud's mean histogram: flat surface patches all look alike
// and lie near the mean; edges and corners lie far from it.
std::vector<float> distinctiveness(const FpfhCloud& f, const std::vector<char>& valid) {
  Eigen::Matrix<double, 33, 1> mean = Eigen::Matrix<double, 33, 1>::Zero();
  std::size_t m = 0;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (valid[i]) {
      for (int k = 0; k < 33; ++k) mean[k] += f[i].histogram[k];
      ++m;
    }
  if (m) mean /= static_cast<double>(m);
  std::vector<float> d(f.size(), -1.0f);
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!valid[i]) continue;
    double s = 0;
    for (int k = 0; k < 33; ++k) s += (f[i].histogram[k] - mean[k]) * (f[i].histogram[k] - mean[k]);
    d[i] = static_cast<float>(std::sqrt(s));
  }
  return d;
}

// The value of `d` (its valid entries) below which the `keep` share of the largest lies.
float keep_threshold(std::vector<float> d, double keep) {
  d.erase(std::remove_if(d.begin(), d.end(), [](float v) { return v < 0; }), d.end());
  if (d.empty() || keep >= 1.0) return -0.5f;
  const auto k = static_cast<std::size_t>((1.0 - keep) * static_cast<double>(d.size()));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
  return d[k];
}

sdk::Pose to_pose(const Eigen::Matrix4f& m) {
  const Eigen::Matrix3d R = m.block<3, 3>(0, 0).cast<double>();
  Eigen::Quaterniond q(R);
  q.normalize();
  sdk::Pose p;
  p.t = {static_cast<double>(m(0, 3)), static_cast<double>(m(1, 3)), static_cast<double>(m(2, 3))};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

// Seeds for std::rand, which SampleConsensusPrerejective draws from: one per (seed, cluster, run).
unsigned mix_seed(std::uint64_t seed, int cluster, int run) {
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull +
                    static_cast<std::uint64_t>(cluster) * 0xBF58476D1CE4E5B9ull +
                    static_cast<std::uint64_t>(run) * 0x94D049BB133111EBull + 1;
  x ^= x >> 31;
  x *= 0xD6E8FEB86659FD93ull;
  x ^= x >> 32;
  return static_cast<unsigned>(x & 0x7FFFFFFFu);
}

}  // namespace

void validate(const Options& o) {
  need(std::isfinite(o.leaf) && o.leaf >= 1e-4 && o.leaf <= 0.2,
       "leaf must lie in [0.0001, 0.2] m");
  need(o.normal_radius == 0 || (o.normal_radius >= o.leaf && o.normal_radius <= 1.0),
       "normal_radius must be 0 (auto) or in [leaf, 1] m");
  need(o.feature_radius == 0 || (o.feature_radius > o.leaf && o.feature_radius <= 1.0),
       "feature_radius must be 0 (auto) or in (leaf, 1] m");
  need(o.max_iterations >= 1 && o.max_iterations <= 10000000, "max_iterations must be >= 1");
  need(o.correspondences >= 1 && o.correspondences <= 50, "correspondences must lie in [1, 50]");
  need(o.similarity >= 0.0 && o.similarity < 1.0, "similarity must lie in [0, 1)");
  need(o.inlier_fraction > 0.0 && o.inlier_fraction <= 1.0, "inlier_fraction must lie in (0, 1]");
  need(o.max_correspondence >= 0 && o.max_correspondence <= 1.0,
       "max_correspondence must be 0 (auto) or in (0, 1] m");
  need(o.restarts >= 1 && o.restarts <= 100, "restarts must lie in [1, 100]");
  need(o.support_distance >= 0 && o.support_distance <= 0.2,
       "support_distance must lie in [0, 0.2] m");
  need(o.cluster_tolerance >= 0 && o.cluster_tolerance <= 0.5,
       "cluster_tolerance must lie in [0, 0.5] m");
  need(o.max_cluster_extent >= 1.0, "max_cluster_extent must be >= 1 (model diameters)");
  need(o.max_clusters >= 1, "max_clusters must be >= 1");
  need(o.threads >= 0, "threads must be >= 0");
}

struct Matcher::Impl {
  CloudN::Ptr model;
  FpfhCloud::Ptr model_fpfh;
  double diameter = 0.0;
  pre::VoxelWorkspace ws;
  sdk::PointCloud down;
};

Matcher::Matcher(Options o) : opt_(o), impl_(std::make_unique<Impl>()) { validate(opt_); }
Matcher::~Matcher() = default;

bool Matcher::has_model() const { return impl_->model && !impl_->model->empty(); }
int Matcher::model_points() const {
  return impl_->model ? static_cast<int>(impl_->model->size()) : 0;
}
double Matcher::model_diameter() const { return impl_->diameter; }

namespace {

double normal_radius(const Options& o) {
  return o.normal_radius > 0 ? o.normal_radius : 2.0 * o.leaf;
}
double feature_radius(const Options& o) {
  return o.feature_radius > 0 ? o.feature_radius : 5.0 * o.leaf;
}

FpfhCloud::Ptr fpfh(const CloudN::Ptr& cloud, const Options& o) {
  pcl::FPFHEstimationOMP<PointN, PointN, Fpfh> est;
  est.setNumberOfThreads(static_cast<unsigned>(o.threads));
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setSearchMethod(pcl::search::KdTree<PointN>::Ptr(new pcl::search::KdTree<PointN>));
  est.setRadiusSearch(feature_radius(o));
  FpfhCloud::Ptr out(new FpfhCloud);
  est.compute(*out);
  return out;
}

}  // namespace

void Matcher::set_model(const sdk::ObjectModel& model) {
  if (model.surface.empty())
    throw std::invalid_argument("tpsc.pose_detector.features: model '" + model.name +
                                "' has no surface points");
  sdk::PointCloud surface = model.surface;
  surface.sensor.clear();
  surface.viewpoints.clear();
  sdk::PointCloud down;
  pre::voxel_grid(surface, static_cast<float>(opt_.leaf), down);
  if (!down.has_normals()) {
    pre::NormalOptions no;
    no.radius = static_cast<float>(normal_radius(opt_));
    no.threads = opt_.threads;
    down.viewpoints.clear();
    pre::normals_grid(down, no);
    // Outward: away from the centroid.
    double c[3] = {0, 0, 0};
    for (std::size_t i = 0; i < down.size(); ++i)
      for (int k = 0; k < 3; ++k) c[k] += down.xyz[3 * i + k] / static_cast<double>(down.size());
    for (std::size_t i = 0; i < down.size(); ++i) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += (down.xyz[3 * i + k] - c[k]) * down.normal[3 * i + k];
      if (d < 0)
        for (int k = 0; k < 3; ++k) down.normal[3 * i + k] = -down.normal[3 * i + k];
    }
  }
  if (down.size() < 4)
    throw std::invalid_argument("tpsc.pose_detector.features: model '" + model.name +
                                "' has fewer than 4 points at leaf " + std::to_string(opt_.leaf));
  impl_->model = to_pcl(down);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const auto& p : *impl_->model) {
    lo = lo.cwiseMin(p.getVector3fMap());
    hi = hi.cwiseMax(p.getVector3fMap());
  }
  impl_->diameter = static_cast<double>((hi - lo).norm());
  impl_->model_fpfh.reset();
  impl_->model_fpfh = fpfh(impl_->model, opt_);
  // Only distinctive model points can be matched: the others' features are moved far away.
  std::vector<char> valid(impl_->model_fpfh->size());
  for (std::size_t i = 0; i < valid.size(); ++i) valid[i] = finite_feature((*impl_->model_fpfh)[i]);
  const std::vector<float> d = distinctiveness(*impl_->model_fpfh, valid);
  const float thr = keep_threshold(d, opt_.distinct_share);
  for (std::size_t i = 0; i < valid.size(); ++i)
    if (!valid[i] || d[i] < thr)
      for (float& v : (*impl_->model_fpfh)[i].histogram) v = 1e6f;
}

std::vector<Candidate> Matcher::candidates(const sdk::PointCloud& scene,
                                           const sdk::PrimitiveSet* primitives,
                                           sdk::PointCloud* prepared) {
  if (!has_model())
    throw std::runtime_error("tpsc.pose_detector.features: detect() before set_model()");
  timing_ = Timing{};
  std::vector<Candidate> out;
  if (prepared) *prepared = sdk::PointCloud{};
  if (scene.empty()) return out;

  // 1. Voxel grid.
  auto t0 = std::chrono::steady_clock::now();
  sdk::PointCloud& down = impl_->down;
  pre::voxel_grid(scene, static_cast<float>(opt_.leaf), down, impl_->ws);
  timing_.downsample_ms = ms_since(t0);
  timing_.scene_points = static_cast<int>(down.size());
  if (prepared) *prepared = down;
  if (down.size() < 4) return out;

  // 2. Support planes: the "support" primitive, else large planes (deterministic RANSAC), each
  // removed with what lies behind it (away from the sensors).
  t0 = std::chrono::steady_clock::now();
  const std::size_t n = down.size();
  const bool normals_in = down.has_normals();
  std::vector<char> keep(n, 1);
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(down.xyz[3 * i]) || (normals_in && !std::isfinite(down.normal[3 * i])))
      keep[i] = 0;
  auto P = [&down](std::size_t i) {
    return Eigen::Vector3d(down.xyz[3 * i], down.xyz[3 * i + 1], down.xyz[3 * i + 2]);
  };
  Eigen::Vector3d vp(0, 0, 0);
  if (!down.viewpoints.empty()) {
    for (const auto& v : down.viewpoints) vp += Eigen::Vector3d(v[0], v[1], v[2]);
    vp /= static_cast<double>(down.viewpoints.size());
  }
  const double band = opt_.support_distance > 0 ? opt_.support_distance : 1.5 * opt_.leaf;
  auto cut = [&](Eigen::Vector3d p0, Eigen::Vector3d nrm) {
    if (nrm.dot(vp - p0) < 0) nrm = -nrm;
    for (std::size_t i = 0; i < n; ++i)
      if (keep[i] && nrm.dot(P(i) - p0) < band) keep[i] = 0;
  };
  if (opt_.remove_support) {
    bool given = false;
    if (primitives)
      for (const auto& pr : primitives->items)
        if (pr.kind == sdk::PrimitiveKind::Plane && pr.name == "support") {
          cut(Eigen::Vector3d(pr.point[0], pr.point[1], pr.point[2]),
              Eigen::Vector3d(pr.direction[0], pr.direction[1], pr.direction[2]).normalized());
          given = true;
          break;
        }
    std::uint64_t s = 0x2545F4914F6CDD1Dull ^ (opt_.seed * 0x9E3779B97F4A7C15ull);
    auto next = [&s]() {
      s ^= s << 13;
      s ^= s >> 7;
      s ^= s << 17;
      return s;
    };
    // A support is a plane larger than the model could show: 5 % of the scene and 3 model
    // surfaces at least; up to three (a table, the floor, a wall).
    const std::size_t stride = std::max<std::size_t>(1, n / 4000);
    const double need_points =
        std::max(0.05 * static_cast<double>(n), 3.0 * static_cast<double>(model_points()));
    for (int plane = 0; plane < 3 && !given; ++plane) {
      std::vector<std::size_t> live;
      for (std::size_t i = 0; i < n; i += stride)
        if (keep[i]) live.push_back(i);
      if (live.size() < 30) break;
      std::size_t best = 0;
      Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), nrm = Eigen::Vector3d::UnitZ();
      for (int it = 0; it < 200; ++it) {
        const std::size_t a = live[next() % live.size()], b = live[next() % live.size()],
                          c = live[next() % live.size()];
        Eigen::Vector3d nn = (P(b) - P(a)).cross(P(c) - P(a));
        if (nn.norm() < 1e-9) continue;
        nn.normalize();
        std::size_t count = 0;
        for (std::size_t i : live) {
          if (std::fabs(nn.dot(P(i) - P(a))) >= band) continue;
          if (normals_in) {
            const Eigen::Vector3d ni(down.normal[3 * i], down.normal[3 * i + 1],
                                     down.normal[3 * i + 2]);
            if (std::fabs(ni.dot(nn)) < 0.8) continue;
          }
          ++count;
        }
        if (count > best) {
          best = count;
          p0 = P(a);
          nrm = nn;
        }
      }
      if (static_cast<double>(best * stride) < need_points) break;
      // Least-squares refit over the band's inliers.
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      std::size_t m = 0;
      for (std::size_t i : live)
        if (std::fabs(nrm.dot(P(i) - p0)) < band) {
          mean += P(i);
          ++m;
        }
      mean /= static_cast<double>(m);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t i : live)
        if (std::fabs(nrm.dot(P(i) - p0)) < band) cov += (P(i) - mean) * (P(i) - mean).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      cut(mean, es.eigenvectors().col(0).normalized());
    }
  }
  sdk::PointCloud fg;
  fg.viewpoints = down.viewpoints;
  const bool sensors = down.sensor.size() == n;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) {
      fg.xyz.insert(fg.xyz.end(), &down.xyz[3 * i], &down.xyz[3 * i + 3]);
      if (normals_in)
        fg.normal.insert(fg.normal.end(), &down.normal[3 * i], &down.normal[3 * i + 3]);
      if (sensors) fg.sensor.push_back(down.sensor[i]);
    }
  timing_.segment_ms = ms_since(t0);

  // 3. Normals of what is left (the scene's own when it has them).
  t0 = std::chrono::steady_clock::now();
  if (!normals_in && !fg.empty()) {
    pre::NormalOptions no;
    no.radius = static_cast<float>(normal_radius(opt_));
    no.threads = opt_.threads;
    pre::normals_grid(fg, no);
  }
  timing_.normals_ms = ms_since(t0);
  timing_.foreground_points = static_cast<int>(fg.size());
  if (fg.size() < 4) return out;
  t0 = std::chrono::steady_clock::now();
  CloudN::Ptr fgc = to_pcl(fg);

  // 4. Clusters of a size the model could leave visible.
  std::vector<pcl::PointIndices> clusters;
  {
    pcl::search::KdTree<PointN>::Ptr tree(new pcl::search::KdTree<PointN>);
    tree->setInputCloud(fgc);
    pcl::EuclideanClusterExtraction<PointN> ec;
    ec.setClusterTolerance(opt_.cluster_tolerance > 0 ? opt_.cluster_tolerance : 2.0 * opt_.leaf);
    ec.setMinClusterSize(std::max(10, model_points() / 50));
    ec.setMaxClusterSize(std::numeric_limits<int>::max());
    ec.setSearchMethod(tree);
    ec.setInputCloud(fgc);
    std::vector<pcl::PointIndices> all;
    ec.extract(all);
    const double max_extent = opt_.max_cluster_extent * impl_->diameter;
    for (auto& c : all) {
      if (static_cast<int>(clusters.size()) >= opt_.max_clusters) break;
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
      for (int i : c.indices) {
        lo = lo.cwiseMin((*fgc)[i].getVector3fMap());
        hi = hi.cwiseMax((*fgc)[i].getVector3fMap());
      }
      if (static_cast<double>((hi - lo).norm()) > max_extent) continue;
      clusters.push_back(std::move(c));
    }
  }
  timing_.clusters = static_cast<int>(clusters.size());
  timing_.segment_ms += ms_since(t0);
  if (clusters.empty()) return out;

  // 5. FPFH of the clusters' points (the whole foreground as the search surface).
  t0 = std::chrono::steady_clock::now();
  pcl::IndicesPtr sel(new pcl::Indices);
  for (const auto& c : clusters) sel->insert(sel->end(), c.indices.begin(), c.indices.end());
  FpfhCloud feats;
  {
    pcl::FPFHEstimationOMP<PointN, PointN, Fpfh> est;
    est.setNumberOfThreads(static_cast<unsigned>(opt_.threads));
    est.setInputCloud(fgc);
    est.setIndices(sel);
    est.setInputNormals(fgc);
    est.setSearchMethod(pcl::search::KdTree<PointN>::Ptr(new pcl::search::KdTree<PointN>));
    est.setRadiusSearch(feature_radius(opt_));
    est.compute(feats);
  }
  timing_.features_ms = ms_since(t0);

  // 6. Prerejective RANSAC per cluster: cluster points -> model.
  t0 = std::chrono::steady_clock::now();
  pcl::SampleConsensusPrerejective<PointN, PointN, Fpfh> align;
  align.setInputTarget(impl_->model);
  align.setTargetFeatures(impl_->model_fpfh);
  align.setMaximumIterations(opt_.max_iterations);
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(opt_.correspondences);
  align.setSimilarityThreshold(static_cast<float>(opt_.similarity));
  align.setMaxCorrespondenceDistance(opt_.max_correspondence > 0 ? opt_.max_correspondence
                                                                 : 1.5 * opt_.leaf);
  align.setInlierFraction(static_cast<float>(opt_.inlier_fraction));
  std::size_t offset = 0;
  for (std::size_t ci = 0; ci < clusters.size(); ++ci) {
    const auto& idx = clusters[ci].indices;
    CloudN::Ptr src(new CloudN);
    FpfhCloud::Ptr src_f(new FpfhCloud);
    FpfhCloud part;
    std::vector<char> valid(idx.size());
    for (std::size_t k = 0; k < idx.size(); ++k) {
      part.push_back(feats[offset + k]);
      valid[k] = finite_feature(feats[offset + k]);
    }
    const std::vector<float> d = distinctiveness(part, valid);
    const float thr = keep_threshold(d, opt_.distinct_share);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      if (!valid[k] || d[k] < thr) continue;
      src->push_back((*fgc)[idx[k]]);
      src_f->push_back(part[k]);
    }
    offset += idx.size();
    if (src->size() < 10) continue;
    align.setInputSource(src);
    align.setSourceFeatures(src_f);
    for (int run = 0; run < opt_.restarts; ++run) {
      std::srand(mix_seed(opt_.seed, static_cast<int>(ci), run));
      CloudN aligned;
      align.align(aligned);
      if (!align.hasConverged()) continue;
      const Eigen::Matrix4f model_from_scene = align.getFinalTransformation();
      Candidate c;
      c.world_from_object = to_pose(model_from_scene.inverse());
      c.inlier_fraction =
          static_cast<double>(align.getInliers().size()) / static_cast<double>(src->size());
      c.mse = align.getFitnessScore(static_cast<double>(align.getMaxCorrespondenceDistance()));
      c.cluster = static_cast<int>(ci);
      c.cue = "fpfh";
      out.push_back(c);
    }
  }
  timing_.match_ms = ms_since(t0);
  return out;
}

}  // namespace tpsc::features
