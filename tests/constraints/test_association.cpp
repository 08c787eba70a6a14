// Constraint detection: association of the model's primitives (moved by the previous estimate)
// with scene primitives, and the environment constraint that holds only while the object rests.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "tpsc/constraints/association.h"
#include "tpsc/constraints/solver.h"

using namespace tpsc;
using namespace tpsc::constraints;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

const double kDeg = M_PI / 180.0;
const double A = 0.05, B = 0.03, C = 0.08;  // box half sizes
const double kTable = 0.7;

sdk::Vec3 v3(const Vector3d& v) { return {v.x(), v.y(), v.z()}; }

sdk::Primitive plane_prim(const std::string& name, const Vector3d& c, const Vector3d& n,
                          const Vector3d& u, double hu, double hv) {
  sdk::Primitive p;
  p.kind = sdk::PrimitiveKind::Plane;
  p.name = name;
  p.point = v3(c);
  p.direction = v3(n.normalized());
  p.u = v3(u.normalized());
  p.v = v3(n.normalized().cross(u.normalized()));
  p.half_u = hu;
  p.half_v = hv;
  p.fit_rms = 0.001;
  return p;
}

sdk::ObjectModel box_model() {
  sdk::ObjectModel m;
  m.name = "box";
  m.primitives = {
      plane_prim("front", {A, 0, 0}, {1, 0, 0}, {0, 1, 0}, B, C),
      plane_prim("back", {-A, 0, 0}, {-1, 0, 0}, {0, 1, 0}, B, C),
      plane_prim("left", {0, B, 0}, {0, 1, 0}, {1, 0, 0}, A, C),
      plane_prim("right", {0, -B, 0}, {0, -1, 0}, {1, 0, 0}, A, C),
      plane_prim("top", {0, 0, C}, {0, 0, 1}, {1, 0, 0}, A, B),
      plane_prim("bottom", {0, 0, -C}, {0, 0, -1}, {1, 0, 0}, A, B),
  };
  m.environment = {sdk::EnvironmentConstraint{"bottom", "support", "coincident", 0.0}};
  m.half_extent = {A, B, C};
  return m;
}

sdk::Primitive table() {
  return plane_prim("support", {0, 0, kTable}, {0, 0, 1}, {1, 0, 0}, 0.6, 0.4);
}

sdk::Pose pose_at(const Vector3d& t, const Quaterniond& q = Quaterniond::Identity()) {
  return to_pose(q, t);
}

// The scene plane that the box's face `name` shows at `pose`.
sdk::Primitive observed_face(const sdk::ObjectModel& m, const std::string& name,
                             const sdk::Pose& pose, const std::string& scene_name) {
  Vector3d t;
  const Eigen::Matrix3d R = to_eigen(pose, &t).toRotationMatrix();
  for (const auto& p : m.primitives)
    if (p.name == name) {
      const Vector3d c = R * Vector3d(p.point[0], p.point[1], p.point[2]) + t;
      const Vector3d n = R * Vector3d(p.direction[0], p.direction[1], p.direction[2]);
      const Vector3d u = R * Vector3d(p.u[0], p.u[1], p.u[2]);
      return plane_prim(scene_name, c, n, u, p.half_u * 0.8, p.half_v * 0.8);
    }
  ADD_FAILURE() << "no face " << name;
  return {};
}

bool has_label(const std::vector<Constraint>& cs, const std::string& label) {
  for (const auto& c : cs)
    if (c.label == label) return true;
  return false;
}

}  // namespace

TEST(Association, EnvironmentConstraintHoldsWhileTheObjectRestsOnTheSupport) {
  const auto model = box_model();
  sdk::PrimitiveSet scene;
  scene.items = {table()};
  const auto pose = pose_at({0.1, 0.05, kTable + C + 0.002},
                            Quaterniond(Eigen::AngleAxisd(0.4, Vector3d::UnitZ())));
  const auto cs = associate(model, scene, pose);
  ASSERT_EQ(cs.size(), 1u);
  EXPECT_EQ(cs[0].label, "bottom coincident support");
  EXPECT_EQ(cs[0].type, ConstraintType::PlaneCoincident);
  const auto s = solve(cs, &pose, {}, {});
  EXPECT_EQ(s.free_translation, 2);
  EXPECT_EQ(s.free_rotation, 1);
}

TEST(Association, EnvironmentConstraintIsReleasedAsTheObjectLiftsOff) {
  const auto model = box_model();
  sdk::PrimitiveSet scene;
  scene.items = {table()};
  const AssociationOptions o;
  int transitions = 0;
  bool was_active = true;
  for (double lift = 0.0005; lift <= 0.1; lift += 0.001) {
    const auto pose = pose_at({0.0, 0.0, kTable + C + lift});
    const auto cs = associate(model, scene, pose, o);
    const bool active = has_label(cs, "bottom coincident support");
    EXPECT_EQ(active, lift <= o.max_distance + 1e-12) << "lift " << lift;
    if (active != was_active) ++transitions;
    was_active = active;
    const auto s = solve(cs, &pose, {}, {});
    EXPECT_EQ(s.free_dof(), active ? 3 : 6);
  }
  EXPECT_EQ(transitions, 1);
}

TEST(Association, EnvironmentConstraintIsReleasedWhenTheObjectTilts) {
  const auto model = box_model();
  sdk::PrimitiveSet scene;
  scene.items = {table()};
  const auto tilted =
      pose_at({0, 0, kTable + C}, Quaterniond(Eigen::AngleAxisd(30 * kDeg, Vector3d::UnitX())));
  EXPECT_TRUE(associate(model, scene, tilted).empty());
  const auto slight =
      pose_at({0, 0, kTable + C}, Quaterniond(Eigen::AngleAxisd(5 * kDeg, Vector3d::UnitX())));
  EXPECT_TRUE(has_label(associate(model, scene, slight), "bottom coincident support"));
}

TEST(Association, EnvironmentConstraintIsReleasedBeyondTheSupportEdge) {
  const auto model = box_model();
  sdk::PrimitiveSet scene;
  scene.items = {table()};  // spans x in [-0.6, 0.6]
  EXPECT_FALSE(associate(model, scene, pose_at({0.55, 0, kTable + C})).empty());
  EXPECT_TRUE(associate(model, scene, pose_at({0.8, 0, kTable + C})).empty());
}

TEST(Association, EnvironmentConstraintNeedsItsNamedScenePrimitive) {
  auto model = box_model();
  sdk::PrimitiveSet scene;
  auto other = table();
  other.name = "plane0";
  scene.items = {other};
  EXPECT_TRUE(associate(model, scene, pose_at({0, 0, kTable + C})).empty());
  AssociationOptions off;
  off.environment = false;
  scene.items = {table()};
  EXPECT_TRUE(associate(model, scene, pose_at({0, 0, kTable + C}), off).empty());
}

TEST(Association, ObservedFaceIsMatchedOnlyWithTheSameNormalSign) {
  const auto model = box_model();
  const auto pose =
      pose_at({0.1, 0, 1.0}, Quaterniond(Eigen::AngleAxisd(0.3, Vector3d(1, 1, 0).normalized())));
  sdk::PrimitiveSet scene;
  scene.items = {observed_face(model, "front", pose, "plane0")};
  std::vector<Match> matches;
  const auto cs = associate(model, scene, pose, {}, &matches);
  ASSERT_EQ(cs.size(), 1u);
  EXPECT_EQ(cs[0].label, "front coincident plane0");
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_NEAR(matches[0].angle, 0.0, 1e-9);
  // The same plane with its normal flipped is not the front face (it would be seen from inside).
  for (auto& c : scene.items[0].direction) c = -c;
  EXPECT_TRUE(associate(model, scene, pose).empty());
}

TEST(Association, FaceIsNotMatchedWhenThePredictionIsTooFarOff) {
  const auto model = box_model();
  const auto pose = pose_at({0.1, 0, 1.0});
  sdk::PrimitiveSet scene;
  scene.items = {observed_face(model, "front", pose, "plane0")};
  // 3 cm along the normal: beyond max_distance.
  EXPECT_TRUE(associate(model, scene, pose_at({0.07, 0, 1.0})).empty());
  // 25° off: beyond max_angle.
  EXPECT_TRUE(associate(model, scene,
                        pose_at({0.1, 0, 1.0},
                                Quaterniond(Eigen::AngleAxisd(25 * kDeg, Vector3d::UnitZ()))))
                  .empty());
  // Sideways out of the face's extent (same plane, far away).
  EXPECT_TRUE(associate(model, scene, pose_at({0.1, 0.3, 1.0})).empty());
  // A small error is tolerated.
  EXPECT_EQ(associate(model, scene, pose_at({0.105, 0.01, 1.0})).size(), 1u);
}

TEST(Association, EachScenePlaneExplainsOneModelFaceAndViceVersa) {
  const auto model = box_model();
  const auto pose = pose_at({0.1, 0, 1.0});
  sdk::PrimitiveSet scene;
  scene.items = {observed_face(model, "front", pose, "plane0"),
                 observed_face(model, "front", pose, "plane1"),
                 observed_face(model, "top", pose, "plane2")};
  const auto cs = associate(model, scene, pose);
  ASSERT_EQ(cs.size(), 2u);
  EXPECT_TRUE(has_label(cs, "top coincident plane2"));
}

TEST(Association, RestingBoxWithTwoVisibleFacesFixesRotationAndLeavesOneTranslation) {
  const auto model = box_model();
  const Quaterniond q(Eigen::AngleAxisd(0.5, Vector3d::UnitZ()));
  const auto gt = pose_at({0.1, 0.05, kTable + C}, q);
  sdk::PrimitiveSet scene;
  scene.items = {table(), observed_face(model, "front", gt, "plane0"),
                 observed_face(model, "top", gt, "plane1")};
  // The previous estimate is off by a few mm and degrees.
  const auto prev = pose_at({0.104, 0.047, kTable + C + 0.003},
                            q * Quaterniond(Eigen::AngleAxisd(3 * kDeg, Vector3d::UnitY())));
  const auto cs = associate(model, scene, prev);
  EXPECT_EQ(cs.size(), 3u);
  const auto s = solve(cs, &prev, {}, {});
  EXPECT_EQ(s.num_direction_pairs, 2);
  EXPECT_EQ(s.free_translation, 1);  // along the front face and the table: the box's y axis
  const Quaterniond fq(s.fixed_q[3], s.fixed_q[0], s.fixed_q[1], s.fixed_q[2]);
  EXPECT_LT(fq.angularDistance(q), 1e-9);
}

TEST(Association, CylinderAxisIsMatchedAsALine) {
  sdk::ObjectModel can;
  can.name = "can";
  sdk::Primitive mantle;
  mantle.kind = sdk::PrimitiveKind::Cylinder;
  mantle.name = "mantle";
  mantle.point = {0, 0, 0};
  mantle.direction = {0, 0, 1};
  mantle.radius = 0.033;
  mantle.h_min = -0.06;
  mantle.h_max = 0.06;
  can.primitives = {mantle};
  can.symmetry_rotation_axes = {{0, 0, 1}};
  sdk::Primitive seen = mantle;
  seen.name = "cylinder0";
  seen.point = {0.2, 0.1, 0.9};
  seen.direction = {0, 0, -1};  // axis sign is arbitrary
  seen.radius = 0.035;
  seen.h_min = -0.04;
  seen.h_max = 0.05;
  seen.fit_rms = 0.002;
  sdk::PrimitiveSet scene;
  scene.items = {seen};
  const auto pose = pose_at({0.205, 0.1, 0.88});
  const auto cs = associate(can, scene, pose);
  ASSERT_EQ(cs.size(), 1u);
  EXPECT_EQ(cs[0].type, ConstraintType::LineCoincident);
  const auto s = solve(cs, &pose, can.symmetry_rotation_axes, {});
  EXPECT_EQ(s.free_translation, 1);  // along the axis
  EXPECT_EQ(s.free_rotation, 0);     // the spin about the axis is the can's symmetry
  EXPECT_NEAR(s.sigma_t, 0.002, 1e-12);
  // A radius that does not fit is not this cylinder.
  scene.items[0].radius = 0.08;
  EXPECT_TRUE(associate(can, scene, pose).empty());
}

TEST(Association, FacesOverlapIsTheSeparatingAxisTestOfTwoRectangles) {
  const Vector3d c(0, 0, 0), u(1, 0, 0), v(0, 1, 0);
  EXPECT_TRUE(faces_overlap(c, u, v, 0.1, 0.1, {0.15, 0, 0}, u, v, 0.1, 0.1, 0.0));
  EXPECT_FALSE(faces_overlap(c, u, v, 0.1, 0.1, {0.25, 0, 0}, u, v, 0.1, 0.1, 0.0));
  EXPECT_TRUE(faces_overlap(c, u, v, 0.1, 0.1, {0.25, 0, 0}, u, v, 0.1, 0.1, 0.06));
  // Rotated 45°: its corner reaches 0.1·√2 along u.
  const Vector3d u2 = Vector3d(1, 1, 0).normalized(), v2 = Vector3d(-1, 1, 0).normalized();
  EXPECT_TRUE(faces_overlap(c, u, v, 0.1, 0.1, {0.24, 0, 0}, u2, v2, 0.1, 0.1, 0.0));
  EXPECT_FALSE(faces_overlap(c, u, v, 0.1, 0.1, {0.25, 0, 0}, u2, v2, 0.1, 0.1, 0.0));
  // Unbounded (half size 0) overlaps everything along that axis.
  EXPECT_TRUE(faces_overlap(c, u, v, 0.0, 0.1, {5.0, 0, 0}, u, v, 0.1, 0.1, 0.0));
}

TEST(Association, BallRestingOnTheSupportGetsAPointOnPlaneRow) {
  sdk::ObjectModel ball;
  ball.name = "ball";
  sdk::Primitive sphere;
  sphere.kind = sdk::PrimitiveKind::Sphere;
  sphere.name = "sphere";
  sphere.radius = 0.055;
  ball.primitives = {sphere};
  ball.symmetry_rotation_axes = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  ball.environment = {sdk::EnvironmentConstraint{"sphere", "support", "distance", 0.055}};
  sdk::PrimitiveSet scene;
  scene.items = {table()};
  const auto resting = pose_at({0.1, 0.1, kTable + 0.056});
  const auto cs = associate(ball, scene, resting);
  ASSERT_EQ(cs.size(), 1u);
  EXPECT_EQ(cs[0].type, ConstraintType::PointOnPlane);
  const auto s = solve(cs, &resting, ball.symmetry_rotation_axes, {});
  EXPECT_EQ(s.free_translation, 2);
  EXPECT_EQ(s.free_rotation, 0);  // every rotation of a ball is a symmetry
  EXPECT_NEAR(s.row_c[0], kTable + 0.055, 1e-12);
  EXPECT_TRUE(associate(ball, scene, pose_at({0.1, 0.1, kTable + 0.1})).empty());
}

// A scene sphere (e.g. from the third-party example.sphere_detector) pins the ball's centre:
// three rows, in the air or on the table, while radius and centre agree with the prediction.
TEST(Association, ObservedSpherePinsTheBallCentreWhileRadiusAndCentreAgree) {
  sdk::ObjectModel ball;
  ball.name = "ball";
  sdk::Primitive sphere;
  sphere.kind = sdk::PrimitiveKind::Sphere;
  sphere.name = "sphere";
  sphere.radius = 0.055;
  ball.primitives = {sphere};
  ball.symmetry_rotation_axes = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  ball.environment = {sdk::EnvironmentConstraint{"sphere", "support", "distance", 0.055}};
  sdk::Primitive seen = sphere;
  seen.point = {0.104, 0.098, kTable + 0.2};
  seen.radius = 0.0555;
  seen.fit_rms = 0.002;
  sdk::PrimitiveSet scene;
  scene.items = {table(), seen};
  const auto flying = pose_at({0.1, 0.1, kTable + 0.2});
  const auto cs = associate(ball, scene, flying);
  ASSERT_EQ(cs.size(), 1u);  // lifted off: no support row, only the observed sphere
  EXPECT_EQ(cs[0].type, ConstraintType::PointCoincident);
  EXPECT_EQ(cs[0].label, "sphere coincident sphere");
  const auto s = solve(cs, &flying, ball.symmetry_rotation_axes, {});
  EXPECT_EQ(s.free_translation, 0);
  EXPECT_EQ(s.free_rotation, 0);
  EXPECT_NEAR(s.sigma_t, 0.002, 1e-9);
  // Every particle goes to the observed centre.
  double c[3] = {0, 0, 0};
  for (int i = 0; i < s.num_rows; ++i)
    for (int k = 0; k < 3; ++k) c[k] += s.pinv[k][i] * s.row_c[i];
  EXPECT_NEAR(c[0], 0.104, 1e-9);
  EXPECT_NEAR(c[1], 0.098, 1e-9);
  EXPECT_NEAR(c[2], kTable + 0.2, 1e-9);

  // Resting on the table: the support row and the sphere both hold; z is kept once.
  scene.items[1].point = {0.104, 0.098, kTable + 0.056};
  const auto resting = pose_at({0.1, 0.1, kTable + 0.056});
  const auto both = associate(ball, scene, resting);
  ASSERT_EQ(both.size(), 2u);
  SolveInfo info;
  const auto s2 = solve(both, &resting, ball.symmetry_rotation_axes, {}, {}, &info);
  EXPECT_EQ(s2.free_translation, 0);
  EXPECT_EQ(info.duplicate_rows, 1);

  // A sphere of another size, one too far from the prediction, or matching switched off: none.
  scene.items[1].radius = 0.08;
  EXPECT_EQ(associate(ball, scene, resting).size(), 1u);
  scene.items[1].radius = 0.0555;
  const auto far = associate(ball, scene, pose_at({0.1, 0.14, kTable + 0.056}));
  ASSERT_EQ(far.size(), 1u);  // the support row only
  EXPECT_EQ(far[0].type, ConstraintType::PointOnPlane);
  AssociationOptions off;
  off.match_spheres = false;
  EXPECT_EQ(associate(ball, scene, resting, off).size(), 1u);
}
