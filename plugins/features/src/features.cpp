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

namespace {

Eigen::Vector3d point(const sdk::PointCloud& c, std::size_t i) {
  return Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
}

// The support-removal RANSAC's draws (xorshift64, seeded from the options' seed).
class PlaneDraws {
 public:
  explicit PlaneDraws(std::uint64_t seed)
      : s_(0x2545F4914F6CDD1Dull ^ (seed * 0x9E3779B97F4A7C15ull)) {}
  std::uint64_t next() {
    s_ ^= s_ << 13;
    s_ ^= s_ >> 7;
    s_ ^= s_ << 17;
    return s_;
  }

 private:
  std::uint64_t s_;
};

// Removes support planes from a voxelized scene: `keep` marks what is left. A removed plane takes
// what lies behind it (away from the sensors) along.
class SupportRemoval {
 public:
  SupportRemoval(const sdk::PointCloud& down, double band) : down_(down), band_(band) {
    const std::size_t n = down.size();
    keep.assign(n, 1);
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(down.xyz[3 * i]) ||
          (down.has_normals() && !std::isfinite(down.normal[3 * i])))
        keep[i] = 0;
    if (!down.viewpoints.empty()) {
      for (const auto& v : down.viewpoints) vp_ += Eigen::Vector3d(v[0], v[1], v[2]);
      vp_ /= static_cast<double>(down.viewpoints.size());
    }
  }

  // Cuts the plane through p0 with normal nrm and everything behind it.
  void cut(const Eigen::Vector3d& p0, Eigen::Vector3d nrm) {
    if (nrm.dot(vp_ - p0) < 0) nrm = -nrm;
    for (std::size_t i = 0; i < keep.size(); ++i)
      if (keep[i] && nrm.dot(point(down_, i) - p0) < band_) keep[i] = 0;
  }

  // Cuts the "support" plane of `primitives`; false when there is none.
  bool cut_given(const sdk::PrimitiveSet* primitives) {
    if (!primitives) return false;
    for (const auto& pr : primitives->items)
      if (pr.kind == sdk::PrimitiveKind::Plane && pr.name == "support") {
        cut(Eigen::Vector3d(pr.point[0], pr.point[1], pr.point[2]),
            Eigen::Vector3d(pr.direction[0], pr.direction[1], pr.direction[2]).normalized());
        return true;
      }
    return false;
  }

  // Up to three planes (a table, the floor, a wall) found by RANSAC over every `stride`-th kept
  // point, each cut while it holds at least `need_points` (scaled by the stride).
  void cut_found(PlaneDraws& draws, std::size_t stride, double need_points) {
    for (int plane = 0; plane < 3; ++plane) {
      std::vector<std::size_t> live;
      for (std::size_t i = 0; i < keep.size(); i += stride)
        if (keep[i]) live.push_back(i);
      if (live.size() < 30) break;
      Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), nrm = Eigen::Vector3d::UnitZ();
      const std::size_t best = best_plane(draws, live, p0, nrm);
      if (static_cast<double>(best * stride) < need_points) break;
      cut_refit(live, p0, nrm);
    }
  }

  std::vector<char> keep;

 private:
  // 200 draws of three live points; the plane with the most live points in the band (with
  // agreeing normals when the scene has them): its point count, p0 and nrm.
  std::size_t best_plane(PlaneDraws& draws, const std::vector<std::size_t>& live,
                         Eigen::Vector3d& p0, Eigen::Vector3d& nrm) const {
    std::size_t best = 0;
    for (int it = 0; it < 200; ++it) {
      const std::size_t a = live[draws.next() % live.size()], b = live[draws.next() % live.size()],
                        c = live[draws.next() % live.size()];
      Eigen::Vector3d nn = (P(b) - P(a)).cross(P(c) - P(a));
      if (nn.norm() < 1e-9) continue;
      nn.normalize();
      std::size_t count = 0;
      for (std::size_t i : live) {
        if (std::fabs(nn.dot(P(i) - P(a))) >= band_) continue;
        if (down_.has_normals()) {
          const Eigen::Vector3d ni(down_.normal[3 * i], down_.normal[3 * i + 1],
                                   down_.normal[3 * i + 2]);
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
    return best;
  }

  // Least-squares refit over the band's inliers, then the cut.
  void cut_refit(const std::vector<std::size_t>& live, const Eigen::Vector3d& p0,
                 const Eigen::Vector3d& nrm) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::size_t m = 0;
    for (std::size_t i : live)
      if (std::fabs(nrm.dot(P(i) - p0)) < band_) {
        mean += P(i);
        ++m;
      }
    mean /= static_cast<double>(m);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t i : live)
      if (std::fabs(nrm.dot(P(i) - p0)) < band_) cov += (P(i) - mean) * (P(i) - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    cut(mean, es.eigenvectors().col(0).normalized());
  }

  Eigen::Vector3d P(std::size_t i) const { return point(down_, i); }

  const sdk::PointCloud& down_;
  double band_;
  Eigen::Vector3d vp_ = Eigen::Vector3d::Zero();
};

// The points of `c` that `keep` marks (normals and sensor indices along).
sdk::PointCloud kept_points(const sdk::PointCloud& c, const std::vector<char>& keep) {
  sdk::PointCloud out;
  out.viewpoints = c.viewpoints;
  const std::size_t n = c.size();
  const bool normals = c.has_normals(), sensors = c.sensor.size() == n;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) {
      out.xyz.insert(out.xyz.end(), &c.xyz[3 * i], &c.xyz[3 * i + 3]);
      if (normals) out.normal.insert(out.normal.end(), &c.normal[3 * i], &c.normal[3 * i + 3]);
      if (sensors) out.sensor.push_back(c.sensor[i]);
    }
  return out;
}

// Euclidean clusters of `fgc` of a size the model could leave visible, at most max_clusters.
std::vector<pcl::PointIndices> model_sized_clusters(const CloudN::Ptr& fgc, const Options& o,
                                                    int model_points, double model_diameter) {
  pcl::search::KdTree<PointN>::Ptr tree(new pcl::search::KdTree<PointN>);
  tree->setInputCloud(fgc);
  pcl::EuclideanClusterExtraction<PointN> ec;
  ec.setClusterTolerance(o.cluster_tolerance > 0 ? o.cluster_tolerance : 2.0 * o.leaf);
  ec.setMinClusterSize(std::max(10, model_points / 50));
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(fgc);
  std::vector<pcl::PointIndices> all;
  ec.extract(all);
  const double max_extent = o.max_cluster_extent * model_diameter;
  std::vector<pcl::PointIndices> clusters;
  for (auto& c : all) {
    if (static_cast<int>(clusters.size()) >= o.max_clusters) break;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
    for (int i : c.indices) {
      lo = lo.cwiseMin((*fgc)[i].getVector3fMap());
      hi = hi.cwiseMax((*fgc)[i].getVector3fMap());
    }
    if (static_cast<double>((hi - lo).norm()) > max_extent) continue;
    clusters.push_back(std::move(c));
  }
  return clusters;
}

// FPFH of the clusters' points, cluster after cluster (the whole foreground as the search
// surface).
FpfhCloud cluster_features(const CloudN::Ptr& fgc, const std::vector<pcl::PointIndices>& clusters,
                           const Options& o) {
  pcl::IndicesPtr sel(new pcl::Indices);
  for (const auto& c : clusters) sel->insert(sel->end(), c.indices.begin(), c.indices.end());
  FpfhCloud feats;
  pcl::FPFHEstimationOMP<PointN, PointN, Fpfh> est;
  est.setNumberOfThreads(static_cast<unsigned>(o.threads));
  est.setInputCloud(fgc);
  est.setIndices(sel);
  est.setInputNormals(fgc);
  est.setSearchMethod(pcl::search::KdTree<PointN>::Ptr(new pcl::search::KdTree<PointN>));
  est.setRadiusSearch(feature_radius(o));
  est.compute(feats);
  return feats;
}

// The distinctive points of one cluster with their features (`feats` from `offset` on).
void distinctive_points(const CloudN& fgc, const std::vector<int>& idx, const FpfhCloud& feats,
                        std::size_t offset, double distinct_share, CloudN& points,
                        FpfhCloud& features) {
  FpfhCloud part;
  std::vector<char> valid(idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    part.push_back(feats[offset + k]);
    valid[k] = finite_feature(feats[offset + k]);
  }
  const std::vector<float> d = distinctiveness(part, valid);
  const float thr = keep_threshold(d, distinct_share);
  for (std::size_t k = 0; k < idx.size(); ++k) {
    if (!valid[k] || d[k] < thr) continue;
    points.push_back(fgc[idx[k]]);
    features.push_back(part[k]);
  }
}

using Prerejective = pcl::SampleConsensusPrerejective<PointN, PointN, Fpfh>;

void configure_alignment(Prerejective& align, const CloudN::Ptr& model,
                         const FpfhCloud::Ptr& model_fpfh, const Options& o) {
  align.setInputTarget(model);
  align.setTargetFeatures(model_fpfh);
  align.setMaximumIterations(o.max_iterations);
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(o.correspondences);
  align.setSimilarityThreshold(static_cast<float>(o.similarity));
  align.setMaxCorrespondenceDistance(o.max_correspondence > 0 ? o.max_correspondence
                                                              : 1.5 * o.leaf);
  align.setInlierFraction(static_cast<float>(o.inlier_fraction));
}

// The converged runs of the prerejective RANSAC on cluster `ci` (source already set).
void align_cluster(Prerejective& align, std::size_t source_points, int ci, const Options& o,
                   std::vector<Candidate>& out) {
  for (int run = 0; run < o.restarts; ++run) {
    std::srand(mix_seed(o.seed, ci, run));
    CloudN aligned;
    align.align(aligned);
    if (!align.hasConverged()) continue;
    const Eigen::Matrix4f model_from_scene = align.getFinalTransformation();
    Candidate c;
    c.world_from_object = to_pose(model_from_scene.inverse());
    c.inlier_fraction =
        static_cast<double>(align.getInliers().size()) / static_cast<double>(source_points);
    c.mse = align.getFitnessScore(static_cast<double>(align.getMaxCorrespondenceDistance()));
    c.cluster = ci;
    c.cue = "fpfh";
    out.push_back(c);
  }
}

// What is left of `down` without its support planes: the "support" primitive, else up to three
// large planes.
std::vector<char> support_free(const sdk::PointCloud& down, const sdk::PrimitiveSet* primitives,
                               const Options& o, int model_points) {
  SupportRemoval removal(down, o.support_distance > 0 ? o.support_distance : 1.5 * o.leaf);
  if (!o.remove_support || removal.cut_given(primitives)) return std::move(removal.keep);
  // A support is a plane larger than the model could show: 5 % of the scene and 3 model surfaces
  // at least.
  const std::size_t n = down.size();
  PlaneDraws draws(o.seed);
  removal.cut_found(
      draws, std::max<std::size_t>(1, n / 4000),
      std::max(0.05 * static_cast<double>(n), 3.0 * static_cast<double>(model_points)));
  return std::move(removal.keep);
}

}  // namespace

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

  // 2. Support planes: the "support" primitive, else large planes (deterministic RANSAC).
  t0 = std::chrono::steady_clock::now();
  sdk::PointCloud fg = kept_points(down, support_free(down, primitives, opt_, model_points()));
  timing_.segment_ms = ms_since(t0);

  // 3. Normals of what is left (the scene's own when it has them).
  t0 = std::chrono::steady_clock::now();
  if (!down.has_normals() && !fg.empty()) {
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
  const std::vector<pcl::PointIndices> clusters =
      model_sized_clusters(fgc, opt_, model_points(), impl_->diameter);
  timing_.clusters = static_cast<int>(clusters.size());
  timing_.segment_ms += ms_since(t0);
  if (clusters.empty()) return out;

  // 5. FPFH of the clusters' points.
  t0 = std::chrono::steady_clock::now();
  const FpfhCloud feats = cluster_features(fgc, clusters, opt_);
  timing_.features_ms = ms_since(t0);

  // 6. Prerejective RANSAC per cluster: cluster points -> model.
  t0 = std::chrono::steady_clock::now();
  Prerejective align;
  configure_alignment(align, impl_->model, impl_->model_fpfh, opt_);
  std::size_t offset = 0;
  for (std::size_t ci = 0; ci < clusters.size(); ++ci) {
    const auto& idx = clusters[ci].indices;
    CloudN::Ptr src(new CloudN);
    FpfhCloud::Ptr src_f(new FpfhCloud);
    distinctive_points(*fgc, idx, feats, offset, opt_.distinct_share, *src, *src_f);
    offset += idx.size();
    if (src->size() < 10) continue;
    align.setInputSource(src);
    align.setSourceFeatures(src_f);
    align_cluster(align, src->size(), static_cast<int>(ci), opt_, out);
  }
  timing_.match_ms = ms_since(t0);
  return out;
}

}  // namespace tpsc::features
