#include "tpsc/filter/track_bookkeeping.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tpsc/sdk/geometry.h"

namespace tpsc::filter {

namespace geom = sdk::geom;

TrackBookkeeping::TrackBookkeeping(const FilterOptions& options, double color_weight)
    : opt_(options), alpha_base_(color_weight), alpha_c_(color_weight) {
  if (opt_.particles < 1) throw std::invalid_argument("particles must be >= 1");
  if (opt_.min_particles < 1 || opt_.max_particles < opt_.min_particles)
    throw std::invalid_argument("need 1 <= min_particles <= max_particles");
}

double TrackBookkeeping::restart() {
  alpha_c_ = alpha_base_;
  noise_gain_ = particle_gain_ = 1.0;
  good_streak_ = 0;
  have_prev_ = false;
  for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = 0.0;
  return alpha_c_;
}

int TrackBookkeeping::particle_count(int requested) const {
  return std::max(1, static_cast<int>(std::lround(requested * particle_gain_)));
}

void TrackBookkeeping::drift(double t[3], double q[4]) const {
  const double g = opt_.velocity;
  const double r[3] = {g * vel_r_[0], g * vel_r_[1], g * vel_r_[2]};
  for (int k = 0; k < 3; ++k) t[k] = g * vel_t_[k];
  geom::quat_from_rotvec(r, q);
}

sdk::TrackState TrackBookkeeping::classify(bool weighted, double log_best,
                                           double ess_fraction) const {
  if (!weighted || log_best < std::log(opt_.lost_likelihood) || ess_fraction < opt_.lost_ess)
    return sdk::TrackState::Lost;
  if (log_best < std::log(opt_.degraded_likelihood) || ess_fraction < opt_.degraded_ess)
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
  e.state = classify(m.weighted, m.log_best, e.effective_sample_size / m.particles);
  e.color_weight = alpha_c_;  // the weight this frame was evaluated with
  update_velocity(e);
  adapt(e.state, likelihood);  // for the next frame
  return e;
}

void TrackBookkeeping::update_velocity(const sdk::Estimate& e) {
  // An exponentially smoothed frame-to-frame motion (0.6 new, 0.4 old); a lost frame forgets
  // it, since its estimate is no evidence of where the object went.
  if (e.state == sdk::TrackState::Lost) {
    have_prev_ = false;
    for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = 0.0;
    return;
  }
  if (have_prev_) {
    const auto& p = prev_;
    const auto& c = e.world_from_object;
    const Eigen::Quaterniond qp(p.q[3], p.q[0], p.q[1], p.q[2]), qc(c.q[3], c.q[0], c.q[1], c.q[2]);
    const Eigen::Quaterniond dq = qc * qp.conjugate();
    const double dqa[4] = {dq.x(), dq.y(), dq.z(), dq.w()};
    double w[3];
    geom::rotvec_from_quat(dqa, w);
    for (int k = 0; k < 3; ++k) {
      vel_t_[k] = 0.6 * (c.t[k] - p.t[k]) + 0.4 * vel_t_[k];
      vel_r_[k] = 0.6 * w[k] + 0.4 * vel_r_[k];
    }
  }
  prev_ = e.world_from_object;
  have_prev_ = true;
}

void TrackBookkeeping::adapt(sdk::TrackState state, const ColorWeightSink& likelihood) {
  if (!opt_.adapt_color) return;
  if (state != sdk::TrackState::Tracking) {
    good_streak_ = 0;
    alpha_c_ = std::min(std::max(opt_.color_max, alpha_base_), alpha_c_ + opt_.color_step);
    noise_gain_ = std::min(opt_.noise_gain_max, noise_gain_ + opt_.noise_gain_step);
    particle_gain_ = std::min(opt_.particle_gain_max, particle_gain_ + 0.25);
  } else if (++good_streak_ >= opt_.recovery_frames) {
    alpha_c_ = std::max(alpha_base_, alpha_c_ - opt_.color_decay);
    noise_gain_ = std::max(1.0, noise_gain_ - opt_.noise_gain_step);
    particle_gain_ = std::max(1.0, particle_gain_ - 0.25);
  }
  alpha_c_ = likelihood(alpha_c_);  // models without colour stay at 0
  if (alpha_c_ < alpha_base_) alpha_base_ = alpha_c_;
}

}  // namespace tpsc::filter
