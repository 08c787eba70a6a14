// The shared hypothesis verifier on the synthetic box scene.
#include <gtest/gtest.h>

#include <cmath>

#include "scene.h"
#include "tpsc/detection/verify.h"

namespace {

using tpsc::detection::pose_error;
using tpsc::detection::Verifier;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Fixture : ::testing::Test {
  tpsc::test_scene::BoxScene s;
  tpsc::sdk::PointCloud scene;
  tpsc::sdk::ObjectModel model;
  Verifier v;
  void SetUp() override {
    s.world_from_box = dettest::yawed(0.05, -0.03, 0.035, 30 * kDeg);
    scene = dettest::box_scene_cloud(s);
    model = dettest::box_object(s.box_size);
    v.set_model(model);
    v.set_scene(scene);
  }
};

TEST_F(Fixture, TruePoseMatchesMostVisiblePointsAndOffsetPosesFewer) {
  int visible = 0;
  const double share = v.inlier_share(s.world_from_box, &visible);
  EXPECT_GT(share, 0.85);
  EXPECT_GT(visible, 100);
  const double good = v.score(s.world_from_box);
  EXPECT_GT(good, 0.7);
  EXPECT_LE(good, 1.0);
  auto off = s.world_from_box;
  off.t[0] += 0.03;
  EXPECT_LT(v.score(off), 0.6 * good);
  EXPECT_LT(v.score(dettest::yawed(0.4, 0.3, 0.035, 0.0)), 0.1);  // empty table
}

TEST_F(Fixture, ScoreIsPenalisedWhenTheSceneIsSeenThroughTheObject) {
  // Sunk 5 cm into the table: its visible faces hide table points the sensor did see.
  auto sunk = s.world_from_box;
  sunk.t[2] -= 0.05;
  const auto e = v.evaluate(sunk);
  EXPECT_GT(e.violations, 0);
  EXPECT_LT(e.score, 0.35);
}

TEST_F(Fixture, RefineRecoversAPerturbedPose) {
  auto p = dettest::yawed(0.05 + 0.008, -0.03 - 0.006, 0.035 + 0.004, 36 * kDeg);
  const auto r = v.refine(p);
  double dt = 0, dr = 0;
  pose_error(r, s.world_from_box, {}, &dt, &dr);
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 1.0 * kDeg);
  EXPECT_GT(v.score(r), v.score(p));
}

TEST_F(Fixture, RankSortsRefinesAndDropsDuplicates) {
  std::vector<tpsc::sdk::PoseHypothesis> c;
  c.push_back({dettest::yawed(0.4, 0.3, 0.035, 0.0), 0, 0, "far"});
  c.push_back({dettest::yawed(0.052, -0.03, 0.035, 31 * kDeg), 0, 0, "a"});
  c.push_back({dettest::yawed(0.049, -0.031, 0.036, 29 * kDeg), 0, 0, "b"});
  c.push_back({dettest::yawed(0.055, -0.025, 0.035, 26 * kDeg), 0, 0, "c"});
  const auto out = v.rank(c, 3);
  ASSERT_GE(out.size(), 1u);
  double dt = 0, dr = 0;
  pose_error(out[0].world_from_object, s.world_from_box, {}, &dt, &dr);
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 1.0 * kDeg);
  for (std::size_t i = 1; i < out.size(); ++i) {
    EXPECT_LE(out[i].score, out[i - 1].score);
    pose_error(out[i].world_from_object, out[0].world_from_object, {}, &dt, &dr);
    EXPECT_FALSE(dt < 0.01 && dr < 10 * kDeg) << "duplicate kept";
  }
  EXPECT_TRUE(v.rank(c, 0).empty());
}

TEST(PoseError, IgnoresRotationAboutTheSymmetryAxis) {
  double dt = 0, dr = 0;
  const auto a = dettest::yawed(0, 0, 0, 0.0), b = dettest::yawed(0.003, 0, 0, 1.0);
  pose_error(a, b, {{0, 0, 1}}, &dt, &dr);
  EXPECT_NEAR(dt, 0.003, 1e-9);
  EXPECT_NEAR(dr, 0.0, 1e-6);
  pose_error(a, b, {}, &dt, &dr);
  EXPECT_NEAR(dr, 1.0, 1e-6);
}

TEST(Verifier, RejectsBadOptionsAndScoresNothingWithoutAScene) {
  tpsc::detection::VerifyOptions o;
  o.inlier_radius = 0;
  EXPECT_THROW(Verifier{o}, std::invalid_argument);
  Verifier v;
  v.set_model(dettest::box_object({0.1, 0.1, 0.1}));
  EXPECT_EQ(v.score(dettest::yawed(0, 0, 0, 0)), 0.0);
  tpsc::sdk::PointCloud empty;
  v.set_scene(empty);
  EXPECT_EQ(v.score(dettest::yawed(0, 0, 0, 0)), 0.0);
  EXPECT_TRUE(v.rank({{dettest::yawed(0, 0, 0, 0), 0, 0, ""}}, 1).empty());
}

}  // namespace
