#include "tpsc/filter/track_bookkeeping.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tpsc/sdk/geometry.h"

namespace tpsc::filter {

namespace geom = sdk::geom;

constexpr double kNew = 0.6;  // the velocity's smoothing: weight of the newest motion

namespace {
// The rotation (world-frame rotation vector) that takes pose a's orientation to b's.
void rotation_between(const sdk::Pose& a, const sdk::Pose& b, double w[3]) {
  const Eigen::Quaterniond qa(a.q[3], a.q[0], a.q[1], a.q[2]), qb(b.q[3], b.q[0], b.q[1], b.q[2]);
  const Eigen::Quaterniond dq = qb * qa.conjugate();
  const double d[4] = {dq.x(), dq.y(), dq.z(), dq.w()};
  geom::rotvec_from_quat(d, w);
}
double norm3(const double v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
}  // namespace

TrackBookkeeping::TrackBookkeeping(const FilterOptions& options, double color_weight)
    : opt_(options), alpha_base_(color_weight), alpha_c_(color_weight) {
  if (opt_.particles < 1) throw std::invalid_argument("particles must be >= 1");
  if (opt_.min_particles < 1 || opt_.max_particles < opt_.min_particles)
    throw std::invalid_argument("need 1 <= min_particles <= max_particles");
  if (opt_.motion != "fixed" && opt_.motion != "adaptive")
    throw std::invalid_argument("motion '" + opt_.motion + "': expected fixed or adaptive");
}

double TrackBookkeeping::restart() {
  alpha_c_ = alpha_base_;
  noise_gain_ = particle_gain_ = 1.0;
  good_streak_ = 0;
  have_prev_ = prev_tracking_ = false;
  for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = good_vel_t_[k] = 0.0;
  have_velocity_ = false;
  innov_t_ = innov_r_ = 0.0;
  have_ref_ = false;
  ref_distance_ = 0.0;
  lost_frames_ = 0;
  have_good_ = false;
  return alpha_c_;
}

int TrackBookkeeping::particle_count(int requested) const {
  return std::max(1, static_cast<int>(std::lround(requested * particle_gain_)));
}

// "adaptive" widens by the innovation instead of the recovery's noise gain (its search while lost
// is the wide share's).
double TrackBookkeeping::noise_t() const {
  return spread(opt_.noise_t, opt_.noise_t_max, innov_t_);
}

double TrackBookkeeping::noise_r() const {
  return spread(opt_.noise_r, opt_.noise_r_max, innov_r_);
}

double TrackBookkeeping::spread(double floor, double ceiling, double innovation) const {
  if (!adaptive()) return floor * noise_gain_;
  return std::min(std::max(floor, ceiling), floor + opt_.innovation_gain * innovation);
}

double TrackBookkeeping::elapsed(double stamp) const {
  const double dt = stamp - prev_stamp_;
  return have_prev_ && dt > 0.0 && std::isfinite(dt) ? dt : frame_dt_;
}

void TrackBookkeeping::drift_over(double dt, double t[3], double q[4]) const {
  double g = opt_.velocity * dt;
  if (adaptive()) {
    // A drift below half the floor noise is the estimate's own jitter (extrapolating it makes a
    // still object wander); the floor noise covers such slow motion anyway. Full drift from the
    // floor noise on, linear in between.
    const double d = norm3(vel_t_) * g, n = opt_.noise_t;
    g *= std::clamp((d - 0.5 * n) / (0.5 * n), 0.0, 1.0);
  }
  const double r[3] = {g * vel_r_[0], g * vel_r_[1], g * vel_r_[2]};
  for (int k = 0; k < 3; ++k) t[k] = g * vel_t_[k];
  geom::quat_from_rotvec(r, q);
}

sdk::motion::Step TrackBookkeeping::motion(const sdk::Subspace& sub, double stamp) const {
  sdk::motion::Step m;
  m.sub = sub;
  const bool drifts = opt_.velocity > 0.0;
  if (drifts) drift_over(elapsed(stamp), m.drift_t, m.drift_q);
  m.noise_t = noise_t();
  m.noise_r = noise_r();
  if (!adaptive()) return m;
  if (drifts && norm3(m.drift_t) > 0.25 * opt_.noise_t) m.stop_share = float(opt_.stop_share);
  if (!sub.unconstrained()) m.free_share = float(opt_.free_share);
  m.wide_share = float(opt_.wide_share);
  m.wide_t = std::min(opt_.search_t_max, opt_.wide_gain * m.noise_t);
  m.wide_r = std::min(opt_.search_r_max, opt_.wide_gain * m.noise_r);
  if (lost_frames_ > 0 && have_good_) {
    // The widening search: from the anchor, ever wider while the object is not found.
    const double grow = std::pow(opt_.search_growth, lost_frames_ - 1);
    m.wide_share = float(std::max(opt_.wide_share, opt_.lost_wide_share));
    m.wide_t = std::max(m.wide_t, std::min(opt_.search_t_max, opt_.search_t * grow));
    m.wide_r = std::max(m.wide_r, std::min(opt_.search_r_max, opt_.search_r * grow));
    m.anchored = 1;
    anchor(stamp, m.anchor_t, m.anchor_q);
  }
  return m;
}

void TrackBookkeeping::anchor(double stamp, double t[3], double q[4]) const {
  // The last good pose moved along its velocity, slowing down with a time constant of 1 s (a
  // hidden object keeps moving for a while, then comes to rest), at most search_t_max.
  const double dt = std::max(0.0, stamp - good_stamp_);
  const double tau = 1.0, travel_s = tau * (1.0 - std::exp(-dt / tau));
  double travel[3];
  for (int k = 0; k < 3; ++k) travel[k] = good_vel_t_[k] * travel_s;
  const double len = norm3(travel), cap = opt_.search_t_max;
  const double s = len > cap ? cap / len : 1.0;
  for (int k = 0; k < 3; ++k) t[k] = good_.t[k] + s * travel[k];
  for (int k = 0; k < 4; ++k) q[k] = good_.q[k];
}

bool TrackBookkeeping::found_nothing(double distance) const {
  return have_ref_ && opt_.lost_rise > 0 && distance > ref_distance_ + opt_.lost_rise;
}

sdk::motion::Step TrackBookkeeping::refinement(const sdk::motion::Step& first,
                                               const FrameMeasurement& m, int pass) const {
  sdk::motion::Step r;
  r.sub = first.sub;
  r.free_share = first.free_share;
  if (pass == 1 && found_nothing(m.first_distance)) {
    r.noise_t = first.noise_t;
    r.noise_r = first.noise_r;
    r.wide_share = static_cast<float>(opt_.lost_wide_share);
    r.wide_t = 2.0 * opt_.search_t;
    r.wide_r = opt_.search_r;
    return r;
  }
  r.noise_t = opt_.refine_scale * first.noise_t;
  r.noise_r = opt_.refine_scale * first.noise_r;
  return r;
}

bool TrackBookkeeping::wants_refinement(const FrameMeasurement& m, int passes_done) const {
  if (!adaptive() || !m.weighted || !have_ref_) return false;
  const int passes = opt_.refine_passes + (found_nothing(m.first_distance) ? 2 : 0);
  if (passes_done >= passes) return false;
  return m.best_distance > ref_distance_ + opt_.refine_rise;
}

sdk::TrackState TrackBookkeeping::classify(const FrameMeasurement& m) const {
  const double ess = m.particles > 0 ? m.effective_sample_size / m.particles : 0.0;
  const double rise = have_ref_ ? m.best_distance - ref_distance_ : 0.0;
  if (!m.weighted || m.log_best < std::log(opt_.lost_likelihood) || ess < opt_.lost_ess ||
      (opt_.lost_rise > 0 && rise > opt_.lost_rise))
    return sdk::TrackState::Lost;
  if (m.log_best < std::log(opt_.degraded_likelihood) || ess < opt_.degraded_ess ||
      (opt_.degraded_rise > 0 && rise > opt_.degraded_rise))
    return sdk::TrackState::Degraded;
  return sdk::TrackState::Tracking;
}

sdk::Estimate TrackBookkeeping::conclude(int frame, double stamp, const FrameMeasurement& m,
                                         int free_dof, const sdk::ConstraintSet* constraints,
                                         const ColorWeightSink& likelihood) {
  sdk::Estimate e;
  e.index = frame;
  e.stamp = stamp;
  e.world_from_object = m.mean;
  e.particles = m.particles;
  e.effective_sample_size = m.effective_sample_size;
  e.best_likelihood = m.weighted ? std::exp(m.log_best) : 0.0;
  e.mean_distance = m.weighted ? m.best_distance : 1.0;
  e.free_dof = free_dof;
  if (constraints) e.constraints = constraints->active;
  e.state = classify(m);
  if (e.state == sdk::TrackState::Lost && adaptive() && have_good_) {
    // Lost: the particles' mean is where the search is, not where the object is; the best guess
    // is the last good pose moved along its velocity (a brief occlusion keeps the track).
    double t[3], q[4];
    anchor(stamp, t, q);
    e.world_from_object.t = {t[0], t[1], t[2]};
    e.world_from_object.q = {q[0], q[1], q[2], q[3]};
  }
  e.color_weight = alpha_c_;  // the weight this frame was evaluated with
  update_motion(e);
  update_reference(e, m.best_distance);
  adapt(e.state, likelihood);  // for the next frame
  for (int k = 0; k < 3; ++k) {
    e.velocity[k] = vel_t_[k];
    e.angular_velocity[k] = vel_r_[k];
  }
  e.search_radius = search_radius(e);
  return e;
}

void TrackBookkeeping::update_motion(const sdk::Estimate& e) {
  // The velocity: exponentially smoothed (0.6 new, 0.4 old) motion per second; a lost frame
  // forgets it, since its estimate is no evidence of where the object went. The innovation: how
  // far the estimate landed from where the drift predicted it, a peak that decays by 0.7 a frame.
  const double dt = elapsed(e.stamp);
  if (e.state == sdk::TrackState::Lost) {
    have_prev_ = have_velocity_ = false;
    for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = 0.0;
    return;
  }
  const bool tracking = e.state == sdk::TrackState::Tracking;
  if (adaptive() && have_prev_ && !(tracking && prev_tracking_)) {
    // A degraded estimate may be sliding off the object, and the step from one onto the object
    // again is a recovery, not a motion: neither may drive the next prediction (that runs away),
    // so the velocity only decays.
    for (int k = 0; k < 3; ++k) {
      vel_t_[k] *= 0.5;
      vel_r_[k] *= 0.5;
    }
  } else if (have_prev_) {
    double w[3], dtr[3], dq[4];
    rotation_between(prev_, e.world_from_object, w);
    drift_over(dt, dtr, dq);
    double it[3];
    for (int k = 0; k < 3; ++k) it[k] = e.world_from_object.t[k] - (prev_.t[k] + dtr[k]);
    double dr[3];
    const double g = opt_.velocity * dt;
    for (int k = 0; k < 3; ++k) dr[k] = w[k] - g * vel_r_[k];
    // An innovation within the floor's own spread is the estimate's jitter, not a motion the
    // prediction missed: only the excess widens the noise (else a still object jitters more).
    innov_t_ = std::max(std::max(0.0, norm3(it) - opt_.noise_t), 0.7 * innov_t_);
    innov_r_ = std::max(std::max(0.0, norm3(dr) - opt_.noise_r), 0.7 * innov_r_);
    // The first motion after a start or a loss is taken whole: the reset's zero is no
    // measurement, and smoothing with it makes a fast object outrun the first predictions.
    const double a = adaptive() && !have_velocity_ ? 1.0 : kNew;
    for (int k = 0; k < 3; ++k) {
      vel_t_[k] = a * (e.world_from_object.t[k] - prev_.t[k]) / dt + (1 - a) * vel_t_[k];
      vel_r_[k] = a * w[k] / dt + (1 - a) * vel_r_[k];
    }
    have_velocity_ = true;
    frame_dt_ = dt;
  }
  prev_ = e.world_from_object;
  prev_stamp_ = e.stamp;
  have_prev_ = true;
  prev_tracking_ = tracking;
}

void TrackBookkeeping::update_reference(const sdk::Estimate& e, double best_distance) {
  if (e.state == sdk::TrackState::Lost) {
    ++lost_frames_;
    return;
  }
  lost_frames_ = 0;
  if (e.state == sdk::TrackState::Degraded) {
    // A lasting change of the scene (an occluder that stays, a turn that shows less of the
    // object) moves the level too, five times slower: a sudden rise stays flagged.
    if (have_ref_) ref_distance_ += 0.2 * opt_.reference_rate * (best_distance - ref_distance_);
    return;
  }
  have_good_ = true;
  good_ = e.world_from_object;
  good_stamp_ = e.stamp;
  for (int k = 0; k < 3; ++k) good_vel_t_[k] = vel_t_[k];
  if (!have_ref_) {
    ref_distance_ = best_distance;
    have_ref_ = true;
  } else {
    ref_distance_ += opt_.reference_rate * (best_distance - ref_distance_);
  }
}

double TrackBookkeeping::search_radius(const sdk::Estimate& e) const {
  // Three sigma of the next prediction's noise around the estimate moved by its velocity: the
  // regions stay tight while tracking (the wide share explores inside them). While lost, the
  // widening search: two sigma of it around the anchor, plus the distance to the anchor.
  const sdk::motion::Step m = motion(sdk::Subspace{}, e.stamp + frame_dt_);
  double r = 3.0 * m.noise_t;
  if (m.anchored) {
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = m.anchor_t[k] - e.world_from_object.t[k];
    r = std::max(r, norm3(d) + 2.0 * m.wide_t);
  }
  return r;
}

void TrackBookkeeping::adapt(sdk::TrackState state, const ColorWeightSink& likelihood) {
  if (!opt_.adapt_color) return;
  // "adaptive" reacts to lost frames only: a degraded frame (often a partial occlusion) that
  // changed alpha_c would change the scale of D, and with it the state's running level.
  const bool bad = adaptive() ? state == sdk::TrackState::Lost : state != sdk::TrackState::Tracking;
  if (bad) {
    good_streak_ = 0;
    alpha_c_ = std::min(std::max(opt_.color_max, alpha_base_), alpha_c_ + opt_.color_step);
    noise_gain_ = std::min(opt_.noise_gain_max, noise_gain_ + opt_.noise_gain_step);
    particle_gain_ = std::min(opt_.particle_gain_max, particle_gain_ + 0.25);
  } else if (state == sdk::TrackState::Tracking && ++good_streak_ >= opt_.recovery_frames) {
    alpha_c_ = std::max(alpha_base_, alpha_c_ - opt_.color_decay);
    noise_gain_ = std::max(1.0, noise_gain_ - opt_.noise_gain_step);
    particle_gain_ = std::max(1.0, particle_gain_ - 0.25);
  }
  alpha_c_ = likelihood(alpha_c_);  // models without colour stay at 0
  if (alpha_c_ < alpha_base_) alpha_base_ = alpha_c_;
}

}  // namespace tpsc::filter
