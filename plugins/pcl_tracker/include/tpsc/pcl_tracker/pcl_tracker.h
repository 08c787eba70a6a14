// PCL's KLD-adaptive particle filter tracker (pcl::tracking::KLDAdaptiveParticleFilterOMPTracker
// over ParticleXYZRPY, set up as in PCL's tracking tutorial) behind a PCL-free interface: the peer
// that `tpsc.filter.pcl_tracker` puts in place of `tpsc.filter.particle` for side-by-side comparisons.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "tpsc/sdk/types.h"

namespace tpsc::pcltrack {

struct Options {
  int particles = 600;       // initial particle count (PCL: setParticleNum)
  int max_particles = 1000;  // KLD upper bound (setMaximumParticleNum)
  // Variances per frame of x y z [m^2] roll pitch yaw [rad^2] (setStepNoiseCovariance).
  std::array<double, 6> step_covariance{0.015 * 0.015,      0.015 * 0.015,      0.015 * 0.015,
                                        40 * 0.015 * 0.015, 40 * 0.015 * 0.015, 40 * 0.015 * 0.015};
  std::array<double, 6> initial_noise_covariance{1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5};
  std::array<double, 6> initial_noise_mean{0, 0, 0, 0, 0, 0};
  std::array<double, 6> bin_size{0.1, 0.1, 0.1, 0.1, 0.1, 0.1};  // KLD bins (setBinSize)
  double epsilon = 0.2;                                          // KLD error bound
  double delta = 0.99;                                           // KLD confidence
  double coherence_distance = 0.01;  // ApproxNearestPairPointCloudCoherence max distance [m]
  double distance_weight = 1.0;      // DistanceCoherence weight
  double hsv_weight = 0.0;           // HSVColorCoherence weight (0: no colour term)
  bool use_normal = false;           // PCL's normal-based occlusion handling
  std::string search = "octree";     // octree | kdtree
  double octree_resolution = 0.01;
  int threads = 2;
  int iterations = 1;
  double resample_likelihood_thr = 0.0;
  double reference_leaf = 0.0;  // voxel the reference cloud first [m]; 0: as given
};

struct Result {
  sdk::Pose world_from_object;
  int particles = 0;
  double effective_sample_size = 0.0;
  double best_weight = 0.0;
};

class Tracker {
 public:
  explicit Tracker(const Options& options);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // The model's surface sample in the object frame (with colours; normals when use_normal).
  void set_reference(const sdk::PointCloud& surface);
  // The first pose; particles are spread around it with the initial noise.
  void initialize(const sdk::Pose& world_from_object);
  bool initialized() const;
  // One frame of the scene (world frame). Throws std::runtime_error when PCL cannot track.
  Result track(const sdk::PointCloud& scene);
  std::size_t reference_size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tpsc::pcltrack
