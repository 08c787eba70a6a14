// The primitive-matching detector on the labelled mOSD scenes (tests/data/real beside the
// checkout; skipped when absent): each usable labelled object of tests/corpus/robustness.yaml,
// modelled by the sequence builder (the model `tpsc make-sequence` writes: fitted primitives, the
// unseen bottom face, "bottom coincident support", the symmetry axis of a can), found in the
// whole frame at rest (frame 0 of a path sequence, exact ground truth), voxelized at 7 mm with
// 18 mm normals as pipelines/pcd_sequence.yaml does.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <string>

#include "../realdata/realdata_common.h"
#include "scene.h"
#include "tpsc/detection/primitive_matcher.h"
#include "tpsc/model/model.h"
#include "tpsc/sequence/builder.h"
#include "tpsc/sequence/cloud_io.h"

namespace {

namespace fs = std::filesystem;
using tpsc::detection::pose_error;
using tpsc::detection::PrimitiveMatcher;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::string scene_path(const std::string& name) {
  return realdata::dir() + "/mosd/" + name + ".pcd";
}

// A camera-frame cloud in the world, with the camera as its viewpoint, preprocessed.
tpsc::sdk::PointCloud world_cloud(const tpsc::sdk::PointCloud& cam, const tpsc::sdk::Pose& wfc) {
  const Eigen::Isometry3d T = realdata::iso(wfc);
  tpsc::sdk::PointCloud w = cam;
  w.frame_id = "world";
  w.normal.clear();
  for (std::size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector3d p =
        T * Eigen::Vector3d(cam.xyz[3 * i], cam.xyz[3 * i + 1], cam.xyz[3 * i + 2]);
    for (int k = 0; k < 3; ++k) w.xyz[3 * i + k] = static_cast<float>(p[k]);
  }
  w.viewpoints = {
      {static_cast<float>(wfc.t[0]), static_cast<float>(wfc.t[1]), static_cast<float>(wfc.t[2])}};
  w.sensor.assign(w.size(), 0);
  return dettest::preprocess(w);
}

struct Case {
  const char* scene;
  std::uint32_t label;
};

class RealScenes : public ::testing::TestWithParam<Case> {};

void check(const Case& c, int frame_index, double mm, double deg) {
  if (!fs::exists(scene_path(c.scene)))
    GTEST_SKIP() << "real data not found at " << realdata::dir();
  realdata::TempDir tmp(std::string("det_") + c.scene + "_" + std::to_string(c.label));
  tpsc::seq::BuildOptions o;
  o.scene = scene_path(c.scene);
  o.label = c.label;
  o.frames = 2;
  o.speed_mm = mm;
  o.speed_deg = deg;
  o.out_dir = tmp.path.string();
  tpsc::seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(tpsc::seq::build_sequence(o, r, err)) << err;
  const auto model = tpsc::model::load_model_file((tmp.path / "model.yaml").string()).object;
  tpsc::seq::LoadedCloud frame;
  ASSERT_GT(r.frames.size(), static_cast<std::size_t>(frame_index));
  ASSERT_TRUE(tpsc::seq::load_cloud(r.frames[static_cast<std::size_t>(frame_index)], frame, err))
      << err;
  const auto scene = world_cloud(frame.cloud, r.world_from_camera);
  const auto& gt = r.groundtruth[static_cast<std::size_t>(frame_index)].pose;

  PrimitiveMatcher m;
  m.set_model(model);
  std::vector<tpsc::sdk::PoseHypothesis> hyp;
  double ms_best = 1e9, cpu_best = 1e9;
  for (int rep = 0; rep < 3; ++rep) {
    const std::clock_t c0 = std::clock();
    const auto t0 = std::chrono::steady_clock::now();
    hyp = m.detect(scene, nullptr, 5);
    cpu_best = std::min(cpu_best, 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    ms_best = std::min(
        ms_best,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  ASSERT_FALSE(hyp.empty()) << c.scene << " label " << c.label << ": support "
                            << m.stats().support_found << ", " << m.stats().clusters
                            << " clusters, " << m.stats().candidates << " candidates, "
                            << scene.size() << " points";
  double dt = 0, dr = 0;
  pose_error(hyp[0].world_from_object, gt, model.symmetry_rotation_axes, &dt, &dr);
  // The best of the returned hypotheses too, for the report.
  double bt = dt, br = dr;
  int bi = 0;
  for (std::size_t i = 1; i < hyp.size(); ++i) {
    double t = 0, a = 0;
    pose_error(hyp[i].world_from_object, gt, model.symmetry_rotation_axes, &t, &a);
    if (t < 0.005 && a < 5 * kDeg && !(bt < 0.005 && br < 5 * kDeg)) {
      bt = t, br = a, bi = static_cast<int>(i);
    }
  }
  double moved_t = 0, moved_r = 0;
  pose_error(gt, r.groundtruth[0].pose, {}, &moved_t, &moved_r);
  std::printf("%s label %u frame %d: %.1f mm, %.1f deg from where it was scanned\n", c.scene,
              c.label, frame_index, moved_t * 1e3, moved_r / kDeg);
  const auto& s = m.stats();
  std::printf(
      "%s label %u frame %d: %zu points, sym %zu: top-1 %.2f mm %.2f deg score %.3f (%s); ok at "
      "rank %d "
      "(%.2f mm %.2f deg); %.1f ms wall, %.1f ms CPU (support %.1f, clusters %.1f [%d], seeds %.1f "
      "[%d], rank "
      "%.1f)\n",
      c.scene, c.label, frame_index, scene.size(), model.symmetry_rotation_axes.size(), dt * 1e3,
      dr / kDeg, hyp[0].score, hyp[0].cue.c_str(), bi + 1, bt * 1e3, br / kDeg, ms_best, cpu_best,
      s.ms_support, s.ms_clusters, s.clusters, s.ms_seeds, s.candidates, s.ms_rank);
  EXPECT_LT(dt, 0.005) << c.scene << " label " << c.label;
  EXPECT_LT(dr, 5 * kDeg) << c.scene << " label " << c.label;
}

// At rest where it was recorded (frame 0 of the path).
TEST_P(RealScenes, LabelledObjectIsFoundInTheWholeFrameWithin5mmAnd5Degrees) {
  check(GetParam(), 0, 1.0, 0.1);
}

// Moved on the table and turned (frame 1 of a fast path, 30 mm / 15 deg per frame on average;
// the test prints how far), re-rendered: the camera sees the object from another angle than the
// model was scanned from.
TEST_P(RealScenes, MovedLabelledObjectIsFoundInTheWholeFrameWithin5mmAnd5Degrees) {
  check(GetParam(), 1, 30.0, 15.0);
}

INSTANTIATE_TEST_SUITE_P(Mosd, RealScenes,
                         ::testing::Values(Case{"test0", 20}, Case{"test0", 30}, Case{"test24", 20},
                                           Case{"test24", 30}, Case{"test31", 20},
                                           Case{"test31", 30}, Case{"test16", 20},
                                           Case{"test43", 20}, Case{"test43", 30},
                                           Case{"test43", 40}, Case{"test43", 50}),
                         [](const auto& info) {
                           return std::string(info.param.scene) + "_label" +
                                  std::to_string(info.param.label);
                         });

}  // namespace
