// The particle motion model of one frame (method.md §5 eq. 2-3, with the robust extensions of
// docs/filter.md "Motion"), one definition for the CPU filter, the CUDA kernel and third-party
// filters: every particle is moved by the estimate's constant-velocity drift, projected onto the
// solver's subspace and perturbed by the process noise, except for three small, deterministic
// shares of the particles that keep the other hypotheses alive:
//   - `stop`: no drift (the object stopped: constant velocity must not overshoot);
//   - `free`: no projection, noise in all six DoF (a constraint that stopped holding: lift-off);
//   - `wide`: wide noise (a sudden move, and the widened search after a loss, which starts these
//     particles from an anchor: the last good pose moved along the last velocity).
// The share a particle belongs to comes from its own Philox draw (seed, stream, index, slot 3),
// so the prediction does not depend on threads or on the device.
#pragma once

#include <cstdint>

#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/random.h"
#include "tpsc/sdk/types.h"

namespace tpsc::sdk::motion {

struct Step {
  Subspace sub;                              // the solver's subspace (identity: unconstrained)
  double drift_t[3] = {0.0, 0.0, 0.0};       // constant-velocity displacement this frame, world
  double drift_q[4] = {0.0, 0.0, 0.0, 1.0};  // its rotation, world frame (q <- dq * q)
  double noise_t = 0.0, noise_r = 0.0;       // w_def this frame, per axis (m, rad)
  float stop_share = 0.0f;                   // particles predicted without the drift
  float free_share = 0.0f;                   // particles predicted without the projection
  float wide_share = 0.0f;                   // particles perturbed with wide_t / wide_r
  double wide_t = 0.0, wide_r = 0.0;         // their noise, per axis
  int anchored = 0;                          // wide particles start from the anchor pose
  double anchor_t[3] = {0.0, 0.0, 0.0};
  double anchor_q[4] = {0.0, 0.0, 0.0, 1.0};
};

// The share flags of particle `index` for this frame.
struct Shares {
  bool stop = false, free = false, wide = false;
};
TPSC_HD Shares shares_of(const Step& m, std::uint64_t seed, std::uint32_t stream,
                         std::uint32_t index) {
  float u[4];
  rng::uniform4(seed, stream, index, 3, u);
  Shares s;
  s.stop = u[0] < m.stop_share;
  s.free = u[1] < m.free_share;
  s.wide = u[2] < m.wide_share;
  return s;
}

// s <- f_proj(s + drift) + w for particle `index` (t: 3 floats, q: 4 floats, x y z w), in place.
TPSC_HD void predict_particle(const Step& m, std::uint64_t seed, std::uint32_t stream,
                              std::uint32_t index, float* T, float* Q) {
  const Shares s = shares_of(m, seed, stream, index);
  const bool anchor = s.wide && m.anchored;
  double t[3] = {T[0], T[1], T[2]};
  double q[4] = {Q[0], Q[1], Q[2], Q[3]};
  if (anchor)
    for (int k = 0; k < 4; ++k) {
      if (k < 3) t[k] = m.anchor_t[k];
      q[k] = m.anchor_q[k];
    }
  geom::quat_normalize(q);
  if (!s.stop && !anchor) {
    double qd[4];
    geom::quat_mul(m.drift_q, q, qd);
    for (int k = 0; k < 4; ++k) q[k] = qd[k];
    for (int k = 0; k < 3; ++k) t[k] += m.drift_t[k];
  }
  const Subspace none;
  const Subspace& sub = s.free ? none : m.sub;
  geom::project_pose(sub, t, q);
  float xi[8];
  rng::normal4(seed, stream, index, 0, xi);
  rng::normal4(seed, stream, index, 1, xi + 4);
  const double xt[3] = {xi[0], xi[1], xi[2]}, xr[3] = {xi[3], xi[4], xi[5]};
  double dt[3], dr[3], dq[4], qn[4];
  geom::subspace_noise(sub, s.wide ? m.wide_t : m.noise_t, s.wide ? m.wide_r : m.noise_r, xt, xr,
                       dt, dr);
  geom::quat_from_rotvec(dr, dq);
  geom::quat_mul(dq, q, qn);  // world-frame rotation increment
  geom::quat_normalize(qn);
  for (int k = 0; k < 3; ++k) T[k] = static_cast<float>(t[k] + dt[k]);
  for (int k = 0; k < 4; ++k) Q[k] = static_cast<float>(qn[k]);
}

}  // namespace tpsc::sdk::motion
