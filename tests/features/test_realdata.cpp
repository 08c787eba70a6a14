// Real mOSD scenes (tests/data/real/mosd; skipped when absent): each
// labelled object, moved to a known pose in its own real scene by the sequence builder
// (tpsc/sequence/builder.h, exact ground truth), is looked for in the whole frame with its cut-out
// points as the model. Prints which objects are found within 5 mm / 5 degrees, and the time of a
// call on the whole original frame at 7 mm voxels.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <set>

#include "common.h"
#include "tpsc/features/detector.h"
#include "tpsc/sequence/builder.h"
#include "tpsc/sequence/cloud_io.h"

#ifndef TPSC_REALDATA_DIR
#define TPSC_REALDATA_DIR "tests/data/real"
#endif

namespace fs = std::filesystem;
using namespace tpsc;

namespace {

const char* kScenes[] = {"test0", "test16", "test24", "test31", "test43"};

std::string scene_path(const std::string& name) {
  return std::string(TPSC_REALDATA_DIR) + "/mosd/" + name + ".pcd";
}

sdk::Config config(double leaf) {
  sdk::Config c;
  c.name = "detector";
  c.seed = 1;
  for (const auto& spec : features::detector_params())
    if (spec.default_value) c.params.set(spec.key, *spec.default_value);
  c.params.set("leaf", leaf);
  c.params.set("threads", std::int64_t{2});
  return c;
}

// A cloud in the camera frame, moved into the world frame by world_from_camera.
sdk::PointCloud to_world(const sdk::PointCloud& cam, const sdk::Pose& world_from_camera) {
  const Eigen::Isometry3d T = feat_test::iso(world_from_camera);
  sdk::PointCloud w = cam;
  w.frame_id = "world";
  for (std::size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector3d p =
        T * Eigen::Vector3d(cam.xyz[3 * i], cam.xyz[3 * i + 1], cam.xyz[3 * i + 2]);
    for (int k = 0; k < 3; ++k) w.xyz[3 * i + k] = static_cast<float>(p[k]);
  }
  w.normal.clear();
  const Eigen::Vector3d o = T.translation();
  w.viewpoints = {
      {static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z())}};
  w.sensor.clear();
  return w;
}

}  // namespace

TEST(FeatureDetectorReal, WholeMosdFrameAtSevenMillimetresTakesMeasuredTime) {
  const std::string file = scene_path("test0");
  if (!fs::exists(file)) GTEST_SKIP() << "real data not found at " << file;
  seq::LoadedCloud lc;
  std::string err;
  ASSERT_TRUE(seq::load_cloud(file, lc, err)) << err;
  // The model: label 20's points (camera frame, as its own object frame).
  seq::BuildOptions bo;
  bo.scene = file;
  bo.label = 20;
  bo.frames_free = 2;
  bo.frames_slide = 0;
  seq::BuildResult r;
  ASSERT_TRUE(seq::build_sequence(bo, r, err)) << err;
  sdk::ObjectModel model;
  model.name = "label20";
  model.surface = r.model;
  features::FeatureDetector d;
  d.configure(config(0.007));
  d.set_model(model);
  sdk::PointCloud scene = lc.cloud;
  scene.viewpoints = {{0, 0, 0}};
  scene.normal.clear();
  double best = 1e9, sum = 0;
  const int reps = 5;
  const std::clock_t c0 = std::clock();
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    d.detect(scene, nullptr, 3);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, ms);
    sum += ms;
  }
  const double cpu_ms = 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / reps;
  const auto& t = d.last_timing();
  std::printf(
      "mOSD test0 whole frame (%zu points), leaf 7 mm: %.1f ms best, %.1f ms mean of %d "
      "(CPU %.1f ms a call, all threads); "
      "last: voxel %.1f, planes+clusters %.1f, normals %.1f, fpfh %.1f, ransac %.1f, "
      "verify %.1f ms; %d voxels, %d above the support, %d clusters, %zu candidates\n",
      scene.size(), best, sum / reps, reps, cpu_ms, t.downsample_ms, t.segment_ms, t.normals_ms,
      t.features_ms, t.match_ms, d.last_verify_ms(), t.scene_points, t.foreground_points,
      t.clusters, d.last_candidates());
  EXPECT_LT(best, 5000.0);
}

TEST(FeatureDetectorReal, ReportsWhichLabelledMosdObjectsAreFoundWithinFiveMillimetres) {
  if (!fs::exists(scene_path("test0"))) GTEST_SKIP() << "real data not found";
  int found = 0, total = 0;
  for (const char* name : kScenes) {
    const std::string file = scene_path(name);
    if (!fs::exists(file)) continue;
    seq::LoadedCloud lc;
    std::string err;
    ASSERT_TRUE(seq::load_cloud(file, lc, err)) << err;
    std::map<std::uint32_t, std::size_t> labels;
    for (auto l : lc.label)
      if (l > 9) ++labels[l];
    for (const auto& [label, count] : labels) {
      if (count < 500) continue;
      const fs::path dir =
          fs::temp_directory_path() / ("tpsc_features_" + std::string(name) + "_" +
                                       std::to_string(label) + "_" + std::to_string(::getpid()));
      fs::remove_all(dir);
      seq::BuildOptions bo;
      bo.scene = file;
      bo.label = label;
      bo.out_dir = dir.string();
      bo.frames_free = 2;
      bo.frames_slide = 2;
      seq::BuildResult r;
      if (!seq::build_sequence(bo, r, err)) {
        std::printf("%s label %u: not built (%s)\n", name, label, err.c_str());
        fs::remove_all(dir);
        continue;
      }
      sdk::ObjectModel model;
      model.name = std::string(name) + "_" + std::to_string(label);
      model.surface = r.model;
      // A fitted cylinder (a can, a tube) makes the object symmetric about its axis.
      for (const auto& p : r.model_primitives)
        if (p.kind == sdk::PrimitiveKind::Cylinder) {
          model.symmetry_rotation_axes = {p.direction};
          break;
        }
      features::FeatureDetector d;
      d.configure(config(0.007));
      d.set_model(model);
      for (std::size_t f : {std::size_t{1}, r.frames.size() - 1}) {
        seq::LoadedCloud fr;
        ASSERT_TRUE(seq::load_cloud(r.frames[f], fr, err)) << err;
        const sdk::PointCloud scene = to_world(fr.cloud, r.world_from_camera);
        const auto t0 = std::chrono::steady_clock::now();
        const auto hyps = d.detect(scene, nullptr, 3);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        feat_test::PoseError e;
        if (!hyps.empty())
          e = feat_test::pose_error(hyps[0].world_from_object, r.groundtruth[f].pose, model);
        const bool ok = e.mm <= 5.0 && e.deg <= 5.0;
        ++total;
        found += ok;
        std::printf(
            "%s label %u frame %zu (%zu model pts): %s %.1f mm %.1f deg score %.2f, %.0f ms\n",
            name, label, f, r.model.size(), ok ? "FOUND" : "missed", e.mm, e.deg,
            hyps.empty() ? 0.0 : hyps[0].score, ms);
      }
      fs::remove_all(dir);
    }
  }
  std::printf("mOSD: %d of %d object frames found within 5 mm / 5 deg\n", found, total);
  EXPECT_GT(total, 0);
}
