// The primitive-matching detector on the synthetic box scene.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "scene.h"
#include "tpsc/detection/primitive_matcher.h"

namespace {

using tpsc::detection::MatcherOptions;
using tpsc::detection::pose_error;
using tpsc::detection::PrimitiveMatcher;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

TEST(PrimitiveMatcher, FindsTheSyntheticBoxWithin5mmAnd5Degrees) {
  for (double yaw : {0.0, 30.0, 75.0, 140.0, -100.0}) {
    tpsc::test_scene::BoxScene s;
    s.world_from_box = dettest::yawed(0.06, -0.04, 0.035, yaw * kDeg);
    const auto scene = dettest::box_scene_cloud(s);
    PrimitiveMatcher m;
    m.set_model(dettest::box_object(s.box_size));
    const auto t0 = std::chrono::steady_clock::now();
    const auto hyp = m.detect(scene, nullptr, 3);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_FALSE(hyp.empty()) << "yaw " << yaw;
    double dt = 0, dr = 0;
    pose_error(hyp[0].world_from_object, s.world_from_box, {}, &dt, &dr);
    std::printf("yaw %6.1f: %zu points, %.2f mm, %.2f deg, score %.3f (%s), %.1f ms\n", yaw,
                scene.size(), dt * 1e3, dr / kDeg, hyp[0].score, hyp[0].cue.c_str(), ms);
    EXPECT_LT(dt, 0.005) << "yaw " << yaw;
    EXPECT_LT(dr, 5 * kDeg) << "yaw " << yaw;
    EXPECT_GE(hyp[0].score, m.options().min_score);
    for (std::size_t i = 1; i < hyp.size(); ++i) EXPECT_LE(hyp[i].score, hyp[0].score);
  }
}

TEST(PrimitiveMatcher, AFrameWithoutTheObjectGivesNoHypothesis) {
  tpsc::test_scene::BoxScene s;
  s.world_from_box = dettest::yawed(0.06, -0.04, 0.035, 0.5);
  auto scene = dettest::box_scene_cloud(s);
  // The box's points removed: only the table is left.
  tpsc::sdk::PointCloud rest;
  rest.viewpoints = scene.viewpoints;
  for (std::size_t i = 0; i < scene.size(); ++i) {
    if (scene.xyz[3 * i + 2] > 0.004f) continue;
    for (int k = 0; k < 3; ++k) {
      rest.xyz.push_back(scene.xyz[3 * i + k]);
      rest.normal.push_back(scene.normal[3 * i + k]);
      rest.rgb.push_back(scene.rgb[3 * i + k]);
    }
    rest.sensor.push_back(scene.sensor[i]);
  }
  PrimitiveMatcher m;
  m.set_model(dettest::box_object(s.box_size));
  EXPECT_TRUE(m.detect(rest, nullptr, 3).empty());
  EXPECT_TRUE(m.detect(tpsc::sdk::PointCloud{}, nullptr, 3).empty());
}

TEST(PrimitiveMatcher, DetectBeforeSetModelThrows) {
  PrimitiveMatcher m;
  tpsc::test_scene::BoxScene s;
  EXPECT_THROW(m.detect(dettest::box_scene_cloud(s), nullptr, 1), std::runtime_error);
}

TEST(PrimitiveMatcher, RejectsBadOptions) {
  MatcherOptions o;
  o.up = {0, 0, 0};
  EXPECT_THROW(PrimitiveMatcher{o}, std::invalid_argument);
  o = MatcherOptions{};
  o.yaw_steps = 0;
  EXPECT_THROW(PrimitiveMatcher{o}, std::invalid_argument);
  o = MatcherOptions{};
  o.min_score = 1.5;
  EXPECT_THROW(PrimitiveMatcher{o}, std::invalid_argument);
}

TEST(PrimitiveMatcher, AModelWithoutPrimitivesFallsBackToTheYawSweep) {
  tpsc::test_scene::BoxScene s;
  s.world_from_box = dettest::yawed(-0.05, 0.02, 0.035, 20 * kDeg);
  auto model = dettest::box_object(s.box_size);
  model.primitives.clear();
  model.environment.clear();
  PrimitiveMatcher m;
  m.set_model(model);
  ASSERT_FALSE(m.notes().empty());
  const auto hyp = m.detect(dettest::box_scene_cloud(s), nullptr, 1);
  ASSERT_FALSE(hyp.empty());
  double dt = 0, dr = 0;
  pose_error(hyp[0].world_from_object, s.world_from_box, {}, &dt, &dr);
  EXPECT_LT(dt, 0.005);
  EXPECT_LT(dr, 5 * kDeg);
}

}  // namespace
