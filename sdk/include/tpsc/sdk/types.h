// The data that crosses the plugin boundary: plain, contiguous, PCL-free and Eigen-free, so that
// every plugin (CPU or CUDA, in-tree or third-party) can read it without heavy headers.
// Conventions: metres, radians, right-handed frames; quaternions are stored (x, y, z, w) as in the
// TUM trajectory format; a Pose maps points of its child frame into its parent frame.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tpsc::sdk {

using Vec3 = std::array<double, 3>;

struct Pose {
  Vec3 t{0.0, 0.0, 0.0};
  std::array<double, 4> q{0.0, 0.0, 0.0, 1.0};  // x y z w, unit
};

// Every component of the pose is finite (no NaN or inf; says nothing of the quaternion's norm).
inline bool is_finite(const Pose& p) {
  for (double v : p.t)
    if (!std::isfinite(v)) return false;
  for (double v : p.q)
    if (!std::isfinite(v)) return false;
  return true;
}

// A point cloud as structure of arrays. xyz is always present; normal, rgb and sensor are either
// empty or hold one entry (3 floats / 3 bytes / 1 byte) per point.
struct PointCloud {
  std::string frame_id = "world";
  double stamp = 0.0;
  std::vector<float> xyz;            // x0 y0 z0 x1 y1 z1 ...
  std::vector<float> normal;         // unit normals, oriented towards the sensor that saw the point
  std::vector<std::uint8_t> rgb;     // r g b per point
  std::vector<std::uint8_t> sensor;  // index into `viewpoints` of the sensor that saw the point
  std::vector<std::array<float, 3>> viewpoints;  // sensor centres, in this cloud's frame

  std::size_t size() const { return xyz.size() / 3; }
  bool empty() const { return xyz.empty(); }
  bool has_normals() const { return !normal.empty() && normal.size() == xyz.size(); }
  bool has_colors() const { return !rgb.empty() && rgb.size() == xyz.size(); }
  void reserve(std::size_t n, bool normals, bool colors) {
    xyz.reserve(3 * n);
    if (normals) normal.reserve(3 * n);
    if (colors) rgb.reserve(3 * n);
  }
};

struct CameraIntrinsics {
  int width = 512;
  int height = 424;
  double fx = 365.0, fy = 365.0, cx = 256.0, cy = 212.0;
};

struct Camera {
  std::string name;
  CameraIntrinsics intrinsics;
  Pose world_from_camera;  // camera frame: x right, y down, z forward (optical)
};

// One time step of a (multi-)camera RGB-D rig: one cloud per camera, each in its camera's frame
// (frame_id = camera name, viewpoints = {origin}).
struct RgbdFrame {
  int index = 0;
  double stamp = 0.0;
  std::vector<Camera> cameras;
  std::vector<PointCloud> views;  // views[i] was seen by cameras[i]
};

struct GroundTruth {
  int index = 0;
  double stamp = 0.0;
  bool valid = false;
  std::string object;
  Pose world_from_object;
};

enum class PrimitiveKind : std::uint8_t { Plane, Cylinder, Sphere, Line, Point };

inline const char* to_string(PrimitiveKind k) {
  switch (k) {
    case PrimitiveKind::Plane:
      return "plane";
    case PrimitiveKind::Cylinder:
      return "cylinder";
    case PrimitiveKind::Sphere:
      return "sphere";
    case PrimitiveKind::Line:
      return "line";
    case PrimitiveKind::Point:
      return "point";
  }
  return "?";
}

// A primitive shape, in the frame of the set that holds it.
struct Primitive {
  PrimitiveKind kind = PrimitiveKind::Plane;
  std::string name;
  Vec3 point{0, 0, 0};      // plane: face centre; cylinder/line: point on the axis; sphere: centre
  Vec3 direction{0, 0, 1};  // plane: outward unit normal; cylinder/line: unit axis
  double radius = 0.0;      // cylinder, sphere
  // Bounded extent. Plane: unit in-plane axes u, v with half sizes (0 = unbounded).
  // Cylinder: the mantle spans [h_min, h_max] along `direction` from `point` (equal = unbounded).
  Vec3 u{1, 0, 0}, v{0, 1, 0};
  double half_u = 0.0, half_v = 0.0;
  double h_min = 0.0, h_max = 0.0;
  // Scene primitives: fit quality.
  double fit_rms = 0.0;  // RMS point-to-primitive distance of the inliers, metres
  int inliers = 0;
  std::vector<std::uint32_t> inlier_indices;  // into the cloud it was detected in; may be empty
};

struct PrimitiveSet {
  std::string frame_id = "world";
  double stamp = 0.0;
  std::vector<Primitive> items;
};

// A declared environment constraint (method.md §4): while the association test holds, the model
// primitive `model_primitive` is tied to the scene primitive labelled `scene_primitive`.
struct EnvironmentConstraint {
  std::string model_primitive;      // e.g. "bottom"
  std::string scene_primitive;      // e.g. "support" (the largest horizontal plane) or a name
  std::string type = "coincident";  // coincident | distance | parallel
  double distance = 0.0;
};

// A rigid object: primitives and a surface sample in the object frame, plus what the symmetry
// analysis found (directions in the object frame about/along which the object looks the same).
struct ObjectModel {
  std::string name;
  std::vector<Primitive> primitives;
  PointCloud surface;  // frame_id "object", with normals and colours
  std::vector<EnvironmentConstraint> environment;
  std::vector<Vec3> symmetry_rotation_axes;  // continuous rotational symmetries (a can: its axis)
  std::vector<Vec3> symmetry_translation_axes;  // continuous translational symmetries (rare)
  Vec3 half_extent{0.1, 0.1, 0.1};              // of the bounding box, for ROI cropping
};

// What the constraint solver produced for one frame (method.md §4, "beyond"): a projection that
// every particle goes through, and the bases to adapt the process noise. Fixed-size and trivially
// copyable so that a CUDA filter can upload it as is. See geometry.h: project_pose().
struct Subspace {
  static constexpr int kMaxRows = 9;
  // Translation: every row i demands  n_i · (R m_i + u) = c_i  (n_i world direction, m_i a model
  // point in the object frame). The projection is u' = u + P (b(R) - A u) with A rows n_i,
  // b_i = c_i - n_i·(R m_i), and P = pinv(A) (3 x rows), computed once per frame.
  int num_rows = 0;
  double row_n[kMaxRows][3] = {};
  double row_c[kMaxRows] = {};
  double row_m[kMaxRows][3] = {};
  double pinv[3][kMaxRows] = {};
  // Rotation: free (no pair), one direction pair (R is turned by the smallest rotation that makes
  // R·model_dir parallel to fixed_dir, sign-insensitive), or fixed completely (>= 2 pairs).
  int num_direction_pairs = 0;  // 0, 1, or 2 = fixed
  double fixed_dir[3] = {0, 0, 1};
  double model_dir[3] = {0, 0, 1};
  double fixed_q[4] = {0, 0, 0, 1};  // x y z w, when num_direction_pairs >= 2
  // Noise bases (columns, world frame for translation, world frame for rotation vectors): the
  // first free_* columns span the free directions N, the rest the controlled directions S.
  int free_translation = 3;
  int free_rotation = 3;
  double basis_t[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // basis_t[row][col]
  double basis_r[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double sigma_t = 0.0;  // metres, the fitting error of the controlling primitives
  double sigma_r = 0.0;  // radians
  int free_dof() const { return free_translation + free_rotation; }
  bool unconstrained() const { return num_rows == 0 && num_direction_pairs == 0; }
};

// The solver's frame output: the subspace plus a readable list of what is active.
struct ConstraintSet {
  int index = 0;
  double stamp = 0.0;
  std::vector<std::string> active;  // e.g. "bottom coincident support"
  Subspace subspace;
};

// Particles in structure-of-arrays layout: t (3 per particle), q (4 per particle, x y z w).
struct ParticleSet {
  std::vector<float> t;
  std::vector<float> q;
  std::size_t size() const { return t.size() / 3; }
  void resize(std::size_t n) {
    t.resize(3 * n);
    q.resize(4 * n);
  }
};

enum class TrackState : std::uint8_t { Tracking, Degraded, Lost };

inline const char* to_string(TrackState s) {
  switch (s) {
    case TrackState::Tracking:
      return "tracking";
    case TrackState::Degraded:
      return "degraded";
    case TrackState::Lost:
      return "lost";
  }
  return "?";
}

// The filter's output for one frame.
struct Estimate {
  int index = 0;
  double stamp = 0.0;
  Pose world_from_object;
  TrackState state = TrackState::Tracking;
  int particles = 0;
  double effective_sample_size = 0.0;
  double best_likelihood = 0.0;  // exp(-D_f^2/sigma) of the best particle, in [0, 1]
  double mean_distance = 0.0;    // D_f of the estimate's neighbourhood (best particle)
  double color_weight = 0.0;     // alpha_c in use
  int free_dof = 6;
  std::vector<std::string> constraints;
  // The estimate's motion (smoothed over recent frames, world frame) and how far from the
  // estimate the filter will search on the next frame; regions (crop, ROI, detector) cover
  // `search_radius` beyond the model's own extent.
  Vec3 velocity{0.0, 0.0, 0.0};          // m/s
  Vec3 angular_velocity{0.0, 0.0, 0.0};  // rad/s, world-frame rotation vector
  double search_radius = 0.0;            // m, around the estimate moved by velocity
  // Uncertainty of world_from_object, ROS's PoseWithCovariance convention: 6x6 row-major over
  // (x, y, z, rotation about world x, y, z), i.e. translation and rotation-vector deviations of
  // the particles from the estimate (docs/filter.md "Covariance"); m^2, m rad, rad^2. All zeros:
  // not computed (a filter that does not fill it).
  std::array<double, 36> covariance{};
};

// Port type names. A third-party data type gets its own specialization with a unique name.
template <class T>
struct PortType;
#define TPSC_PORT_TYPE(T, NAME)               \
  template <>                                 \
  struct PortType<T> {                        \
    static constexpr const char* name = NAME; \
  }
TPSC_PORT_TYPE(RgbdFrame, "RgbdFrame");
TPSC_PORT_TYPE(PointCloud, "PointCloud");
TPSC_PORT_TYPE(GroundTruth, "GroundTruth");
TPSC_PORT_TYPE(PrimitiveSet, "PrimitiveSet");
TPSC_PORT_TYPE(ObjectModel, "ObjectModel");
TPSC_PORT_TYPE(ConstraintSet, "ConstraintSet");
TPSC_PORT_TYPE(Estimate, "Estimate");

}  // namespace tpsc::sdk
