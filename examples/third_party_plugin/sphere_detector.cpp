// example.sphere_detector: a third-party PrimitiveDetector for the primitive the core detector
// lacks. It fits one sphere by normal-aided RANSAC (two points with normals per hypothesis: the
// centre is where their normal lines pass closest) in a region around the predicted position,
// refines it by algebraic least squares on the inliers, and appends it (kind Sphere, with
// inliers, fit_rms, radius) to the optional input `primitives`, so that it chains after
// tpsc.primitive_detector.ransac: the core stage finds the support plane, this one adds the ball.
// Only the installed SDK is needed (no PCL, no Eigen).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tpsc/sdk/random.h"
#include "tpsc/sdk/sdk.h"

namespace {

using namespace tpsc::sdk;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct V {
  double x = 0, y = 0, z = 0;
};
V operator+(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V operator-(V a, V b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V operator*(double s, V a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(V a) { return std::sqrt(dot(a, a)); }

struct Sphere {
  V c;
  double r = 0;
};

// Solves the 4x4 system M x = b by Gaussian elimination with partial pivoting.
bool solve4(std::array<std::array<double, 5>, 4> m, std::array<double, 4>& x) {
  for (int col = 0; col < 4; ++col) {
    int piv = col;
    for (int r = col + 1; r < 4; ++r)
      if (std::fabs(m[r][col]) > std::fabs(m[piv][col])) piv = r;
    if (std::fabs(m[piv][col]) < 1e-12) return false;
    std::swap(m[col], m[piv]);
    for (int r = 0; r < 4; ++r) {
      if (r == col) continue;
      const double f = m[r][col] / m[col][col];
      for (int k = col; k < 5; ++k) m[r][k] -= f * m[col][k];
    }
  }
  for (int i = 0; i < 4; ++i) x[i] = m[i][4] / m[i][i];
  return true;
}

class SphereDetector : public Node {
 public:
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "example.sphere_detector";
    i.kind = ComponentKind::PrimitiveDetector;
    i.description =
        "fits one sphere (normal-aided RANSAC + least-squares refinement) around the predicted "
        "position and appends it to the input primitives (chain after tpsc.primitive_detector.ransac)";
    i.params = {
        ParamSpec::real("radius", 0.15, "region around the predicted position [m] (0 = all)")
            .range(0.0, 100.0),
        ParamSpec::real("radius_min", 0.02, "minimum sphere radius [m]").range(1e-4, 10.0),
        ParamSpec::real("radius_max", 0.10, "maximum sphere radius [m]").range(1e-4, 10.0),
        ParamSpec::real("distance_threshold", 0.004, "inlier distance to the surface [m]")
            .range(1e-4, 0.1),
        ParamSpec::real("max_normal_angle_deg", 25.0, "inlier normal tolerance [deg]")
            .range(0.1, 90.0),
        ParamSpec::integer("iterations", 80, "RANSAC hypotheses per frame").range(1, 100000),
        ParamSpec::integer("max_points", 400, "RANSAC scores on at most this many points")
            .range(10, 10000000),
        ParamSpec::real("sample_radius", 0.06, "second sample within this of the first [m]")
            .range(0.001, 10.0),
        ParamSpec::integer("min_inliers", 60, "minimum inliers (of the full region)")
            .range(4, 10000000),
        ParamSpec::string("name", "sphere", "name of the output primitive"),
    };
    i.inputs = {port<PointCloud>("cloud", "world-frame cloud with normals"),
                port<Estimate>("estimate",
                               "previous frame's estimate (delay: 1): the region's centre", true),
                port<PrimitiveSet>("primitives",
                                   "primitives of an earlier detector, passed through", true)};
    i.outputs = {port<PrimitiveSet>("primitives", "the input primitives, then the sphere")};
    i.factory = make_component<SphereDetector>;
    return i;
  }

  void configure(const Config& c) override {
    const auto& p = c.params;
    region_ = p.get_double("radius");
    r_min_ = p.get_double("radius_min");
    r_max_ = p.get_double("radius_max");
    if (r_min_ >= r_max_) throw std::invalid_argument("radius_min must be below radius_max");
    thr_ = p.get_double("distance_threshold");
    cos_max_ = std::cos(p.get_double("max_normal_angle_deg") * kDeg);
    iterations_ = static_cast<int>(p.get_int("iterations"));
    max_points_ = static_cast<std::size_t>(p.get_int("max_points"));
    sample_radius_ = p.get_double("sample_radius");
    min_inliers_ = static_cast<int>(p.get_int("min_inliers"));
    name_ = p.get_string("name");
    seed_ = c.seed;
    log_ = c.log;
  }

  bool process(FrameIO& io) override {
    auto cloud = io.input<PointCloud>("cloud");
    auto est = io.input<Estimate>("estimate");
    auto in = io.input<PrimitiveSet>("primitives");
    PrimitiveSet out;
    if (in) out = *in;
    out.stamp = io.stamp;
    ++frames_;
    if (cloud && !cloud->has_normals()) {
      if (!warned_)
        log_(LogLevel::Warn, "frame " + std::to_string(io.index) +
                                 ": input cloud has no normals (add tpsc.preprocessor.normals)");
      warned_ = true;
    } else if (cloud) {
      const bool centred = est && est->state != TrackState::Lost && region_ > 0;
      const V centre = centred ? V{est->world_from_object.t[0], est->world_from_object.t[1],
                                   est->world_from_object.t[2]}
                               : V{};
      region_idx_.clear();
      for (std::size_t i = 0; i < cloud->size(); ++i)
        if (!centred || norm(pt(*cloud, i) - centre) <= region_) region_idx_.push_back(i);
      Primitive s;
      if (detect(*cloud, static_cast<std::uint32_t>(io.index), s)) {
        out.items.push_back(std::move(s));
        ++found_;
        rms_sum_ += out.items.back().fit_rms;
        radius_sum_ += out.items.back().radius;
      }
    }
    io.output<PrimitiveSet>("primitives", std::move(out));
    return true;
  }

  void finish(Report& r) override {
    r.set("frames", frames_);
    r.set("sphere_frames", found_);
    r.set("fit_rms_mean", found_ ? rms_sum_ / found_ : 0.0);
    r.set("radius_mean", found_ ? radius_sum_ / found_ : 0.0);
  }

 private:
  static V pt(const PointCloud& c, std::size_t i) {
    return {c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]};
  }
  static V nrm(const PointCloud& c, std::size_t i) {
    return {c.normal[3 * i], c.normal[3 * i + 1], c.normal[3 * i + 2]};
  }

  // Point i supports sphere s: on its surface and with its normal along the radius (normals
  // point to the sensor, so outward on the visible cap).
  bool inlier(const PointCloud& c, std::size_t i, const Sphere& s, double& d) const {
    const V q = pt(c, i) - s.c;
    const double l = norm(q);
    d = l - s.r;
    return std::fabs(d) <= thr_ && l > 0 && dot(nrm(c, i), q) >= cos_max_ * l;
  }

  // Two points with normals: the centre is the midpoint of the closest approach of the lines
  // p - s n; both distances must agree with one radius in range.
  bool hypothesis(V p1, V n1, V p2, V n2, Sphere& s) const {
    const V w = p1 - p2;
    const double b = dot(n1, n2), d = dot(n1, w), e = dot(n2, w);
    const double den = 1.0 - b * b;
    if (den < 0.05) return false;  // (nearly) parallel normals: a plane, not a sphere
    const double t1 = (b * e - d) / den, t2 = (e - b * d) / den;
    const V c1 = p1 + t1 * n1, c2 = p2 + t2 * n2;
    if (norm(c1 - c2) > 2 * thr_) return false;
    s.c = 0.5 * (c1 + c2);
    const double r1 = norm(p1 - s.c), r2 = norm(p2 - s.c);
    s.r = 0.5 * (r1 + r2);
    return t1 < 0 && t2 < 0 && std::fabs(r1 - r2) <= thr_ && s.r >= r_min_ && s.r <= r_max_;
  }

  // Algebraic least squares: |p|^2 = 2 c·p + (r^2 - |c|^2).
  static bool refine(const PointCloud& c, const std::vector<std::size_t>& idx, Sphere& s) {
    std::array<std::array<double, 5>, 4> m{};
    for (std::size_t i : idx) {
      const V p = pt(c, i) - s.c;  // centred on the guess, for conditioning
      const double row[4] = {2 * p.x, 2 * p.y, 2 * p.z, 1.0}, rhs = dot(p, p);
      for (int a = 0; a < 4; ++a) {
        for (int b = 0; b < 4; ++b) m[a][b] += row[a] * row[b];
        m[a][4] += row[a] * rhs;
      }
    }
    std::array<double, 4> x{};
    if (!solve4(m, x)) return false;
    const V off{x[0], x[1], x[2]};
    const double r2 = x[3] + dot(off, off);
    if (!(r2 > 0)) return false;
    s.c = s.c + off;
    s.r = std::sqrt(r2);
    return true;
  }

  bool detect(const PointCloud& c, std::uint32_t frame, Primitive& out) {
    const std::size_t n = region_idx_.size();
    if (n < static_cast<std::size_t>(min_inliers_)) return false;
    // The RANSAC subsample: every k-th point of the region.
    sample_.clear();
    const std::size_t step = std::max<std::size_t>(1, n / max_points_);
    for (std::size_t k = 0; k < n; k += step) sample_.push_back(region_idx_[k]);
    const std::size_t m = sample_.size();
    Sphere best;
    int best_count = 0;
    double d = 0;
    for (int it = 0; it < iterations_; ++it) {
      const auto u = [&](std::uint32_t slot) {
        return rng::uniform(seed_, frame, static_cast<std::uint32_t>(8 * it) + slot);
      };
      const std::size_t i1 = sample_[std::min(m - 1, static_cast<std::size_t>(u(0) * m))];
      const V p1 = pt(c, i1);
      // Second point: the first of a few draws that lies within sample_radius of the first.
      std::size_t i2 = i1;
      for (std::uint32_t t = 1; t < 8 && i2 == i1; ++t) {
        const std::size_t j = sample_[std::min(m - 1, static_cast<std::size_t>(u(t) * m))];
        if (j != i1 && norm(pt(c, j) - p1) <= sample_radius_) i2 = j;
      }
      Sphere s;
      if (i2 == i1 || !hypothesis(p1, nrm(c, i1), pt(c, i2), nrm(c, i2), s)) continue;
      int count = 0;
      for (std::size_t i : sample_) count += inlier(c, i, s, d);
      if (count > best_count) {
        best_count = count;
        best = s;
      }
    }
    if (best_count < 4) return false;
    // Refine on the full region (two rounds: inliers, fit, inliers again).
    std::vector<std::size_t> inl;
    for (int round = 0; round < 2; ++round) {
      inl.clear();
      for (std::size_t i : region_idx_)
        if (inlier(c, i, best, d)) inl.push_back(i);
      if (inl.size() < 4 || !refine(c, inl, best)) return false;
    }
    if (best.r < r_min_ || best.r > r_max_) return false;
    inl.clear();
    double ss = 0;
    for (std::size_t i : region_idx_)
      if (inlier(c, i, best, d)) {
        inl.push_back(i);
        ss += d * d;
      }
    if (static_cast<int>(inl.size()) < min_inliers_) return false;
    out = Primitive{};
    out.kind = PrimitiveKind::Sphere;
    out.name = name_;
    out.point = {best.c.x, best.c.y, best.c.z};
    out.radius = best.r;
    out.inliers = static_cast<int>(inl.size());
    out.fit_rms = std::sqrt(ss / static_cast<double>(inl.size()));
    out.inlier_indices.assign(inl.begin(), inl.end());
    return true;
  }

  double region_ = 0.15, r_min_ = 0.02, r_max_ = 0.1, thr_ = 0.004, cos_max_ = 0.9;
  double sample_radius_ = 0.06;
  int iterations_ = 80, min_inliers_ = 60;
  std::size_t max_points_ = 400;
  std::string name_;
  std::uint64_t seed_ = 0;
  std::function<void(LogLevel, const std::string&)> log_ = [](LogLevel, const std::string&) {};
  bool warned_ = false;
  int frames_ = 0, found_ = 0;
  double rms_sum_ = 0, radius_sum_ = 0;
  std::vector<std::size_t> region_idx_, sample_;
};

}  // namespace

TPSC_PLUGIN("tpsc_example_sphere", "0.1.0", registry) { registry.add(SphereDetector::info()); }
