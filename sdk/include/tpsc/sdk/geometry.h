// Small rigid-body math shared by CPU and CUDA code (every function is __host__ __device__ under
// nvcc), so that the constraint projection and the noise model are one implementation.
// Quaternions are (x, y, z, w), unit.
#pragma once

#include <cmath>

#include "tpsc/sdk/host_device.h"
#include "tpsc/sdk/types.h"

namespace tpsc::sdk::geom {

template <class S>
TPSC_HD void quat_mul(const S a[4], const S b[4], S out[4]) {
  const S x = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
  const S y = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
  const S z = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
  const S w = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
  out[0] = x;
  out[1] = y;
  out[2] = z;
  out[3] = w;
}

template <class S>
TPSC_HD void quat_normalize(S q[4]) {
  const S n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (n > S(0)) {
    for (int i = 0; i < 4; ++i) q[i] /= n;
  } else {
    q[0] = q[1] = q[2] = S(0);
    q[3] = S(1);
  }
}

// Rotation matrix (row-major 3x3) of a unit quaternion.
template <class S>
TPSC_HD void quat_to_matrix(const S q[4], S R[9]) {
  const S x = q[0], y = q[1], z = q[2], w = q[3];
  R[0] = 1 - 2 * (y * y + z * z);
  R[1] = 2 * (x * y - z * w);
  R[2] = 2 * (x * z + y * w);
  R[3] = 2 * (x * y + z * w);
  R[4] = 1 - 2 * (x * x + z * z);
  R[5] = 2 * (y * z - x * w);
  R[6] = 2 * (x * z - y * w);
  R[7] = 2 * (y * z + x * w);
  R[8] = 1 - 2 * (x * x + y * y);
}

template <class S>
TPSC_HD void rotate(const S R[9], const S v[3], S out[3]) {
  const S a = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
  const S b = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
  const S c = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
  out[0] = a;
  out[1] = b;
  out[2] = c;
}

// Quaternion of the rotation vector w (axis * angle).
template <class S>
TPSC_HD void quat_from_rotvec(const S w[3], S q[4]) {
  const S angle = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (angle < S(1e-12)) {
    q[0] = w[0] * S(0.5);
    q[1] = w[1] * S(0.5);
    q[2] = w[2] * S(0.5);
    q[3] = S(1);
    quat_normalize(q);
    return;
  }
  const S s = std::sin(angle * S(0.5)) / angle;
  q[0] = w[0] * s;
  q[1] = w[1] * s;
  q[2] = w[2] * s;
  q[3] = std::cos(angle * S(0.5));
}

// Rotation vector of a unit quaternion, angle in [0, pi].
template <class S>
TPSC_HD void rotvec_from_quat(const S q_in[4], S w[3]) {
  S q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  if (q[3] < 0)
    for (int i = 0; i < 4; ++i) q[i] = -q[i];
  const S s = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  if (s < S(1e-12)) {
    w[0] = 2 * q[0];
    w[1] = 2 * q[1];
    w[2] = 2 * q[2];
    return;
  }
  const S angle = 2 * std::atan2(s, q[3]);
  for (int i = 0; i < 3; ++i) w[i] = q[i] / s * angle;
}

// Smallest rotation (as a quaternion) that turns unit vector a onto unit vector b.
template <class S>
TPSC_HD void quat_between(const S a[3], const S b[3], S q[4]) {
  const S c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  const S d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  if (d < S(-0.999999)) {
    // Opposite: any axis orthogonal to a.
    S axis[3] = {S(0), -a[2], a[1]};
    if (std::fabs(a[0]) > S(0.9)) {
      axis[0] = a[2];
      axis[1] = S(0);
      axis[2] = -a[0];
    }
    const S n = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    q[0] = axis[0] / n;
    q[1] = axis[1] / n;
    q[2] = axis[2] / n;
    q[3] = S(0);
    return;
  }
  q[0] = c[0];
  q[1] = c[1];
  q[2] = c[2];
  q[3] = S(1) + d;
  quat_normalize(q);
}

// Projects a pose (t, q) onto the constraint subspace (method.md §4): the rotation first (one
// direction pair: the smallest turn that makes R·model_dir parallel to ±fixed_dir, whichever sign
// is nearer; two or more pairs: the solver's fixed rotation), then the translation onto the affine
// set n_i·(R m_i + u) = c_i through the precomputed pseudo-inverse.
template <class S>
TPSC_HD void project_pose(const Subspace& sub, S t[3], S q[4]) {
  if (sub.num_direction_pairs >= 2) {
    for (int i = 0; i < 4; ++i) q[i] = S(sub.fixed_q[i]);
  } else if (sub.num_direction_pairs == 1) {
    S R[9];
    quat_to_matrix(q, R);
    const S m[3] = {S(sub.model_dir[0]), S(sub.model_dir[1]), S(sub.model_dir[2])};
    S a[3];
    rotate(R, m, a);
    S f[3] = {S(sub.fixed_dir[0]), S(sub.fixed_dir[1]), S(sub.fixed_dir[2])};
    if (a[0] * f[0] + a[1] * f[1] + a[2] * f[2] < 0) {
      f[0] = -f[0];
      f[1] = -f[1];
      f[2] = -f[2];
    }
    S dq[4], out[4];
    quat_between(a, f, dq);
    quat_mul(dq, q, out);
    quat_normalize(out);
    for (int i = 0; i < 4; ++i) q[i] = out[i];
  }
  if (sub.num_rows > 0) {
    S R[9];
    quat_to_matrix(q, R);
    S delta[3] = {0, 0, 0};
    for (int i = 0; i < sub.num_rows; ++i) {
      const S m[3] = {S(sub.row_m[i][0]), S(sub.row_m[i][1]), S(sub.row_m[i][2])};
      S rm[3];
      rotate(R, m, rm);
      const S n0 = S(sub.row_n[i][0]), n1 = S(sub.row_n[i][1]), n2 = S(sub.row_n[i][2]);
      // residual b_i - A_i u = c_i - n_i·(R m_i) - n_i·u
      const S r =
          S(sub.row_c[i]) - (n0 * (rm[0] + t[0]) + n1 * (rm[1] + t[1]) + n2 * (rm[2] + t[2]));
      for (int k = 0; k < 3; ++k) delta[k] += S(sub.pinv[k][i]) * r;
    }
    for (int k = 0; k < 3; ++k) t[k] += delta[k];
  }
}

// Process noise (eq. 3): given standard normal draws xi_t, xi_r (3 each), returns the translation
// and rotation-vector increments  N diag(w_def) xi_free + S sigma xi_controlled  in world frame.
template <class S>
TPSC_HD void subspace_noise(const Subspace& sub, S w_def_t, S w_def_r, const S xi_t[3],
                            const S xi_r[3], S dt[3], S dr[3]) {
  for (int k = 0; k < 3; ++k) dt[k] = dr[k] = S(0);
  for (int c = 0; c < 3; ++c) {
    const S st = (c < sub.free_translation ? w_def_t : S(sub.sigma_t)) * xi_t[c];
    const S sr = (c < sub.free_rotation ? w_def_r : S(sub.sigma_r)) * xi_r[c];
    for (int k = 0; k < 3; ++k) {
      dt[k] += S(sub.basis_t[k][c]) * st;
      dr[k] += S(sub.basis_r[k][c]) * sr;
    }
  }
}

}  // namespace tpsc::sdk::geom
