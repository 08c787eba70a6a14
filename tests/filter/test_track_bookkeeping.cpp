// filter::TrackBookkeeping and the particle-count functions, the host-side decisions that the CPU
// and the CUDA particle filter share: state thresholds, the recovery adaptation (colour weight,
// noise and particle gains), the velocity estimate, the adapted and the KLD particle count.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "tpsc/filter/particle_filter.h"
#include "tpsc/filter/track_bookkeeping.h"

using namespace tpsc;
using filter::FilterOptions;
using filter::FrameMeasurement;
using filter::TrackBookkeeping;
using sdk::TrackState;

namespace {

// The likelihood end of ColorWeightSink: takes what it is given, clamped to [0, limit], and
// counts the calls.
struct RecordingLikelihood {
  double limit = 1.0;
  int calls = 0;
  double last = -1.0;
  filter::ColorWeightSink sink() {
    return [this](double a) {
      ++calls;
      last = a < 0.0 ? 0.0 : (a > limit ? limit : a);
      return last;
    };
  }
};

// The paper's recovery adaptation (motion "fixed": degraded frames count as well as lost ones).
FilterOptions recovery_options() {
  FilterOptions o;
  o.motion = "fixed";
  o.adapt_color = true;
  o.color_max = 0.6;
  o.color_step = 0.1;
  o.color_decay = 0.05;
  o.noise_gain_max = 3.0;
  o.noise_gain_step = 0.5;
  o.particle_gain_max = 2.0;
  o.recovery_frames = 3;
  return o;
}

FrameMeasurement measured(double x, bool weighted = true) {
  FrameMeasurement m;
  m.mean.t = {x, 0.0, 0.5};
  m.mean.q = {0, 0, 0, 1};
  m.particles = 200;
  m.effective_sample_size = 100;  // ESS/K = 0.5
  m.weighted = weighted;
  m.log_best = weighted ? -1.0 : -std::numeric_limits<double>::infinity();
  m.best_distance = 0.25;
  return m;
}

// A measurement of the given best log-likelihood and ESS fraction.
FrameMeasurement scored(bool weighted, double log_best, double ess_fraction) {
  FrameMeasurement m = measured(0.0, weighted);
  m.log_best = log_best;
  m.effective_sample_size = ess_fraction * m.particles;
  return m;
}

// The drift of the next frame's prediction, `dt` after the last estimate.
void drift(const TrackBookkeeping& b, double last_stamp, double dt, double t[3], double q[4]) {
  const sdk::motion::Step m = b.motion(sdk::Subspace{}, last_stamp + dt);
  for (int k = 0; k < 3; ++k) t[k] = m.drift_t[k];
  for (int k = 0; k < 4; ++k) q[k] = m.drift_q[k];
}

}  // namespace

// ---- construction -------------------------------------------------------------------------------

TEST(TrackBookkeeping, RejectsParticleCountsTheFilterCannotHonour) {
  FilterOptions o;
  o.particles = 0;
  EXPECT_THROW(TrackBookkeeping(o, 0.1), std::invalid_argument);
  o = FilterOptions{};
  o.min_particles = 0;
  EXPECT_THROW(TrackBookkeeping(o, 0.1), std::invalid_argument);
  o = FilterOptions{};
  o.min_particles = 300;
  o.max_particles = 200;
  EXPECT_THROW(TrackBookkeeping(o, 0.1), std::invalid_argument);
  o.max_particles = 300;
  EXPECT_NO_THROW(TrackBookkeeping(o, 0.1));
}

// ---- state
// ----------------------------------------------------------------------------------------

TEST(TrackBookkeeping, StateThresholdsOnBestLikelihoodAndEssFraction) {
  FilterOptions o;
  o.lost_likelihood = 1e-20;
  o.degraded_likelihood = 1e-8;
  o.lost_ess = 0.05;
  o.degraded_ess = 0.2;
  const TrackBookkeeping b(o, 0.0);
  const double lost = std::log(1e-20), degraded = std::log(1e-8);
  EXPECT_EQ(b.classify(scored(false, 0.0, 1.0)), TrackState::Lost) << "no weighted cloud";
  EXPECT_EQ(b.classify(scored(true, lost - 1e-9, 1.0)), TrackState::Lost);
  EXPECT_EQ(b.classify(scored(true, lost, 1.0)), TrackState::Degraded) << "thresholds are strict";
  EXPECT_EQ(b.classify(scored(true, degraded - 1e-9, 1.0)), TrackState::Degraded);
  EXPECT_EQ(b.classify(scored(true, degraded, 1.0)), TrackState::Tracking);
  EXPECT_EQ(b.classify(scored(true, 0.0, 0.04)), TrackState::Lost) << "ESS below lost_ess";
  EXPECT_EQ(b.classify(scored(true, 0.0, 0.05)), TrackState::Degraded);
  EXPECT_EQ(b.classify(scored(true, 0.0, 0.19)), TrackState::Degraded) << "ESS below degraded_ess";
  EXPECT_EQ(b.classify(scored(true, 0.0, 0.2)), TrackState::Tracking);
}

TEST(TrackBookkeeping, EstimateCarriesTheMeasurementAndTheWeightItWasEvaluatedWith) {
  FilterOptions o = recovery_options();
  o.lost_likelihood = 0.5;  // log_best -1 < log 0.5: lost
  TrackBookkeeping b(o, 0.1);
  RecordingLikelihood lik;
  sdk::ConstraintSet cs;
  cs.active = {"bottom coincident support"};
  const sdk::Estimate e = b.conclude(7, 0.25, measured(0.3), 3, &cs, lik.sink());
  EXPECT_EQ(e.index, 7);
  EXPECT_DOUBLE_EQ(e.stamp, 0.25);
  EXPECT_DOUBLE_EQ(e.world_from_object.t[0], 0.3);
  EXPECT_EQ(e.particles, 200);
  EXPECT_DOUBLE_EQ(e.effective_sample_size, 100.0);
  EXPECT_DOUBLE_EQ(e.best_likelihood, std::exp(-1.0));
  EXPECT_DOUBLE_EQ(e.mean_distance, 0.25);
  EXPECT_EQ(e.free_dof, 3);
  ASSERT_EQ(e.constraints.size(), 1u);
  EXPECT_EQ(e.state, TrackState::Lost);
  EXPECT_DOUBLE_EQ(e.color_weight, 0.1) << "the weight before this frame's adaptation";
  EXPECT_NEAR(b.color_weight(), 0.2, 1e-12) << "raised for the next frame";
  EXPECT_EQ(lik.calls, 1);

  const sdk::Estimate n = b.conclude(8, 0.3, measured(0.3, false), 6, nullptr, lik.sink());
  EXPECT_EQ(n.state, TrackState::Lost);
  EXPECT_DOUBLE_EQ(n.best_likelihood, 0.0);
  EXPECT_DOUBLE_EQ(n.mean_distance, 1.0) << "no distance without a weighted cloud";
  EXPECT_TRUE(n.constraints.empty());
}

// ---- recovery adaptation ------------------------------------------------------------------------

TEST(TrackBookkeeping, ColourAndGainsRiseWhileNotTrackingBoundedByTheirCeilings) {
  TrackBookkeeping b(recovery_options(), 0.1);
  RecordingLikelihood lik;
  const double alpha[] = {0.2, 0.3, 0.4, 0.5, 0.6, 0.6, 0.6};
  const double noise[] = {1.5, 2.0, 2.5, 3.0, 3.0, 3.0, 3.0};
  const double part[] = {1.25, 1.5, 1.75, 2.0, 2.0, 2.0, 2.0};
  for (int i = 0; i < 7; ++i) {
    b.adapt(i % 2 ? TrackState::Degraded : TrackState::Lost, lik.sink());
    EXPECT_NEAR(b.color_weight(), alpha[i], 1e-12) << "frame " << i;
    EXPECT_NEAR(lik.last, alpha[i], 1e-12) << "handed to the likelihood";
    EXPECT_DOUBLE_EQ(b.noise_gain(), noise[i]);
    EXPECT_DOUBLE_EQ(b.particle_gain(), part[i]);
  }
  EXPECT_EQ(b.particle_count(150), 300);
  EXPECT_DOUBLE_EQ(b.noise_t(), recovery_options().noise_t * 3.0) << "the gain widens w_def";
  EXPECT_DOUBLE_EQ(b.noise_r(), recovery_options().noise_r * 3.0);
  // motion "adaptive": the noise follows the innovation (the search is the wide share's), and
  // only lost frames move the adaptation.
  FilterOptions adaptive = recovery_options();
  adaptive.motion = "adaptive";
  TrackBookkeeping a(adaptive, 0.1);
  a.adapt(TrackState::Degraded, lik.sink());
  EXPECT_DOUBLE_EQ(a.color_weight(), 0.1) << "a degraded frame keeps alpha_c (the scale of D)";
  for (int i = 0; i < 7; ++i) a.adapt(TrackState::Lost, lik.sink());
  EXPECT_DOUBLE_EQ(a.color_weight(), 0.6);
  EXPECT_DOUBLE_EQ(a.noise_t(), adaptive.noise_t);
}

TEST(TrackBookkeeping, DecaysBackOnlyAfterRecoveryFramesTrackingFramesAndNotBelowTheBase) {
  TrackBookkeeping b(recovery_options(), 0.1);
  RecordingLikelihood lik;
  for (int i = 0; i < 6; ++i) b.adapt(TrackState::Lost, lik.sink());
  ASSERT_NEAR(b.color_weight(), 0.6, 1e-12);
  // recovery_frames = 3: the first two tracking frames hold the raised values.
  b.adapt(TrackState::Tracking, lik.sink());
  b.adapt(TrackState::Tracking, lik.sink());
  EXPECT_NEAR(b.color_weight(), 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(b.noise_gain(), 3.0);
  // A degraded frame restarts the count.
  b.adapt(TrackState::Degraded, lik.sink());
  b.adapt(TrackState::Tracking, lik.sink());
  b.adapt(TrackState::Tracking, lik.sink());
  EXPECT_NEAR(b.color_weight(), 0.6, 1e-12);
  b.adapt(TrackState::Tracking, lik.sink());  // the third in a row: decay starts
  EXPECT_NEAR(b.color_weight(), 0.55, 1e-12);
  EXPECT_DOUBLE_EQ(b.noise_gain(), 2.5);
  EXPECT_DOUBLE_EQ(b.particle_gain(), 1.75);
  b.adapt(TrackState::Tracking, lik.sink());  // and goes on every tracking frame
  EXPECT_NEAR(b.color_weight(), 0.50, 1e-12);
  for (int i = 0; i < 30; ++i) b.adapt(TrackState::Tracking, lik.sink());
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.1) << "down to the configured weight, not below";
  EXPECT_DOUBLE_EQ(b.noise_gain(), 1.0);
  EXPECT_DOUBLE_EQ(b.particle_gain(), 1.0);
  EXPECT_EQ(b.particle_count(150), 150);
}

TEST(TrackBookkeeping, ABaseAboveTheColourCeilingIsKept) {
  TrackBookkeeping b(recovery_options(), 0.8);  // color_max 0.6 < configured 0.8
  RecordingLikelihood lik;
  b.adapt(TrackState::Lost, lik.sink());
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.8);
  b.adapt(TrackState::Tracking, lik.sink());
  b.adapt(TrackState::Tracking, lik.sink());
  b.adapt(TrackState::Tracking, lik.sink());
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.8);
}

TEST(TrackBookkeeping, ALikelihoodWithoutColourKeepsTheWeightAtZero) {
  TrackBookkeeping b(recovery_options(), 0.3);
  RecordingLikelihood lik;
  lik.limit = 0.0;  // D_p: set_color_weight is a no-op, color_weight() reports 0
  b.adapt(TrackState::Lost, lik.sink());
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.0);
  EXPECT_DOUBLE_EQ(b.base_color_weight(), 0.0) << "the base follows what the model takes";
  EXPECT_DOUBLE_EQ(b.noise_gain(), 1.5) << "the gains adapt regardless";
  EXPECT_DOUBLE_EQ(b.restart(), 0.0);
}

TEST(TrackBookkeeping, AdaptationOffNeverCallsTheLikelihoodAndKeepsUnitGains) {
  FilterOptions o = recovery_options();
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.2);
  RecordingLikelihood lik;
  for (int i = 0; i < 5; ++i) b.adapt(TrackState::Lost, lik.sink());
  EXPECT_EQ(lik.calls, 0);
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.2);
  EXPECT_DOUBLE_EQ(b.noise_gain(), 1.0);
  EXPECT_EQ(b.particle_count(150), 150);
}

TEST(TrackBookkeeping, RestartReturnsToTheBaseWithUnitGainsAndNoVelocity) {
  FilterOptions o = recovery_options();
  o.velocity = 1.0;
  TrackBookkeeping b(o, 0.1);
  RecordingLikelihood lik;
  b.conclude(0, 0.0, measured(0.0), 6, nullptr, lik.sink());
  b.conclude(1, 0.1, measured(0.01), 6, nullptr, lik.sink());
  for (int i = 0; i < 3; ++i) b.adapt(TrackState::Lost, lik.sink());
  EXPECT_DOUBLE_EQ(b.restart(), 0.1);
  EXPECT_DOUBLE_EQ(b.color_weight(), 0.1);
  EXPECT_DOUBLE_EQ(b.noise_gain(), 1.0);
  EXPECT_DOUBLE_EQ(b.particle_gain(), 1.0);
  double t[3], q[4];
  drift(b, 0.1, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "the motion before the restart is forgotten";
  EXPECT_DOUBLE_EQ(q[3], 1.0);
  b.conclude(2, 0.2, measured(0.5), 6, nullptr, lik.sink());
  drift(b, 0.2, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "no motion from the estimate before the restart";
}

// ---- velocity -----------------------------------------------------------------------------------

TEST(TrackBookkeeping, VelocityIsTheSmoothedMotionOfTheEstimateAndForgottenWhenLost) {
  FilterOptions o;
  o.motion = "fixed";  // every drift applied as it is (adaptive: see the test below)
  o.adapt_color = false;
  o.velocity = 0.5;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  double t[3], q[4];
  b.conclude(0, 0.0, measured(0.0), 6, nullptr, lik.sink());
  drift(b, 0.0, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "one estimate is no motion";
  // +1 cm in x and +0.1 rad about z per 0.1 s frame.
  FrameMeasurement m = measured(0.01);
  m.mean.q = {0, 0, std::sin(0.05), std::cos(0.05)};
  const sdk::Estimate e = b.conclude(1, 0.1, m, 6, nullptr, lik.sink());
  EXPECT_NEAR(e.velocity[0], 0.6 * 0.1, 1e-12) << "m/s: 0.6 new + 0.4 * 0 old";
  EXPECT_NEAR(e.angular_velocity[2], 0.6 * 1.0, 1e-9) << "rad/s";
  drift(b, 0.1, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.5 * 0.6 * 0.01, 1e-12);  // velocity gain * v * dt
  EXPECT_NEAR(t[1], 0.0, 1e-15);
  EXPECT_NEAR(2 * std::atan2(q[2], q[3]), 0.5 * 0.6 * 0.1, 1e-9);
  drift(b, 0.1, 0.2, t, q);
  EXPECT_NEAR(t[0], 2 * 0.5 * 0.6 * 0.01, 1e-12)
      << "a dropped frame: twice the time, twice the drift";
  m = measured(0.02);
  m.mean.q = {0, 0, std::sin(0.1), std::cos(0.1)};
  b.conclude(2, 0.2, m, 6, nullptr, lik.sink());
  drift(b, 0.2, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.5 * (0.6 * 0.01 + 0.4 * 0.6 * 0.01), 1e-12);
  // A lost frame forgets the motion, and the next estimate starts a new one.
  b.conclude(3, 0.3, measured(0.5, false), 6, nullptr, lik.sink());
  drift(b, 0.3, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0);
  EXPECT_DOUBLE_EQ(q[3], 1.0);
  b.conclude(4, 0.4, measured(0.9), 6, nullptr, lik.sink());
  drift(b, 0.4, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "no motion across the lost frame";

  o.velocity = 0.0;
  TrackBookkeeping still(o, 0.0);
  still.conclude(0, 0.0, measured(0.0), 6, nullptr, lik.sink());
  still.conclude(1, 0.1, measured(0.01), 6, nullptr, lik.sink());
  drift(still, 0.1, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "velocity 0: no drift";
}

// ---- particle counts ----------------------------------------------------------------------------

TEST(ParticleCount, GainIsRoundedAndNeverBelowOne) {
  FilterOptions o = recovery_options();
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  EXPECT_EQ(b.particle_count(0), 1);
  b.adapt(TrackState::Lost, lik.sink());  // particle gain 1.25
  EXPECT_EQ(b.particle_count(3), 4);      // 3.75
  EXPECT_EQ(b.particle_count(2), 3);      // 2.5 rounds away from zero
}

TEST(ParticleCount, TargetIsFixedWithoutAdaptationAndClampsTheFreeDof) {
  FilterOptions o;
  o.particles = 77;
  o.min_particles = 150;
  o.max_particles = 500;
  EXPECT_EQ(filter::target_particles(o, 3), 77);
  o.adapt_particles = true;
  EXPECT_EQ(filter::target_particles(o, -2), 150);
  EXPECT_EQ(filter::target_particles(o, 2), 267);  // 150 + 350 / 3 = 266.67
  EXPECT_EQ(filter::target_particles(o, 9), 500);
}

TEST(ParticleCount, KldCountIsClampedBetweenMinAndMaxParticles) {
  FilterOptions o;
  o.kld = true;
  o.min_particles = 120;
  o.max_particles = 400;
  const int n = 400;
  sdk::ParticleSet ps;
  ps.resize(n);
  for (int i = 0; i < n; ++i) {
    // Each particle in its own translation bin (2 bins apart), identity rotation.
    ps.t[3 * i] = static_cast<float>(0.01 * i + 0.0025);
    ps.t[3 * i + 1] = 0.0025f;
    ps.t[3 * i + 2] = 0.5025f;
    ps.q[4 * i + 3] = 1.0f;
  }
  // All weight on one particle: one bin, bound 1, clamped up to min.
  std::vector<double> w(n, 0.0);
  w[17] = 1.0;
  EXPECT_EQ(filter::kld_particles(o, 3, ps, w), 120);
  // Uniform over 400 distinct bins: the bound (~ 4700) is clamped down to max.
  w.assign(n, 1.0 / n);
  EXPECT_GT(filter::kld_bound(n, o.kld_epsilon, o.kld_delta), 400.0);
  EXPECT_EQ(filter::kld_particles(o, 3, ps, w), 400);
  // In between: 10 equally weighted particles = 10 bins -> ceil(kld_bound(10)).
  w.assign(n, 0.0);
  for (int i = 0; i < 10; ++i) w[i] = 0.1;
  o.min_particles = 1;
  const int expected = static_cast<int>(std::ceil(filter::kld_bound(10, 0.05, 0.01)));
  ASSERT_GT(expected, 1);
  ASSERT_LT(expected, 400);
  EXPECT_EQ(filter::kld_particles(o, 3, ps, w), expected);
}

// ---- the adaptive motion model's bookkeeping ----------------------------------------------------

namespace {
FrameMeasurement at(double x, double distance, bool weighted = true) {
  FrameMeasurement m = measured(x, weighted);
  m.best_distance = distance;
  return m;
}
}  // namespace

TEST(TrackBookkeeping, TheBestDistancesRiseAboveItsRunningLevelDegradesThenLoses) {
  FilterOptions o;  // degraded_rise 0.035, lost_rise 0.12
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(b.conclude(i, 0.1 * i, at(0, 0.30), 6, nullptr, lik.sink()).state,
              TrackState::Tracking);
  EXPECT_NEAR(b.reference_distance(), 0.30, 1e-12);
  EXPECT_EQ(b.classify(at(0, 0.33)), TrackState::Tracking);
  EXPECT_EQ(b.classify(at(0, 0.34)), TrackState::Degraded);
  EXPECT_EQ(b.classify(at(0, 0.41)), TrackState::Degraded);
  EXPECT_EQ(b.classify(at(0, 0.43)), TrackState::Lost);
  // A lost frame leaves the level alone, a degraded one moves it five times slower than a
  // tracking one: a track sliding off cannot raise its own bar, a lasting change of the scene can.
  b.conclude(5, 0.5, at(0, 0.50), 6, nullptr, lik.sink());
  EXPECT_NEAR(b.reference_distance(), 0.30, 1e-12);
  b.conclude(6, 0.6, at(0, 0.34), 6, nullptr, lik.sink());
  EXPECT_NEAR(b.reference_distance(), 0.30 + 0.2 * 0.1 * 0.04, 1e-12);
}

TEST(TrackBookkeeping, InnovationWidensTheNoiseUpToItsCeiling) {
  FilterOptions o;
  o.adapt_color = false;
  o.velocity = 1.0;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  b.conclude(0, 0.0, at(0.0, 0.3), 6, nullptr, lik.sink());
  b.conclude(1, 0.1, at(0.0, 0.3), 6, nullptr, lik.sink());
  EXPECT_DOUBLE_EQ(b.noise_t(), o.noise_t) << "no innovation: the floor";
  b.conclude(2, 0.2, at(0.01, 0.3), 6, nullptr, lik.sink());  // 1 cm off the still prediction
  EXPECT_NEAR(b.noise_t(), o.noise_t + o.innovation_gain * (0.01 - o.noise_t), 1e-12)
      << "the innovation beyond the floor's own spread";
  b.conclude(3, 0.3, at(0.5, 0.3), 6, nullptr, lik.sink());  // far off: the ceiling
  EXPECT_DOUBLE_EQ(b.noise_t(), o.noise_t_max);
}

TEST(TrackBookkeeping, LostSearchesFromTheLastGoodPoseEverWiderAndReportsIt) {
  FilterOptions o;
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  for (int i = 0; i < 4; ++i) b.conclude(i, 0.1 * i, at(0.01 * i, 0.3), 6, nullptr, lik.sink());
  const sdk::motion::Step tracking = b.motion(sdk::Subspace{}, 0.4);
  EXPECT_EQ(tracking.anchored, 0);
  EXPECT_FLOAT_EQ(tracking.wide_share, static_cast<float>(o.wide_share));
  // Lost at x = 0.3 (the particles went there); the estimate is the anchor: the last good pose
  // (x = 0.03) moved along its velocity, not the particles' mean.
  const sdk::Estimate lost = b.conclude(4, 0.4, at(0.3, 0.9), 6, nullptr, lik.sink());
  EXPECT_EQ(lost.state, TrackState::Lost);
  EXPECT_GT(lost.world_from_object.t[0], 0.03);
  EXPECT_LT(lost.world_from_object.t[0], 0.06);
  double prev_wide = 0, prev_radius = 0, first_radius = 0;
  for (int i = 5; i < 25; ++i) {
    const sdk::motion::Step m = b.motion(sdk::Subspace{}, 0.1 * i);
    EXPECT_EQ(m.anchored, 1);
    EXPECT_FLOAT_EQ(m.wide_share, static_cast<float>(o.lost_wide_share));
    EXPECT_GE(m.wide_t, prev_wide);
    EXPECT_LE(m.wide_t, o.search_t_max);
    prev_wide = m.wide_t;
    const sdk::Estimate e = b.conclude(i, 0.1 * i, at(0.3, 0.9), 6, nullptr, lik.sink());
    const sdk::motion::Step next = b.motion(sdk::Subspace{}, 0.1 * (i + 1));
    EXPECT_GE(e.search_radius, 2 * next.wide_t) << "the regions cover the next frame's search";
    if (i == 5) first_radius = e.search_radius;
    prev_radius = e.search_radius;
  }
  EXPECT_DOUBLE_EQ(prev_wide, o.search_t_max) << "the search stops growing at search_t_max";
  EXPECT_GT(prev_radius, 3 * first_radius) << "the regions widen with the search";
  // Found again: back to the tracking prediction and tight regions.
  const sdk::Estimate found = b.conclude(12, 1.2, at(0.05, 0.3), 6, nullptr, lik.sink());
  EXPECT_EQ(found.state, TrackState::Tracking);
  EXPECT_EQ(b.motion(sdk::Subspace{}, 1.3).anchored, 0);
  EXPECT_LT(found.search_radius, prev_radius);
}

TEST(TrackBookkeeping, ADegradedEstimatesMotionDoesNotDriveThePrediction) {
  FilterOptions o;
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  for (int i = 0; i < 4; ++i) b.conclude(i, 0.1 * i, at(0.01 * i, 0.3), 6, nullptr, lik.sink());
  double t[3], q[4];
  drift(b, 0.3, 0.1, t, q);
  const double before = t[0];
  EXPECT_GT(before, 0.005);
  b.conclude(4, 0.4, at(0.2, 0.34), 6, nullptr, lik.sink());  // degraded, far ahead
  drift(b, 0.4, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.5 * before, 1e-12) << "the velocity only decays";
}

TEST(TrackBookkeeping, AdaptiveDriftIgnoresMotionWithinTheEstimatesJitter) {
  FilterOptions o;  // adaptive, noise_t 4 mm: no drift below 2 mm a frame, all of it from 4 mm
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  double t[3], q[4];
  b.conclude(0, 0.0, at(0.0, 0.3), 6, nullptr, lik.sink());
  // The first motion is taken whole: v = 2 mm per frame, half the floor noise.
  b.conclude(1, 0.1, at(0.002, 0.3), 6, nullptr, lik.sink());
  drift(b, 0.1, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "2 mm a frame: jitter";
  b.conclude(2, 0.2, at(0.012, 0.3), 6, nullptr, lik.sink());  // 10 mm a frame now
  drift(b, 0.2, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.6 * 0.010 + 0.4 * 0.002, 1e-12) << "above 4 mm a frame: all of it";
}

// The reset's zero velocity is no measurement: the first motion after a start, and after a lost
// frame, drives the next prediction whole; later ones are smoothed (0.6 new, 0.4 old).
TEST(TrackBookkeeping, FirstMotionAfterAStartOrALossIsTakenWhole) {
  FilterOptions o;
  o.adapt_color = false;
  TrackBookkeeping b(o, 0.0);
  RecordingLikelihood lik;
  double t[3], q[4];
  b.conclude(0, 0.0, at(0.0, 0.3), 6, nullptr, lik.sink());
  b.conclude(1, 0.1, at(0.02, 0.3), 6, nullptr, lik.sink());  // 20 mm a frame
  drift(b, 0.1, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.02, 1e-12) << "the first motion, whole";
  b.conclude(2, 0.2, at(0.03, 0.3), 6, nullptr, lik.sink());  // 10 mm a frame
  drift(b, 0.2, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.6 * 0.01 + 0.4 * 0.02, 1e-12) << "then smoothed";
  const sdk::Estimate lost = b.conclude(3, 0.3, at(0.5, 0.9), 6, nullptr, lik.sink());
  ASSERT_EQ(lost.state, sdk::TrackState::Lost);
  drift(b, 0.3, 0.1, t, q);
  EXPECT_DOUBLE_EQ(t[0], 0.0) << "a lost frame forgets the velocity";
  b.conclude(4, 0.4, at(0.10, 0.3), 6, nullptr, lik.sink());
  b.conclude(5, 0.5, at(0.125, 0.3), 6, nullptr, lik.sink());  // 25 mm a frame
  drift(b, 0.5, 0.1, t, q);
  EXPECT_NEAR(t[0], 0.025, 1e-12) << "the first motion after the loss, whole";
}
