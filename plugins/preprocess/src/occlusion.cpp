// Which model points other objects hide (docs/multi-object.md, "Mutual occlusion").
#include <algorithm>
#include <cmath>

#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/geometry.h"

namespace tpsc::pre {
namespace {

struct Placed {
  double R[9];  // world_from_object rotation, row-major
  double t[3];
  double centre[3], half[3];  // the box, object frame
};

Placed place(const OccluderBox& b, const sdk::Pose& pose) {
  Placed p;
  double q[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]};
  sdk::geom::quat_normalize(q);
  sdk::geom::quat_to_matrix(q, p.R);
  for (int k = 0; k < 3; ++k) {
    p.t[k] = pose.t[k];
    p.centre[k] = b.centre[k];
    p.half[k] = b.half[k];
  }
  return p;
}

// Whether the segment from a to c (world) passes through the placed box (slab test over the
// segment's parameter in [0, 1]).
bool segment_hits(const Placed& box, const double a[3], const double c[3]) {
  double lo = 0.0, hi = 1.0;
  for (int k = 0; k < 3; ++k) {
    // Object-frame coordinate k of a (relative to the box centre) and of c - a: R^T rows.
    double ak = -box.centre[k], dk = 0.0;
    for (int j = 0; j < 3; ++j) {
      ak += box.R[3 * j + k] * (a[j] - box.t[j]);
      dk += box.R[3 * j + k] * (c[j] - a[j]);
    }
    if (std::fabs(dk) < 1e-12) {
      if (std::fabs(ak) > box.half[k]) return false;
      continue;
    }
    double s0 = (-box.half[k] - ak) / dk, s1 = (box.half[k] - ak) / dk;
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0);
    hi = std::min(hi, s1);
    if (lo > hi) return false;
  }
  return true;
}

}  // namespace

OccluderBox occluder_box(const sdk::ObjectModel& model, double margin) {
  OccluderBox b;
  const sdk::PointCloud& s = model.surface;
  double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const double v = s.xyz[3 * i + k];
      if (!std::isfinite(v)) continue;
      lo[k] = std::min(lo[k], v);
      hi[k] = std::max(hi[k], v);
    }
  for (int k = 0; k < 3; ++k) {
    if (!(hi[k] >= lo[k])) {  // no finite surface point: the model's own half extent
      lo[k] = -model.half_extent[k];
      hi[k] = model.half_extent[k];
    }
    b.centre[k] = 0.5 * (lo[k] + hi[k]);
    b.half[k] = 0.5 * (hi[k] - lo[k]) + margin;
  }
  return b;
}

std::size_t hidden_points(const sdk::ObjectModel& model, const sdk::Pose& pose,
                          const std::vector<std::array<float, 3>>& viewpoints,
                          const std::vector<std::pair<OccluderBox, sdk::Pose>>& occluders,
                          std::vector<std::uint8_t>& hidden) {
  const sdk::PointCloud& s = model.surface;
  hidden.assign(s.size(), 0);
  if (occluders.empty()) return 0;
  std::vector<Placed> boxes;
  for (const auto& [box, p] : occluders) boxes.push_back(place(box, p));
  double q[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]}, R[9];
  sdk::geom::quat_normalize(q);
  sdk::geom::quat_to_matrix(q, R);
  const std::vector<std::array<float, 3>> origin = {{0.f, 0.f, 0.f}};
  const auto& views = viewpoints.empty() ? origin : viewpoints;
  const bool normals = s.has_normals();
  std::size_t count = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    double m[3], n[3] = {0, 0, 0}, p[3], nw[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) m[k] = s.xyz[3 * i + k];
    sdk::geom::rotate(R, m, p);
    for (int k = 0; k < 3; ++k) p[k] += pose.t[k];
    if (normals) {
      for (int k = 0; k < 3; ++k) n[k] = s.normal[3 * i + k];
      sdk::geom::rotate(R, n, nw);
    }
    // Hidden: some camera faces the point, and every camera that does looks through another
    // object's box. A point no camera faces is left to the likelihood's own visibility test.
    bool faced = false, seen = false;
    for (const auto& v : views) {
      const double c[3] = {v[0], v[1], v[2]};
      const double facing = nw[0] * (c[0] - p[0]) + nw[1] * (c[1] - p[1]) + nw[2] * (c[2] - p[2]);
      if (normals && !(facing > 0)) continue;
      faced = true;
      bool blocked = false;
      for (const Placed& b : boxes)
        if (segment_hits(b, p, c)) {
          blocked = true;
          break;
        }
      if (!blocked) {
        seen = true;
        break;
      }
    }
    if (faced && !seen) {
      hidden[i] = 1;
      ++count;
    }
  }
  return count;
}

}  // namespace tpsc::pre
