// Pure filter properties, driven with an analytic likelihood (a Gaussian around the centroid of
// the "scene" cloud), so that each property can be checked exactly.
#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <random>

#include "tpsc/filter/particle_filter.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/motion.h"
#include "tpsc/sdk/random.h"

using namespace tpsc;
using filter::FilterOptions;
using filter::ParticleFilter;

namespace {

// log L = -(|t - c|^2 / s_t^2 + angle(q, q*)^2 / s_r^2) / 2, c the centroid of the cloud, q* a
// fixed target rotation. prepare() records whether it ever saw a non-finite point.
class AnalyticLikelihood : public sdk::LikelihoodModel {
 public:
  double s_t = 0.01, s_r = 0.1;
  Eigen::Quaterniond target = Eigen::Quaterniond::Identity();
  bool saw_nan = false;
  int prepared = 0;
  double alpha = 0.0;
  bool has_color = false;
  double penalty = 0.0;  // added to -logL, to simulate a collapsing track
  // Beyond this many sigmas the likelihood is flat, like a real one beyond its search radius
  // (0: a Gaussian everywhere).
  double cutoff = 0.0;

  void set_model(const sdk::ObjectModel&) override {}
  void prepare(const sdk::PointCloud& scene) override {
    ++prepared;
    c_.setZero();
    for (std::size_t i = 0; i < scene.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const float v = scene.xyz[3 * i + k];
        if (!std::isfinite(v)) saw_nan = true;
        c_[k] += v;
      }
    }
    c_ /= static_cast<double>(std::max<std::size_t>(1, scene.size()));
  }
  void evaluate(const sdk::ParticleSet& p, Result& out) override {
    const std::size_t n = p.size();
    out.log_likelihood.resize(n);
    out.distance.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d t(p.t[3 * i], p.t[3 * i + 1], p.t[3 * i + 2]);
      const Eigen::Quaterniond q(p.q[4 * i + 3], p.q[4 * i], p.q[4 * i + 1], p.q[4 * i + 2]);
      const double ang = q.normalized().angularDistance(target);
      double e = (t - c_).squaredNorm() / (s_t * s_t) + ang * ang / (s_r * s_r);
      if (cutoff > 0) e = std::min(e, cutoff * cutoff);
      out.log_likelihood[i] = static_cast<float>(-0.5 * e - penalty);
      out.distance[i] = static_cast<float>(std::min(1.0, std::sqrt(e) / 10));
    }
    out.point_evaluations = n;
  }
  double color_weight() const override { return has_color ? alpha : 0.0; }
  void set_color_weight(double a) override {
    if (has_color) alpha = a;
  }

 private:
  Eigen::Vector3d c_ = Eigen::Vector3d::Zero();
};

sdk::PointCloud cloud_at(double x, double y, double z) {
  sdk::PointCloud c;
  const float off[4][3] = {{0.01f, 0, 0}, {-0.01f, 0, 0}, {0, 0.01f, 0}, {0, -0.01f, 0}};
  for (auto& o : off) {
    c.xyz.push_back(static_cast<float>(x) + o[0]);
    c.xyz.push_back(static_cast<float>(y) + o[1]);
    c.xyz.push_back(static_cast<float>(z) + o[2]);
  }
  return c;
}

sdk::Pose pose_at(double x, double y, double z) {
  sdk::Pose p;
  p.t = {x, y, z};
  return p;
}

Eigen::Quaterniond yaw_q(double deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
}

}  // namespace

// ---- resampling, weights, ESS -----------------------------------------------------------------

TEST(SystematicResampling, CountsAreFloorOrCeilOfNTimesWeight) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> U(0, 1);
  std::vector<double> w(37);
  for (double& v : w) v = std::pow(U(gen), 3);
  const double s = std::accumulate(w.begin(), w.end(), 0.0);
  for (double& v : w) v /= s;
  for (double u : {0.0, 0.25, 0.5, 0.999}) {
    std::vector<std::uint32_t> idx;
    const std::size_t n = 500;
    filter::systematic_resample(w, u, n, idx);
    ASSERT_EQ(idx.size(), n);
    std::vector<int> count(w.size(), 0);
    for (auto i : idx) ++count[i];
    for (std::size_t i = 0; i < w.size(); ++i) {
      const double nw = n * w[i];
      EXPECT_GE(count[i], std::floor(nw) - 1e-9) << "i=" << i << " u=" << u;
      EXPECT_LE(count[i], std::ceil(nw) + 1e-9) << "i=" << i << " u=" << u;
    }
  }
}

TEST(SystematicResampling, IsUnbiasedOverTheUniformDraw) {
  const std::vector<double> w = {0.013, 0.4, 0.087, 0.25, 0.25};
  const std::size_t n = 7;  // few particles: the per-draw counts are far from n w
  std::vector<double> mean(w.size(), 0.0);
  const int draws = 10000;
  std::vector<std::uint32_t> idx;
  for (int d = 0; d < draws; ++d) {
    filter::systematic_resample(w, (d + 0.5) / draws, n, idx);
    for (auto i : idx) mean[i] += 1.0 / draws;
  }
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_NEAR(mean[i], n * w[i], 2e-3) << i;
}

TEST(LogWeights, NormalizeWithoutUnderflowAndIgnoreNonFinite) {
  std::vector<double> logw = {-10000.0, -10001.0, -std::numeric_limits<double>::infinity(),
                              std::nan("")};
  std::vector<double> w;
  filter::normalize_log_weights(logw, w);
  EXPECT_NEAR(w[0], 1 / (1 + std::exp(-1.0)), 1e-12);
  EXPECT_NEAR(w[1], std::exp(-1.0) / (1 + std::exp(-1.0)), 1e-12);
  EXPECT_EQ(w[2], 0.0);
  EXPECT_EQ(w[3], 0.0);
  // All non-finite: uniform.
  filter::normalize_log_weights({std::nan(""), -std::numeric_limits<double>::infinity()}, w);
  EXPECT_DOUBLE_EQ(w[0], 0.5);
  EXPECT_DOUBLE_EQ(w[1], 0.5);
}

TEST(EffectiveSampleSize, IsNForUniformAndOneForDegenerateWeights) {
  EXPECT_NEAR(filter::effective_sample_size(std::vector<double>(200, 1.0 / 200)), 200.0, 1e-9);
  std::vector<double> w(50, 0.0);
  w[3] = 1.0;
  EXPECT_DOUBLE_EQ(filter::effective_sample_size(w), 1.0);
  EXPECT_NEAR(filter::effective_sample_size({0.5, 0.5, 0, 0}), 2.0, 1e-12);
}

// ---- quaternion averaging -------------------------------------------------------------------

TEST(QuaternionAverage, IsCorrectAcrossPlusMinus180DegreesYaw) {
  // Yaw +179, -179, +178, -178 (and one sign-flipped quaternion): the mean is yaw 180, which a
  // component-wise or Euler mean gets badly wrong (it gives yaw 0).
  std::vector<float> q;
  for (double y : {179.0, -179.0, 178.0, -178.0, 180.0}) {
    Eigen::Quaterniond e = yaw_q(y);
    if (y == 178.0) e.coeffs() = -e.coeffs();
    q.insert(q.end(), {float(e.x()), float(e.y()), float(e.z()), float(e.w())});
  }
  const std::vector<double> w(5, 0.2);
  const Eigen::Quaterniond m = filter::average_quaternions(q.data(), w);
  EXPECT_LT(m.angularDistance(yaw_q(180)) * 180 / M_PI, 1e-3);
  // Weighted: 3/4 at +170, 1/4 at -170 (i.e. 190): the chordal L2 mean lies at yaw 175 within
  // a small fraction of a degree.
  std::vector<float> q2;
  for (double y : {170.0, -170.0}) {
    const Eigen::Quaterniond e = yaw_q(y);
    q2.insert(q2.end(), {float(e.x()), float(e.y()), float(e.z()), float(e.w())});
  }
  const Eigen::Quaterniond m2 = filter::average_quaternions(q2.data(), {0.75, 0.25});
  EXPECT_LT(m2.angularDistance(yaw_q(175)) * 180 / M_PI, 0.05);
}

TEST(QuaternionAverage, OfIdenticalRotationsIsThatRotation) {
  const Eigen::Quaterniond r =
      Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 2, 3).normalized()));
  std::vector<float> q;
  for (int i = 0; i < 10; ++i) {
    Eigen::Quaterniond e = r;
    if (i % 2) e.coeffs() = -e.coeffs();
    q.insert(q.end(), {float(e.x()), float(e.y()), float(e.z()), float(e.w())});
  }
  const Eigen::Quaterniond m = filter::average_quaternions(q.data(), std::vector<double>(10, 0.1));
  EXPECT_LT(m.angularDistance(r), 1e-6);
  EXPECT_GE(m.w(), 0.0);
}

// ---- KLD --------------------------------------------------------------------------------------

TEST(KldSampling, UsesTheUpperNormalQuantile) {
  EXPECT_NEAR(filter::normal_quantile(0.99), 2.3263478740408408, 1e-9);
  EXPECT_NEAR(filter::normal_quantile(0.975), 1.959963984540054, 1e-9);
  EXPECT_NEAR(filter::normal_quantile(0.5), 0.0, 1e-12);
  EXPECT_NEAR(filter::normal_quantile(1e-6), -4.753424308822899, 1e-8);
  // Fox's bound with z_{1-delta}: k = 10 bins, eps = 0.05, delta = 0.01.
  const double a = 2.0 / (9.0 * 9);
  const double z = 2.3263478740408408;
  const double expect = 9 / (2 * 0.05) * std::pow(1 - a + std::sqrt(a) * z, 3);
  EXPECT_NEAR(filter::kld_bound(10, 0.05, 0.01), expect, 1e-6);
  EXPECT_NEAR(filter::kld_bound(10, 0.05, 0.01), 216.97, 0.01);
  // PCL's value (z = Phi(0.99) = 0.839) would give ~122: ours must be clearly larger.
  const double pcl = 9 / (2 * 0.05) * std::pow(1 - a + std::sqrt(a) * 0.8389, 3);
  EXPECT_GT(filter::kld_bound(10, 0.05, 0.01), pcl * 1.4);
  EXPECT_EQ(filter::kld_bound(1, 0.05, 0.01), 1.0);
}

TEST(KldSampling, FewerParticlesForAPeakedPosteriorThanForABroadOne) {
  auto run = [](double s_t) {
    auto lik = std::make_shared<AnalyticLikelihood>();
    lik->s_t = s_t;
    lik->s_r = 10 * s_t;
    FilterOptions o;
    o.kld = true;
    o.min_particles = 50;
    o.max_particles = 2000;
    o.init_spread_t = 0.03;
    o.noise_t = 0.003;
    o.adapt_color = false;
    ParticleFilter f(o, lik);
    f.initialize(pose_at(0, 0, 0));
    const auto c = cloud_at(0, 0, 0);
    int k = 0;
    for (int i = 0; i < 5; ++i) {
      // Each frame's count is the KLD bound of the bins the previous weighted set occupies,
      // reached from inside [min, max], not by the clamp.
      const sdk::ParticleSet before = f.particles();
      const std::vector<double> w = f.weights();
      k = f.step(i, i * 0.1, &c, nullptr).particles;
      if (i == 0) continue;  // frame 0 starts from the uniform-weight initial spread
      EXPECT_EQ(k, filter::kld_particles(o, i, before, w)) << "s_t " << s_t << " frame " << i;
    }
    return k;
  };
  const int peaked = run(0.001), broad = run(0.05);
  // Peaked (1 mm, 0.01 rad around the origin, a bin corner): at most two bins per axis, k <= 2^6,
  // and more than one bin, so the bound and not the clamp sets the count.
  EXPECT_GT(peaked, 50);
  EXPECT_LE(peaked, std::ceil(filter::kld_bound(64, FilterOptions{}.kld_epsilon,
                                                FilterOptions{}.kld_delta)));
  // Broad: nearly every particle in a bin of its own, a bound above max_particles.
  EXPECT_EQ(broad, 2000);
}

// ---- particle count adaptation ----------------------------------------------------------------

TEST(ParticleAdaptation, CountFollowsFreeDegreesOfFreedom) {
  FilterOptions o;
  o.adapt_particles = true;
  o.min_particles = 150;
  o.max_particles = 500;
  o.adapt_color = false;
  auto lik = std::make_shared<AnalyticLikelihood>();
  ParticleFilter f(o, lik);
  EXPECT_EQ(f.target_particles(6), 500);
  EXPECT_EQ(f.target_particles(3), 325);
  EXPECT_EQ(f.target_particles(0), 150);
  f.initialize(pose_at(0, 0, 0.5));
  sdk::ConstraintSet cs;  // plane contact: z fixed, roll/pitch fixed -> 3 free DoF
  cs.active = {"bottom coincident support"};
  cs.subspace.free_translation = 2;
  cs.subspace.free_rotation = 1;
  const auto c = cloud_at(0, 0, 0.5);
  const sdk::Estimate e = f.step(0, 0.0, &c, &cs);
  EXPECT_EQ(e.particles, 325);
  EXPECT_EQ(e.free_dof, 3);
  ASSERT_EQ(e.constraints.size(), 1u);
  EXPECT_EQ(f.particles().size(), 325u);
}

// ---- projection -------------------------------------------------------------------------------

// motion "fixed": every particle; "adaptive": all but its free share (predicted without the
// constraints, which may have stopped holding).
TEST(Projection, EveryPredictedParticleSatisfiesASubspaceThatFixesZAndTilt) {
  for (const char* motion : {"fixed", "adaptive"}) {
    auto lik = std::make_shared<AnalyticLikelihood>();
    FilterOptions o;
    o.motion = motion;
    const bool fixed = o.motion == "fixed";
    o.particles = 300;
    o.init_spread_t = 0.05;
    o.init_spread_r = 0.5;
    o.noise_t = 0.02;
    o.noise_r = 0.2;
    o.adapt_color = false;
    ParticleFilter f(o, lik);
    f.initialize(pose_at(0.1, 0.2, 0.3));
    sdk::ConstraintSet cs;
    sdk::Subspace& s = cs.subspace;
    // z = 0.75 for the object origin: row n = (0,0,1), m = 0, c = 0.75, pinv = [0 0 1]^T.
    s.num_rows = 1;
    s.row_n[0][2] = 1.0;
    s.row_c[0] = 0.75;
    s.pinv[2][0] = 1.0;
    // Rotation: model z stays parallel to world z; free only about z.
    s.num_direction_pairs = 1;
    // Bases: translation free in x, y (first columns), controlled z; rotation free about z.
    const double bt[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const double br[3][3] = {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}};  // columns: z, x, y
    std::memcpy(s.basis_t, bt, sizeof bt);
    std::memcpy(s.basis_r, br, sizeof br);
    s.free_translation = 2;
    s.free_rotation = 1;
    s.sigma_t = 0.0;
    s.sigma_r = 0.0;
    const auto c = cloud_at(0.1, 0.2, 0.75);
    for (int frame = 0; frame < 3; ++frame) {
      const sdk::Estimate e = f.step(frame, frame * 0.1, &c, &cs);
      EXPECT_EQ(e.free_dof, 3);
      const auto& P = f.particles();
      double xy_spread = 0;
      std::size_t held = 0;
      for (std::size_t i = 0; i < P.size(); ++i) {
        const Eigen::Quaterniond q(P.q[4 * i + 3], P.q[4 * i], P.q[4 * i + 1], P.q[4 * i + 2]);
        const Eigen::Vector3d z = q.normalized() * Eigen::Vector3d::UnitZ();
        held += std::fabs(P.t[3 * i + 2] - 0.75) < 1e-5 && std::fabs(z.z()) > 1 - 1e-5;
        xy_spread += std::fabs(P.t[3 * i] - 0.1);
      }
      if (fixed)
        EXPECT_EQ(held, P.size()) << "frame " << frame;
      else
        EXPECT_NEAR(double(held) / P.size(), 1.0 - o.free_share, 0.05) << "frame " << frame;
      EXPECT_GT(xy_spread / P.size(), 1e-3) << "free directions must still get noise";
    }
  }
}

// ---- determinism ------------------------------------------------------------------------------

namespace {
std::vector<sdk::Estimate> run_track(std::uint64_t seed, int threads) {
  omp_set_num_threads(threads);
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->s_t = 0.005;
  FilterOptions o;
  o.seed = seed;
  o.particles = 5000;  // above the filter's OpenMP threshold: the parallel path runs
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0));
  std::vector<sdk::Estimate> out;
  for (int i = 0; i < 25; ++i) {
    const auto c = cloud_at(0.002 * i, -0.001 * i, 0.5 + 0.0005 * i);
    out.push_back(f.step(i, 0.1 * i, &c, nullptr));
  }
  return out;
}
bool same_bits(const sdk::Estimate& a, const sdk::Estimate& b) {
  return std::memcmp(a.world_from_object.t.data(), b.world_from_object.t.data(), 24) == 0 &&
         std::memcmp(a.world_from_object.q.data(), b.world_from_object.q.data(), 32) == 0 &&
         a.particles == b.particles && a.effective_sample_size == b.effective_sample_size;
}
}  // namespace

TEST(Determinism, SameSeedGivesBitIdenticalEstimatesWithOneAndTwoThreads) {
  const int saved = omp_get_max_threads();
  const auto a = run_track(42, 1);
  const auto b = run_track(42, 2);
  const auto c = run_track(42, 2);
  const auto d = run_track(43, 2);
  omp_set_num_threads(saved);
  ASSERT_EQ(a.size(), b.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(same_bits(a[i], b[i])) << "frame " << i << ": 1 vs 2 threads";
    EXPECT_TRUE(same_bits(b[i], c[i])) << "frame " << i << ": repeat";
    differs = differs || !same_bits(a[i], d[i]);
  }
  EXPECT_TRUE(differs) << "another seed must give another trajectory";
}

// ---- tracking behaviour -----------------------------------------------------------------------

TEST(Tracking, FollowsAMovingTargetWithinAFewMillimetres) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->s_t = 0.003;
  lik->target = yaw_q(30);
  FilterOptions o;
  o.particles = 500;
  ParticleFilter f(o, lik);
  sdk::Pose p0 = pose_at(0, 0, 0.4);
  const auto q0 = yaw_q(25);
  p0.q = {q0.x(), q0.y(), q0.z(), q0.w()};
  f.initialize(p0);
  double worst = 0;
  for (int i = 0; i < 60; ++i) {
    const double x = 0.003 * i, y = 0.05 * std::sin(0.1 * i);
    const auto c = cloud_at(x, y, 0.4);
    const sdk::Estimate e = f.step(i, 0.1 * i, &c, nullptr);
    if (i >= 10) {
      const auto& t = e.world_from_object.t;
      worst = std::max(worst, std::hypot(t[0] - x, t[1] - y, t[2] - 0.4));
      const Eigen::Quaterniond q(e.world_from_object.q[3], e.world_from_object.q[0],
                                 e.world_from_object.q[1], e.world_from_object.q[2]);
      EXPECT_LT(q.angularDistance(lik->target) * 180 / M_PI, 3.0) << "frame " << i;
      EXPECT_EQ(e.state, sdk::TrackState::Tracking) << "frame " << i;
    }
  }
  EXPECT_LT(worst, 0.006);
}

TEST(Tracking, EmptyCloudsMakeTheStateLostAndTheFilterKeepsPredicting) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  FilterOptions o;
  o.particles = 200;
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  const sdk::PointCloud empty;
  std::vector<float> before = f.particles().t;
  for (int i = 0; i < 3; ++i) {
    sdk::Estimate e = f.step(i, 0.1 * i, i == 0 ? nullptr : &empty, nullptr);
    EXPECT_EQ(e.state, sdk::TrackState::Lost);
    EXPECT_EQ(e.best_likelihood, 0.0);
    EXPECT_TRUE(std::isfinite(e.world_from_object.t[0]));
    EXPECT_NE(f.particles().t, before) << "prediction must go on while lost";
    before = f.particles().t;
  }
  EXPECT_EQ(lik->prepared, 0) << "no likelihood evaluation on empty input";
  // Recovers once points come back.
  const auto c = cloud_at(0, 0, 0.5);
  sdk::Estimate e;
  for (int i = 3; i < 10; ++i) e = f.step(i, 0.1 * i, &c, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Tracking);
}

TEST(Tracking, NanPointsNeitherCrashNorReachTheLikelihood) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  FilterOptions o;
  o.particles = 200;
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  sdk::PointCloud c = cloud_at(0, 0, 0.5);
  c.normal.assign(c.xyz.size(), 0.0f);
  c.rgb.assign(c.xyz.size(), 128);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.xyz.insert(c.xyz.end(), {nan, 0.f, 0.5f, 0.f, nan, nan});
  c.normal.insert(c.normal.end(), 6, 0.0f);
  c.rgb.insert(c.rgb.end(), 6, 1);
  sdk::Estimate e = f.step(0, 0.0, &c, nullptr);
  EXPECT_FALSE(lik->saw_nan);
  EXPECT_TRUE(std::isfinite(e.world_from_object.t[2]));
  // An all-NaN cloud: lost, no crash.
  sdk::PointCloud all_nan;
  all_nan.xyz.assign(30, nan);
  e = f.step(1, 0.1, &all_nan, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Lost);
  EXPECT_FALSE(lik->saw_nan);
}

TEST(ColorAdaptation, RaisesAlphaWhileLostAndDecaysBackAfterRecovery) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->has_color = true;
  lik->alpha = 0.2;
  FilterOptions o;
  o.particles = 200;
  o.color_max = 0.6;
  o.color_step = 0.1;
  o.color_decay = 0.05;
  o.recovery_frames = 2;
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  const auto c = cloud_at(0, 0, 0.5);
  sdk::Estimate e = f.step(0, 0, &c, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Tracking);
  EXPECT_DOUBLE_EQ(e.color_weight, 0.2);
  lik->penalty = 200;  // best likelihood exp(-200) < lost threshold
  for (int i = 1; i <= 6; ++i) e = f.step(i, 0.1 * i, &c, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Lost);
  EXPECT_NEAR(lik->alpha, 0.6, 1e-9);
  EXPECT_GT(f.noise_gain(), 1.0);
  EXPECT_GT(e.particles, 200) << "K widens while lost";
  lik->penalty = 0;
  for (int i = 7; i <= 40; ++i) e = f.step(i, 0.1 * i, &c, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Tracking);
  EXPECT_NEAR(lik->alpha, 0.2, 1e-9);
  EXPECT_DOUBLE_EQ(f.noise_gain(), 1.0);
  EXPECT_EQ(e.particles, 200);
}

TEST(ColorAdaptation, CanBeDisabled) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->has_color = true;
  lik->alpha = 0.2;
  lik->penalty = 200;
  FilterOptions o;
  o.particles = 100;
  o.adapt_color = false;
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  const auto c = cloud_at(0, 0, 0.5);
  sdk::Estimate e;
  for (int i = 0; i < 5; ++i) e = f.step(i, 0.1 * i, &c, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Lost);
  EXPECT_DOUBLE_EQ(lik->alpha, 0.2);
  EXPECT_EQ(e.particles, 100);
}

// ---- the adaptive motion model ------------------------------------------------------------------

namespace {
// Runs a filter on a point target moving `step` m per 0.1 s frame along x (from rest, reaching
// that speed over 5 frames, as a hand does), with an optional jump of `jump` m along y at frame
// `jump_frame`; returns the translation error per frame.
std::vector<double> follow(const FilterOptions& o, double step, int frames, int jump_frame = -1,
                           double jump = 0.0) {
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->s_t = 0.004;
  lik->cutoff = 3.0;  // 12 mm: the scene's points are only found within the radius
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  std::vector<double> err;
  for (int i = 0; i < frames; ++i) {
    const double x = i < 5 ? step * i * i / 10.0 : step * (i - 2.5);
    const double y = (jump_frame >= 0 && i >= jump_frame) ? jump : 0.0;
    const auto c = cloud_at(x, y, 0.5);
    const sdk::Estimate e = f.step(i, 0.1 * i, &c, nullptr);
    const auto& t = e.world_from_object.t;
    err.push_back(std::hypot(t[0] - x, t[1] - y, t[2] - 0.5));
  }
  return err;
}
double worst_after(const std::vector<double>& e, std::size_t from) {
  double w = 0;
  for (std::size_t i = from; i < e.size(); ++i) w = std::max(w, e[i]);
  return w;
}
}  // namespace

TEST(AdaptiveMotion, FollowsHandSpeedThatTheFixedNoiseLoses) {
  FilterOptions adaptive;  // the defaults: adaptive, velocity 1
  adaptive.particles = 200;
  FilterOptions fixed = adaptive;
  fixed.motion = "fixed";
  fixed.velocity = 0.0;  // the paper's Brownian motion with w_def = 4 mm
  const auto a = follow(adaptive, 0.015, 40);
  const auto b = follow(fixed, 0.015, 40);
  EXPECT_LT(worst_after(a, 10), 0.006) << "15 mm per frame, followed within 6 mm";
  EXPECT_GT(worst_after(b, 10), 0.02) << "the fixed noise falls behind";
}

TEST(AdaptiveMotion, ConstantVelocityDoesNotOvershootAStop) {
  FilterOptions o;
  o.particles = 200;
  auto lik = std::make_shared<AnalyticLikelihood>();
  lik->s_t = 0.004;
  ParticleFilter f(o, lik);
  f.initialize(pose_at(0, 0, 0.5));
  double worst_stopped = 0;
  for (int i = 0; i < 40; ++i) {
    const double x = 0.012 * std::min(i, 20);  // 12 mm a frame, then still from frame 20
    const auto c = cloud_at(x, 0, 0.5);
    const sdk::Estimate e = f.step(i, 0.1 * i, &c, nullptr);
    if (i >= 20) worst_stopped = std::max(worst_stopped, e.world_from_object.t[0] - x);
  }
  EXPECT_LT(worst_stopped, 0.004) << "the stop share catches the stop within the noise";
}

TEST(AdaptiveMotion, RecoversFromAFiveCentimetreJumpWithinTenFrames) {
  FilterOptions o;
  o.particles = 200;
  const auto e = follow(o, 0.0, 40, 15, 0.05);
  int recovered = -1;
  for (int i = 15; i < 40 && recovered < 0; ++i)
    if (e[i] < 0.005 && e[std::min(i + 1, 39)] < 0.005 && e[std::min(i + 2, 39)] < 0.005)
      recovered = i - 15;
  EXPECT_GE(recovered, 0) << "never recovered";

  EXPECT_LE(recovered, 10);
  FilterOptions fixed = o;
  fixed.motion = "fixed";
  fixed.velocity = 0.0;
  EXPECT_GT(worst_after(follow(fixed, 0.0, 40, 15, 0.05), 30), 0.02)
      << "the paper's filter does not come back (the test would pass without the search)";
}

TEST(AdaptiveMotion, SharesAreDeterministicAndOfTheRequestedSize) {
  sdk::motion::Step m;
  m.stop_share = 0.2f;
  m.free_share = 0.1f;
  m.wide_share = 0.05f;
  int stop = 0, free = 0, wide = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto s = sdk::motion::shares_of(m, 7, 3, static_cast<std::uint32_t>(i));
    const auto again = sdk::motion::shares_of(m, 7, 3, static_cast<std::uint32_t>(i));
    EXPECT_EQ(s.stop, again.stop);
    stop += s.stop;
    free += s.free;
    wide += s.wide;
  }
  EXPECT_NEAR(stop / double(n), 0.2, 0.01);
  EXPECT_NEAR(free / double(n), 0.1, 0.01);
  EXPECT_NEAR(wide / double(n), 0.05, 0.01);
}

TEST(AdaptiveMotion, WithoutSharesThePredictionIsThePapersEquation) {
  // motion "fixed": drift, projection, w_def noise, the same draws as before the shares existed.
  sdk::motion::Step m;
  m.noise_t = 0.004;
  m.noise_r = 0.03;
  m.drift_t[0] = 0.01;
  for (std::uint32_t i = 0; i < 100; ++i) {
    float T[3] = {0.1f, 0.2f, 0.3f}, Q[4] = {0, 0, 0, 1};
    sdk::motion::predict_particle(m, 5, 9, i, T, Q);
    float xi[8];
    sdk::rng::normal4(5, 9, i, 0, xi);
    sdk::rng::normal4(5, 9, i, 1, xi + 4);
    EXPECT_FLOAT_EQ(T[0], static_cast<float>(0.1f + 0.01 + 0.004 * xi[0]));
    EXPECT_FLOAT_EQ(T[1], static_cast<float>(double(0.2f) + 0.004 * xi[1]));
    EXPECT_FLOAT_EQ(T[2], static_cast<float>(double(0.3f) + 0.004 * xi[2]));
  }
}

// The start from a detector's hypotheses: particle i around seed i % n, with the draws of the
// one-seed start (so one seed is exactly the start from a pose).
TEST(InitialParticles, SeveralSeedsShareTheParticlesRoundRobinAndOneSeedIsThePoseStart) {
  filter::FilterOptions o;
  o.adapt_particles = false;
  o.particles = 40;
  sdk::Pose a, b;
  a.t = {0.1, 0.2, 0.3};
  b.t = {-0.4, 0.0, 0.5};
  b.q = {0.0, 0.0, std::sin(0.5), std::cos(0.5)};
  sdk::ParticleSet one, seeded, both;
  filter::spread_initial_particles(o, a, one);
  filter::spread_initial_particles(o, std::vector<sdk::Pose>{a}, seeded);
  EXPECT_EQ(one.t, seeded.t);
  EXPECT_EQ(one.q, seeded.q);
  filter::spread_initial_particles(o, std::vector<sdk::Pose>{a, b}, both);
  ASSERT_EQ(both.size(), 40u);
  for (std::size_t i = 0; i < both.size(); ++i) {
    const sdk::Pose& s = i % 2 ? b : a;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(both.t[3 * i + k], s.t[k], 6 * o.init_spread_t) << "particle " << i;
    const double dot = std::abs(both.q[4 * i] * s.q[0] + both.q[4 * i + 1] * s.q[1] +
                                both.q[4 * i + 2] * s.q[2] + both.q[4 * i + 3] * s.q[3]);
    EXPECT_GT(dot, std::cos(3 * o.init_spread_r)) << "particle " << i;
  }
  EXPECT_THROW(filter::spread_initial_particles(o, std::vector<sdk::Pose>{}, both),
               std::invalid_argument);
}

// ---- pose covariance --------------------------------------------------------------------------
namespace {
void add_particle(sdk::ParticleSet& p, Eigen::Vector3d t, const Eigen::Quaterniond& q) {
  for (int k = 0; k < 3; ++k) p.t.push_back(static_cast<float>(t[k]));
  for (double v : {q.x(), q.y(), q.z(), q.w()}) p.q.push_back(static_cast<float>(v));
}
Eigen::Quaterniond about(const Eigen::Vector3d& axis, double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, axis));
}
Eigen::Matrix<double, 6, 6> as_matrix(const std::array<double, 36>& c) {
  return Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c.data());
}
double translation_trace(const std::array<double, 36>& c) { return c[0] + c[7] + c[14]; }
double rotation_trace(const std::array<double, 36>& c) { return c[21] + c[28] + c[35]; }
}  // namespace

TEST(PoseCovariance, MatchesAHandComputedValueOnThreeParticles) {
  sdk::ParticleSet p;
  add_particle(p, {0.01, 0, 0}, Eigen::Quaterniond::Identity());
  add_particle(p, {-0.01, 0.02, 0}, about(Eigen::Vector3d::UnitZ(), 0.1));
  add_particle(p, {0, 0, 0.03}, about(Eigen::Vector3d::UnitX(), -0.2));
  const std::vector<double> w{0.5, 0.25, 0.25};
  const auto c = filter::pose_covariance(p, w, sdk::Pose{});
  // Order x y z rx ry rz; d = (0.01,0,0,0,0,0), (-0.01,0.02,0,0,0,0.1), (0,0,0.03,-0.2,0,0).
  Eigen::Matrix<double, 6, 6> want = Eigen::Matrix<double, 6, 6>::Zero();
  want(0, 0) = 0.5 * 1e-4 + 0.25 * 1e-4;
  want(0, 1) = want(1, 0) = 0.25 * -0.01 * 0.02;
  want(1, 1) = 0.25 * 4e-4;
  want(2, 2) = 0.25 * 9e-4;
  want(3, 3) = 0.25 * 0.04;
  want(5, 5) = 0.25 * 0.01;
  want(0, 5) = want(5, 0) = 0.25 * -0.01 * 0.1;
  want(1, 5) = want(5, 1) = 0.25 * 0.02 * 0.1;
  want(2, 3) = want(3, 2) = 0.25 * 0.03 * -0.2;
  const auto got = as_matrix(c);
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(got(r, k), want(r, k), 1e-9) << r << "," << k;
}

TEST(PoseCovariance, RotationDeviationsAreWorldFrameAndTakeTheShortWayAcross180Degrees) {
  // Estimate yawed 170 deg and tilted; a particle at yaw -170 deg (of the same tilt, applied
  // after) is 20 deg further about world z, not 340 deg back; its quaternion sign is irrelevant.
  const Eigen::Quaterniond tilt = about(Eigen::Vector3d::UnitX(), 0.3);
  const Eigen::Quaterniond qe = yaw_q(170) * tilt;
  sdk::Pose e;
  e.t = {1, 2, 3};
  e.q = {qe.x(), qe.y(), qe.z(), qe.w()};
  sdk::ParticleSet p;
  Eigen::Quaterniond qi = yaw_q(-170) * tilt;
  qi.coeffs() = -qi.coeffs();
  add_particle(p, {1, 2, 3}, qi);
  const auto c = filter::pose_covariance(p, {1.0}, e);
  const double d = 20 * M_PI / 180;
  EXPECT_NEAR(c[35], d * d, 1e-6);         // rz rz
  EXPECT_NEAR(c[21] + c[28], 0.0, 1e-10);  // no rx, ry
  EXPECT_NEAR(translation_trace(c), 0.0, 1e-12);
}

TEST(PoseCovariance, OfATrackingFilterIsSymmetricPsdAndShrinksAsTheParticlesConcentrate) {
  // Two filters from the same start: a broad and a narrow likelihood; the narrow one's set
  // concentrates, and its covariance is smaller in translation and in rotation.
  auto run = [](double s_t, double s_r) {
    auto lik = std::make_shared<AnalyticLikelihood>();
    lik->s_t = s_t;
    lik->s_r = s_r;
    FilterOptions o;
    o.particles = 400;
    ParticleFilter f(o, lik);
    f.initialize(pose_at(0, 0, 0.4));
    const auto cloud = cloud_at(0.0, 0.0, 0.4);
    sdk::Estimate e;
    for (int i = 0; i < 15; ++i) e = f.step(i, i / 30.0, &cloud, nullptr);
    return e.covariance;
  };
  const auto broad = run(0.02, 0.3), narrow = run(0.002, 0.03);
  for (const auto& c : {broad, narrow}) {
    const auto m = as_matrix(c);
    EXPECT_LT((m - m.transpose()).cwiseAbs().maxCoeff(), 1e-15);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(m);
    EXPECT_GE(es.eigenvalues().minCoeff(), -1e-12 * es.eigenvalues().maxCoeff());
    EXPECT_GT(translation_trace(c), 0.0);
    EXPECT_GT(rotation_trace(c), 0.0);
  }
  EXPECT_LT(translation_trace(narrow), 0.5 * translation_trace(broad));
  EXPECT_LT(rotation_trace(narrow), 0.5 * rotation_trace(broad));
}
