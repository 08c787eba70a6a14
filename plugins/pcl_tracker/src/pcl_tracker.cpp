#include "tpsc/pcl_tracker/pcl_tracker.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/search/kdtree.h>
#include <pcl/search/octree.h>
#include <pcl/tracking/approx_nearest_pair_point_cloud_coherence.h>
#include <pcl/tracking/distance_coherence.h>
#include <pcl/tracking/hsv_color_coherence.h>
#include <pcl/tracking/kld_adaptive_particle_filter_omp.h>
#include <pcl/tracking/normal_coherence.h>
#include <pcl/tracking/tracking.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

#include "tpsc/sdk/pcl_interop.h"

namespace tpsc::pcltrack {

using PointT = sdk::PclPoint;  // pcl::PointXYZRGBNormal
using CloudT = pcl::PointCloud<PointT>;
using ParticleT = pcl::tracking::ParticleXYZRPY;
using TrackerT = pcl::tracking::KLDAdaptiveParticleFilterOMPTracker<PointT, ParticleT>;

struct Tracker::Impl {
  Options o;
  std::shared_ptr<TrackerT> tracker;
  CloudT::Ptr reference;
  bool initialized = false;
};

Tracker::Tracker(const Options& o) : impl_(std::make_unique<Impl>()) {
  impl_->o = o;
  auto t = std::make_shared<TrackerT>(static_cast<unsigned int>(std::max(1, o.threads)));
  ParticleT bin;
  bin.x = static_cast<float>(o.bin_size[0]);
  bin.y = static_cast<float>(o.bin_size[1]);
  bin.z = static_cast<float>(o.bin_size[2]);
  bin.roll = static_cast<float>(o.bin_size[3]);
  bin.pitch = static_cast<float>(o.bin_size[4]);
  bin.yaw = static_cast<float>(o.bin_size[5]);
  t->setMaximumParticleNum(static_cast<unsigned int>(o.max_particles));
  t->setDelta(o.delta);
  t->setEpsilon(o.epsilon);
  t->setBinSize(bin);
  t->setStepNoiseCovariance(
      std::vector<double>(o.step_covariance.begin(), o.step_covariance.end()));
  t->setInitialNoiseCovariance(
      std::vector<double>(o.initial_noise_covariance.begin(), o.initial_noise_covariance.end()));
  t->setInitialNoiseMean(
      std::vector<double>(o.initial_noise_mean.begin(), o.initial_noise_mean.end()));
  t->setIterationNum(o.iterations);
  t->setParticleNum(o.particles);
  t->setResampleLikelihoodThr(o.resample_likelihood_thr);
  t->setUseNormal(o.use_normal);

  // The tutorial's coherence: nearest pairs within a distance, scored by distance (and HSV).
  auto coherence = std::make_shared<pcl::tracking::ApproxNearestPairPointCloudCoherence<PointT>>();
  auto dist = std::make_shared<pcl::tracking::DistanceCoherence<PointT>>();
  dist->setWeight(o.distance_weight);
  coherence->addPointCoherence(dist);
  if (o.hsv_weight > 0) {
    auto hsv = std::make_shared<pcl::tracking::HSVColorCoherence<PointT>>();
    hsv->setWeight(o.hsv_weight);
    coherence->addPointCoherence(hsv);
  }
  if (o.use_normal) {
    auto nc = std::make_shared<pcl::tracking::NormalCoherence<PointT>>();
    coherence->addPointCoherence(nc);
  }
  if (o.search == "kdtree") {
    coherence->setSearchMethod(std::make_shared<pcl::search::KdTree<PointT>>(false));
  } else {
    coherence->setSearchMethod(std::make_shared<pcl::search::Octree<PointT>>(o.octree_resolution));
  }
  coherence->setMaximumDistance(o.coherence_distance);
  t->setCloudCoherence(coherence);
  impl_->tracker = t;
}

Tracker::~Tracker() = default;

void Tracker::set_reference(const sdk::PointCloud& surface) {
  CloudT::Ptr ref(new CloudT);
  sdk::to_pcl(surface, *ref);
  if (impl_->o.reference_leaf > 0) {
    pcl::VoxelGrid<PointT> vg;
    vg.setInputCloud(ref);
    const float l = static_cast<float>(impl_->o.reference_leaf);
    vg.setLeafSize(l, l, l);
    CloudT::Ptr down(new CloudT);
    vg.filter(*down);
    ref = down;
  }
  if (ref->empty()) throw std::runtime_error("pcl_tracker: the model's surface sample is empty");
  impl_->reference = ref;
  impl_->tracker->setReferenceCloud(ref);
}

void Tracker::initialize(const sdk::Pose& p) {
  Eigen::Affine3f T = Eigen::Affine3f::Identity();
  T.linear() = Eigen::Quaternionf(static_cast<float>(p.q[3]), static_cast<float>(p.q[0]),
                                  static_cast<float>(p.q[1]), static_cast<float>(p.q[2]))
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3f(static_cast<float>(p.t[0]), static_cast<float>(p.t[1]),
                                    static_cast<float>(p.t[2]));
  impl_->tracker->resetTracking();
  impl_->tracker->setTrans(T);
  impl_->initialized = true;
}

bool Tracker::initialized() const { return impl_->initialized; }
std::size_t Tracker::reference_size() const {
  return impl_->reference ? impl_->reference->size() : 0;
}

Result Tracker::track(const sdk::PointCloud& scene) {
  if (!impl_->reference) throw std::runtime_error("pcl_tracker: no reference cloud (model)");
  CloudT::Ptr in(new CloudT);
  sdk::to_pcl(scene, *in);
  if (!impl_->o.use_normal) {
    for (auto& p : *in) p.normal_x = p.normal_y = p.normal_z = 0.0f;  // keep the cloud dense
  }
  Result r;
  auto& t = *impl_->tracker;
  if (!in->empty()) {
    t.setInputCloud(in);
    t.compute();
  }
  const ParticleT s = t.getResult();
  const Eigen::Affine3f T = t.toEigenMatrix(s);
  Eigen::Quaternionf q(T.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  r.world_from_object.t = {T.translation().x(), T.translation().y(), T.translation().z()};
  r.world_from_object.q = {q.x(), q.y(), q.z(), q.w()};
  const auto particles = t.getParticles();
  if (particles) {
    r.particles = static_cast<int>(particles->size());
    double sw = 0, sw2 = 0, best = 0;
    for (const auto& p : *particles) {
      sw += p.weight;
      sw2 += static_cast<double>(p.weight) * p.weight;
      best = std::max(best, static_cast<double>(p.weight));
    }
    r.effective_sample_size = sw2 > 0 ? sw * sw / sw2 : 0.0;
    r.best_weight = sw > 0 ? best / sw : 0.0;
  }
  return r;
}

}  // namespace tpsc::pcltrack
