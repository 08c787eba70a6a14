// The built-in tabletop scene and the paper's trajectory.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tpsc/sdk/region.h"
#include "tpsc/synthetic/synthetic.h"

namespace tpsc::synthetic {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

double quintic(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}

Vector3d ev(const sdk::Vec3& v) { return Vector3d(v[0], v[1], v[2]); }

sdk::Pose make_pose(const Vector3d& t, const Quaterniond& q0) {
  const Quaterniond q = q0.normalized();
  sdk::Pose p;
  p.t = {t.x(), t.y(), t.z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

model::Appearance solid(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  model::Appearance a;
  a.color = {r, g, b};
  return a;
}

Body box_body(const std::string& name, const sdk::Vec3& size, const model::Appearance& look,
              const sdk::Vec3& centre, double yaw = 0.0) {
  Body b;
  b.name = name;
  b.primitives = model::box_faces(size);
  b.appearance.assign(b.primitives.size(), look);
  b.world_from_body = make_pose(Vector3d(centre[0], centre[1], centre[2]),
                                Quaterniond(Eigen::AngleAxisd(yaw, Vector3d::UnitZ())));
  return b;
}

}  // namespace

Trajectory::Trajectory(const model::Model& model, double table_height, int frames)
    : prims_(model.object.primitives),
      frames_(std::max(1, frames)),
      split_(std::max(1, frames_ / 2)),
      table_z_(table_height) {
  if (prims_.empty()) surface_ = model.object.surface.xyz;
  // Resting orientation: the first environment constraint's plane faces down.
  Quaterniond rest = Quaterniond::Identity();
  for (const auto& ec : model.object.environment) {
    const int i = model::find_primitive(model.object, ec.model_primitive);
    if (i < 0 || prims_[i].kind != sdk::PrimitiveKind::Plane) continue;
    const auto& d = prims_[i].direction;
    rest = Quaterniond::FromTwoVectors(Vector3d(d[0], d[1], d[2]).normalized(), -Vector3d::UnitZ());
    break;
  }
  rest_q_ = {rest.x(), rest.y(), rest.z(), rest.w()};
  const Matrix3d R = rest.toRotationMatrix();
  const double Rr[9] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                        R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
  rest_z_ = table_z_ + lowest(Rr);
}

double Trajectory::lowest(const double R[9]) const {
  if (!prims_.empty()) return model::support(prims_, R, {0.0, 0.0, -1.0});
  double best = 0;
  for (std::size_t i = 0; i + 2 < surface_.size(); i += 3) {
    const double z = R[6] * surface_[i] + R[7] * surface_[i + 1] + R[8] * surface_[i + 2];
    best = std::max(best, -z);
  }
  return best;
}

sdk::Pose Trajectory::pose(double frame) const {
  frame = std::clamp(frame, 0.0, static_cast<double>(frames_ - 1));
  const Quaterniond rest(rest_q_[3], rest_q_[0], rest_q_[1], rest_q_[2]);
  const Vector3d start(-0.15, 0.10, 0.0), end(0.0, -0.05, 0.0);
  const double yaw_end = 0.3;
  auto rz = [](double a) { return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitZ())); };
  if (frame < split_) {
    // Segment 1: 6-DoF, from 0.30 m above the resting height down onto the table.
    const double tau = split_ > 1 ? frame / (split_ - 1) : 1.0;
    const double s = quintic(tau), bump = std::sin(kPi * tau);
    const double roll = 0.45 * (1 - s) + 0.15 * bump;
    const double pitch = -0.35 * (1 - s) + 0.12 * std::sin(2 * kPi * tau);
    const double yaw = -0.5 + (yaw_end + 0.5) * s;
    const Quaterniond q = rz(yaw) * Quaterniond(Eigen::AngleAxisd(pitch, Vector3d::UnitY())) *
                          Quaterniond(Eigen::AngleAxisd(roll, Vector3d::UnitX())) * rest;
    const Matrix3d R = q.normalized().toRotationMatrix();
    const double Rr[9] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                          R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
    Vector3d p = start + (end - start) * s + 0.06 * bump * Vector3d(0.6, 0.8, 0.0);
    p.z() = table_z_ + lowest(Rr) + 0.30 * (1 - s) + 0.04 * bump;
    return make_pose(p, q);
  }
  // Segment 2: 3-DoF slide (x, y, yaw) resting on the table.
  const int n2 = frames_ - split_;
  const double tau = n2 > 1 ? (frame - split_) / (n2 - 1) : 0.0;
  const double phi = quintic(tau);
  const Vector3d p(end.x() + 0.08 * std::sin(2 * kPi * phi),
                   end.y() + 0.05 * (1 - std::cos(2 * kPi * phi)), rest_z_);
  const double yaw = yaw_end + 0.9 * phi;
  return make_pose(p, rz(yaw) * rest);
}

double object_reach(const model::Model& model) {
  const sdk::ObjectModel& m = model.object;
  double r = 0;
  for (std::size_t i = 0; i + 2 < m.surface.xyz.size(); i += 3)
    r = std::max(r, Vector3d(m.surface.xyz[i], m.surface.xyz[i + 1], m.surface.xyz[i + 2]).norm());
  // The surface is a sample: the bounding sphere of the primitives bounds the rest.
  const sdk::Sphere s = sdk::bounding_sphere(m);
  return std::max(r, ev(s.centre).norm() + s.radius);
}

namespace {

// x offsets of objects [first, last) in one row, centred; whether their paths stay on the table.
bool layout_row(const std::vector<model::Model>& models, std::size_t first, std::size_t last,
                double half_length, double gap, std::vector<std::array<double, 2>>& out) {
  std::vector<double> x(last - first, 0.0);
  for (std::size_t k = 1; k < x.size(); ++k)
    x[k] = x[k - 1] + object_reach(models[first + k - 1]) + object_reach(models[first + k]) + gap;
  const double centre = 0.5 * (x.front() + x.back());
  bool fits = true;
  for (std::size_t k = 0; k < x.size(); ++k) {
    out[first + k][0] = x[k] - centre;
    const double r = object_reach(models[first + k]);
    fits = fits && x[k] - centre + kPathMinX - r >= -half_length &&
           x[k] - centre + kPathMaxX + r <= half_length;
  }
  return fits;
}

}  // namespace

std::vector<std::array<double, 2>> side_by_side(const std::vector<model::Model>& models,
                                                const std::array<double, 2>& table_size,
                                                double gap) {
  const std::size_t n = models.size();
  std::vector<std::array<double, 2>> out(n, {0.0, 0.0});
  if (n < 2) return out;
  // The fewest rows whose every row fits (a single object per row always "fits": the table
  // warning of the source tells the rest).
  for (std::size_t rows = 1; rows <= n; ++rows) {
    const std::size_t per_row = (n + rows - 1) / rows;
    bool fits = true;
    std::vector<double> row_reach;
    for (std::size_t first = 0; first < n; first += per_row) {
      const std::size_t last = std::min(n, first + per_row);
      fits = layout_row(models, first, last, 0.5 * table_size[0], gap, out) && fits;
      double r = 0;
      for (std::size_t k = first; k < last; ++k) r = std::max(r, object_reach(models[k]));
      row_reach.push_back(r);
    }
    if (!fits && rows < n) continue;
    std::vector<double> y(row_reach.size(), 0.0);
    for (std::size_t i = 1; i < y.size(); ++i)
      y[i] = y[i - 1] + row_reach[i - 1] + row_reach[i] + gap;
    const double centre = 0.5 * (y.front() + y.back());
    for (std::size_t k = 0; k < n; ++k) out[k][1] = y[k / per_row] - centre;
    break;
  }
  return out;
}

Scene::Scene(model::Model object, SceneOptions options)
    : Scene(std::vector<SceneObject>{SceneObject{std::move(object), {0.0, 0.0}}}, options) {}

Scene::Scene(std::vector<SceneObject> objects, SceneOptions options)
    : objects_(std::move(objects)), opt_(options) {
  if (objects_.empty()) throw std::invalid_argument("a scene needs at least one object");
  for (const auto& o : objects_)
    trajectories_.emplace_back(o.model, options.table_height, options.frames);
  if (opt_.cameras < 1 || opt_.cameras > 3)
    throw std::invalid_argument("cameras must be 1, 2 or 3, got " + std::to_string(opt_.cameras));
  if (!(opt_.rate_hz > 0)) throw std::invalid_argument("rate_hz must be > 0");
  if (!(opt_.speed > 0)) throw std::invalid_argument("speed must be > 0");
  const double h = opt_.table_height;
  const sdk::Vec3 target{0.0, 0.0, h + 0.1};
  const double az[3] = {-90.0, 30.0, 150.0};
  for (int i = 0; i < opt_.cameras; ++i) {
    sdk::Camera c;
    c.name = "cam" + std::to_string(i);
    const double a = az[i] * kPi / 180.0;
    c.world_from_camera = look_at({opt_.camera_distance * std::cos(a),
                                   opt_.camera_distance * std::sin(a), h + opt_.camera_height},
                                  target);
    cameras_.push_back(c);
  }
  // Table: a 4 cm slab (top face at table_height) on four cylindrical legs.
  const double L = opt_.table_size[0], W = opt_.table_size[1], slab = 0.04;
  model::Appearance top = solid(188, 182, 170);
  statics_.push_back(box_body("table", {L, W, slab}, top, {0, 0, h - slab / 2}));
  statics_.back().appearance[1] = solid(150, 146, 138);  // underside
  for (std::size_t i = 2; i < 6; ++i) statics_.back().appearance[i] = solid(120, 100, 80);
  if (opt_.legs) {
    for (int i = 0; i < 4; ++i) {
      Body leg;
      leg.name = "leg" + std::to_string(i);
      sdk::Primitive m = model::cylinder_faces(0.025, h - slab)[0];  // mantle only
      leg.primitives = {m};
      leg.appearance = {solid(70, 70, 75)};
      const double x = (i & 1 ? 1 : -1) * (L / 2 - 0.07), y = (i & 2 ? 1 : -1) * (W / 2 - 0.07);
      leg.world_from_body = make_pose(Vector3d(x, y, (h - slab) / 2), Quaterniond::Identity());
      statics_.push_back(leg);
    }
  }
  if (opt_.floor) {
    Body floor;
    floor.name = "floor";
    sdk::Primitive p;
    p.kind = sdk::PrimitiveKind::Plane;
    p.name = "floor";
    p.point = {0, 0, 0};
    p.direction = {0, 0, 1};
    model::Appearance look;
    look.texture = model::TextureKind::Checker;
    look.color = {110, 110, 115};
    look.color2 = {90, 90, 95};
    look.period = 1.0;
    floor.primitives = {p};
    floor.appearance = {look};
    statics_.push_back(floor);
  }
  if (opt_.distractors) {
    const double hx = L / 2 - 0.18, hy = W / 2 - 0.15;
    statics_.push_back(box_body("distractor_box", {0.08, 0.12, 0.10}, solid(40, 120, 200),
                                {hx, hy, h + 0.05}, 0.4));
    Body can;
    can.name = "distractor_can";
    can.primitives = model::cylinder_faces(0.033, 0.122);
    can.appearance = {solid(30, 160, 60), solid(190, 190, 195), solid(170, 170, 175)};
    can.world_from_body = make_pose(Vector3d(-hx, hy, h + 0.061), Quaterniond::Identity());
    statics_.push_back(can);
  }
}

sdk::Pose Scene::object_pose(int frame, std::size_t k) const {
  sdk::Pose p = trajectories_.at(k).pose(path_frame(frame));
  const auto& d = objects_[k].offset;
  // Only a real shift touches the pose: the paper's path stays bit for bit what it was.
  if (d[0] != 0.0 || d[1] != 0.0) {
    p.t[0] += d[0];
    p.t[1] += d[1];
  }
  return p;
}

int Scene::frame_count() const {
  const int n = std::max(1, opt_.frames);
  if (opt_.speed == 1.0) return n;
  // The last frame whose path frame speed * i still lies on the path (1e-9: 150 frames at
  // speed 3 end on path frame 147, not one short through rounding).
  return static_cast<int>(std::floor((n - 1) / opt_.speed + 1e-9)) + 1;
}

std::vector<Body> Scene::bodies(int frame) const {
  std::vector<Body> out;
  out.reserve(statics_.size() + objects_.size() + 1);
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    Body obj;
    obj.name = objects_[k].model.object.name;
    obj.primitives = objects_[k].model.object.primitives;
    obj.appearance = objects_[k].model.appearance;
    obj.world_from_body = object_pose(frame, k);
    out.push_back(std::move(obj));
  }
  for (const auto& b : statics_) out.push_back(b);
  if (opt_.occluder) {
    const int n = std::max(1, opt_.frames);
    const double a = 0.4 * n, b = 0.6 * n, at = path_frame(frame);
    if (at >= a && at <= b) {
      // A vertical pole, half way between camera 0 and the object, sweeping across the view
      // (over the same part of the path at any speed).
      const double tau = b > a ? (at - a) / (b - a) : 0.5;
      const auto& cp = cameras_[0].world_from_camera.t;
      const auto& op = out[0].world_from_body.t;
      const Vector3d c(cp[0], cp[1], cp[2]), o(op[0], op[1], op[2]);
      Vector3d dir = o - c;
      dir.z() = 0;
      const Vector3d side = Vector3d::UnitZ().cross(dir).normalized();
      Vector3d centre = c + 0.5 * (o - c) + (-0.25 + 0.5 * tau) * side;
      centre.z() = o.z() + 0.05;
      out.push_back(box_body("occluder", {0.06, 0.06, 0.5}, solid(205, 160, 130),
                             {centre.x(), centre.y(), centre.z()}));
    }
  }
  return out;
}

sdk::RgbdFrame Scene::render_frame(int frame, const RenderOptions& options, std::uint64_t seed,
                                   std::vector<std::vector<std::int32_t>>* labels) const {
  sdk::RgbdFrame f;
  render_frame(frame, options, seed, f, labels);
  return f;
}

void Scene::render_frame(int frame, const RenderOptions& options, std::uint64_t seed,
                         sdk::RgbdFrame& f, std::vector<std::vector<std::int32_t>>* labels) const {
  f.index = frame;
  f.stamp = stamp(frame);
  f.cameras = cameras_;
  render(bodies(frame), cameras_, options, seed, static_cast<std::uint32_t>(frame), f.views,
         labels);
  for (auto& v : f.views) v.stamp = f.stamp;
}

}  // namespace tpsc::synthetic
