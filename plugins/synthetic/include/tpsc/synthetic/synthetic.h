// The built-in synthetic scene (docs/synthetic.md): a table and a floor, 1-3 Kinect-v2-like depth
// cameras around the table, analytic ray casting of primitive bodies with per-face appearance, a
// depth noise model and the paper's two-segment trajectory. Core of the `tpsc.source.synthetic`
// node.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tpsc/model/model.h"
#include "tpsc/sdk/types.h"

namespace tpsc::synthetic {

// Depth sensor noise (Kinect v2-like). `scale` multiplies every stochastic term; scale = 0 gives
// noise-free, unquantised depth (grazing-angle dropouts stay: they are geometry; set grazing_deg
// to 90 to turn them off).
struct NoiseModel {
  double scale = 1.0;           // global noise scale (0 = off)
  double axial = 1.0;           // scale of the axial sigma(z) below
  double lateral_px = 0.3;      // std of the sub-pixel jitter of each ray [px]
  double quantization = 0.001;  // depth step [m] (0 = off)
  double dropout = 0.01;        // probability that a pixel returns nothing
  double grazing_deg = 75.0;    // no return where the incidence angle exceeds this [deg]
  double min_range = 0.5, max_range = 4.5;  // [m], camera z
  // Axial standard deviation at depth z [m]: 1.5 mm + 1.5 mm (z - 0.5)^2.
  static double axial_sigma(double z) { return 0.0015 + 0.0015 * (z - 0.5) * (z - 0.5); }
};

struct RenderOptions {
  NoiseModel noise;
  int stride = 1;         // render every stride-th pixel in x and y
  int threads = 0;        // OpenMP threads casting rays (0: OpenMP's default)
  double shading = 0.25;  // Lambert shading amount from an overhead light (0 = flat colours)
};

// A rigid body of the scene: primitives in its own frame, placed by world_from_body.
struct Body {
  std::string name;
  std::vector<sdk::Primitive> primitives;
  std::vector<model::Appearance> appearance;  // one per primitive
  sdk::Pose world_from_body;
  bool visible = true;
};

// Ray-casts `bodies` into every camera (OpenMP over cameras x rows). views[i] is in camera i's
// frame (x right, y down, z forward), with rgb and viewpoints = {origin}, frame_id = camera name.
// labels (optional): per view, the index of the body each point came from. Deterministic in
// (seed, frame) whatever the thread count.
void render(const std::vector<Body>& bodies, const std::vector<sdk::Camera>& cameras,
            const RenderOptions& options, std::uint64_t seed, std::uint32_t frame,
            std::vector<sdk::PointCloud>& views,
            std::vector<std::vector<std::int32_t>>* labels = nullptr);

// Optical-frame camera pose at `position` looking at `target`, world z up.
sdk::Pose look_at(const sdk::Vec3& position, const sdk::Vec3& target);

struct SceneOptions {
  int cameras = 3;   // 1..3
  int frames = 150;  // the trajectory's length at speed 1
  double rate_hz = 30.0;
  double speed = 1.0;          // frame i shows the trajectory at speed * i (Scene::frame_count())
  double table_height = 0.75;  // z of the table top [m]
  std::array<double, 2> table_size{1.4, 0.9};
  bool legs = true;
  bool floor = true;
  bool distractors = false;      // a box and a can standing on the table
  bool occluder = false;         // a pole passing in front of camera 0 (frames 40%-60%)
  double camera_distance = 1.4;  // horizontal distance of the cameras from the table centre [m]
  double camera_height = 0.75;   // camera height above the table top [m]
};

// The paper's trajectory (method.md §9): segment 1 (frames [0, split)) a smooth 6-DoF motion from
// above the table that ends resting on it; segment 2 a 3-DoF slide (x, y, yaw) with the resting
// face on the table top. The resting orientation puts the primitive named by the model's first
// environment constraint (e.g. bottom) face down; without one, the model's own orientation.
class Trajectory {
 public:
  Trajectory(const model::Model& model, double table_height, int frames);
  // The pose at `frame` of the speed-1 path (fractional frames lie on the same path), clamped to
  // [0, frames - 1].
  sdk::Pose pose(double frame) const;
  int split() const { return split_; }  // first frame of segment 2
  int segment(int frame) const { return frame < split_ ? 1 : 2; }
  double rest_height() const { return rest_z_; }  // object origin z while on the table

 private:
  double lowest(const double R[9]) const;  // max over the surface of -(R p)_z
  std::vector<sdk::Primitive> prims_;
  std::vector<float> surface_;  // used when the model has no primitives
  int frames_, split_;
  double table_z_, rest_z_;
  std::array<double, 4> rest_q_{0, 0, 0, 1};
};

// One tracked object of a scene: its model and where its path runs, the paper's trajectory
// shifted by `offset` (x, y) on the table. Objects share the path's timing, so two objects are
// always `offset` apart: their paths cannot collide once the offsets exceed the sum of their
// reaches (object_reach).
struct SceneObject {
  model::Model model;
  std::array<double, 2> offset{0.0, 0.0};
};

// The farthest the object reaches from its origin [m] (surface and primitives): two objects whose
// origins are farther apart than the sum of their reaches cannot touch, whatever their rotation.
double object_reach(const model::Model& model);

// The extent of the paper's path around its start offset, x and y [m] (Trajectory::pose):
// x in [-0.15, 0.08], y in [-0.05, 0.15], up to a few mm.
inline constexpr double kPathMinX = -0.15, kPathMaxX = 0.08, kPathMinY = -0.05, kPathMaxY = 0.15;

// Offsets for objects side by side along x, neighbours `gap` apart beyond their reaches, the row
// centred on the table; when a row's paths would leave a table of `table_size` (x, y), the
// objects go in two or more rows (in order, the first rows fuller), rows as far apart as their
// largest reaches plus `gap`, centred too. One object: (0, 0), the paper's path.
std::vector<std::array<double, 2>> side_by_side(const std::vector<model::Model>& models,
                                                const std::array<double, 2>& table_size,
                                                double gap = 0.04);

class Scene {
 public:
  Scene(model::Model object, SceneOptions options);
  // Several tracked objects (at least one); each moves on its own shifted copy of the path.
  Scene(std::vector<SceneObject> objects, SceneOptions options);
  const SceneOptions& options() const { return opt_; }
  std::size_t object_count() const { return objects_.size(); }
  const model::Model& object(std::size_t k = 0) const { return objects_.at(k).model; }
  const std::array<double, 2>& offset(std::size_t k) const { return objects_.at(k).offset; }
  const std::vector<sdk::Camera>& cameras() const { return cameras_; }
  const Trajectory& trajectory(std::size_t k = 0) const { return trajectories_.at(k); }
  // Frame i shows the path at speed * i; the sequence ends where the path does.
  double path_frame(int frame) const { return frame * opt_.speed; }
  int frame_count() const;
  // World pose of tracked object k at a frame.
  sdk::Pose object_pose(int frame, std::size_t k = 0) const;
  double stamp(int frame) const { return frame / opt_.rate_hz; }
  // Bodies at a frame; bodies 0 .. object_count() - 1 are the tracked objects.
  std::vector<Body> bodies(int frame) const;
  // Renders one frame (index, stamp, cameras, views).
  sdk::RgbdFrame render_frame(int frame, const RenderOptions& options, std::uint64_t seed,
                              std::vector<std::vector<std::int32_t>>* labels = nullptr) const;
  // Same, into `out`, reusing its buffers (no allocation once their capacity suffices).
  void render_frame(int frame, const RenderOptions& options, std::uint64_t seed,
                    sdk::RgbdFrame& out,
                    std::vector<std::vector<std::int32_t>>* labels = nullptr) const;

 private:
  std::vector<SceneObject> objects_;
  SceneOptions opt_;
  std::vector<sdk::Camera> cameras_;
  std::vector<Trajectory> trajectories_;
  std::vector<Body> statics_;
};

// Writing a sequence (writer.cpp): cloud_%04d_cam%d.pcd (binary, x y z rgb, camera frame), and
// TUM ground truth / camera files.
void write_frame_pcd(const std::string& dir, const sdk::RgbdFrame& frame);
void write_cameras_yaml(const std::string& path, const std::vector<sdk::Camera>& cameras);
// One TUM line: "t tx ty tz qx qy qz qw".
std::string tum_line(double stamp, const sdk::Pose& pose);

}  // namespace tpsc::synthetic
