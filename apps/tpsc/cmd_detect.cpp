// `tpsc detect FRAME --model MODEL.yaml [--top K]`: the global pose detector of a filter
// (docs/detection.md) on one frame, through the real plugins: the frame is read as the sequence
// source reads it, placed in the world by the camera pose (tpsc.preprocessor.fuse), voxelized and given normals
// as pipelines/pcd_sequence.yaml does, then the detector's hypotheses are printed with their scores
// and the time taken (and, with --groundtruth, each one's error against the truth).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common.h"
#include "run_util.h"
#include "tpsc/evaluation/score.h"
#include "tpsc/sdk/pose_detector.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/sequence.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;
namespace seq = tpsc::seq;
using Clock = std::chrono::steady_clock;

struct DetectArgs {
  std::string frame, model, detector = "tpsc.pose_detector.cascade", params = "{}";
  std::string cameras, groundtruth;
  std::vector<double> camera_pose;
  int top = 5, repeat = 1;
  double leaf = 0.007, normal_radius = 0.018;
  bool json = false;
};

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// world_from_camera: --camera-pose, else the first camera of --cameras, else the identity.
sdk::Pose camera_pose(const DetectArgs& a) {
  if (!a.camera_pose.empty()) {
    if (a.camera_pose.size() != 7)
      throw std::invalid_argument("--camera-pose expects 7 numbers: x y z qx qy qz qw");
    return seq::pose_from_list(a.camera_pose);
  }
  if (a.cameras.empty()) return sdk::Pose{};
  std::vector<seq::CameraSpec> cams;
  std::string error;
  if (!seq::read_cameras(a.cameras, cams, error)) throw std::invalid_argument(error);
  if (cams.empty()) throw std::invalid_argument(a.cameras + ": no camera");
  return cams.front().world_from_camera;
}

// The frame as one camera's view (its own frame), for tpsc.preprocessor.fuse to place in the world.
sdk::RgbdFrame camera_frame(const DetectArgs& a, const sdk::Pose& world_from_camera) {
  seq::LoadedCloud loaded;
  std::string error;
  seq::LoadOptions lo;
  lo.keep_pixels = false;
  lo.keep_labels = false;
  if (!seq::load_cloud(a.frame, loaded, error, lo)) throw std::runtime_error(error);
  sdk::RgbdFrame f;
  sdk::Camera cam;
  cam.name = "camera";
  cam.world_from_camera = world_from_camera;
  f.cameras.push_back(cam);
  sdk::PointCloud view = std::move(loaded.cloud);
  view.frame_id = cam.name;
  view.viewpoints = {{0.0f, 0.0f, 0.0f}};
  f.views.push_back(std::move(view));
  return f;
}

// The ground truth for the frame: the pose of --groundtruth (TUM) nearest the frame's stamp
// (from its file name), or its first pose when the name carries none.
std::optional<sdk::Pose> truth(const DetectArgs& a) {
  if (a.groundtruth.empty()) return std::nullopt;
  std::vector<seq::TimedPose> poses;
  std::string error;
  if (!seq::read_tum(a.groundtruth, poses, error)) throw std::invalid_argument(error);
  if (poses.empty()) throw std::invalid_argument(a.groundtruth + ": no pose");
  const std::optional<double> stamp =
      seq::stamp_from_name(std::filesystem::path(a.frame).filename().string());
  std::size_t best = 0;
  if (stamp)
    for (std::size_t i = 1; i < poses.size(); ++i)
      if (std::abs(poses[i].stamp - *stamp) < std::abs(poses[best].stamp - *stamp)) best = i;
  return poses[best].pose;
}

void rpy_deg(const sdk::Pose& p, double out[3]) {
  const double x = p.q[0], y = p.q[1], z = p.q[2], w = p.q[3];
  out[0] = std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * 180 / M_PI;
  out[1] = std::asin(std::clamp(2 * (w * y - z * x), -1.0, 1.0)) * 180 / M_PI;
  out[2] = std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * 180 / M_PI;
}

int run_detect(const DetectArgs& a) {
  if (a.top < 1) throw std::invalid_argument("--top must be >= 1");
  if (a.repeat < 1) throw std::invalid_argument("--repeat must be >= 1");
  auto& reg = tpsc::cli::registry();
  const sdk::Pose wfc = camera_pose(a);
  const std::optional<sdk::Pose> gt = truth(a);

  auto model_node = tpsc::cli::make_node(reg, "tpsc.source.model", "{file: \"" + a.model + "\"}");
  auto model_out = tpsc::cli::run_node(*model_node, 0, {});
  auto model = std::static_pointer_cast<const sdk::ObjectModel>(model_out.at("model").data);

  auto c0 = Clock::now();
  auto frame = std::make_shared<const sdk::RgbdFrame>(camera_frame(a, wfc));
  const double read_ms = ms_since(c0);
  auto fuse = tpsc::cli::make_node(reg, "tpsc.preprocessor.fuse", "{}");
  auto voxel = tpsc::cli::make_node(reg, "tpsc.preprocessor.voxel_grid", fmt::format("{{leaf: {}}}", a.leaf));
  auto normals =
      tpsc::cli::make_node(reg, "tpsc.preprocessor.normals", fmt::format("{{radius: {}}}", a.normal_radius));
  c0 = Clock::now();
  auto fused =
      tpsc::cli::run_node(*fuse, 0, {{"frame", {sdk::PortType<sdk::RgbdFrame>::name, frame}}});
  auto raw = std::static_pointer_cast<const sdk::PointCloud>(fused.at("cloud").data);
  auto v = tpsc::cli::run_node(*voxel, 0, {{"cloud", fused.at("cloud")}});
  auto n = tpsc::cli::run_node(*normals, 0, {{"cloud", v.at("cloud")}});
  auto scene = std::static_pointer_cast<const sdk::PointCloud>(n.at("cloud").data);
  const double prep_ms = ms_since(c0);

  auto component = fw::create_component(reg, a.detector, a.params);
  auto detector = std::dynamic_pointer_cast<sdk::PoseDetector>(component);
  if (!detector) throw fw::ConfigError(a.detector + " is not a pose_detector component");
  detector->set_model(*model);
  std::vector<sdk::PoseHypothesis> hyps;
  double ms_min = HUGE_VAL, ms_sum = 0;
  for (int r = 0; r < a.repeat; ++r) {
    c0 = Clock::now();
    hyps = detector->detect(*scene, nullptr, a.top);
    const double ms = ms_since(c0);
    ms_min = std::min(ms_min, ms);
    ms_sum += ms;
  }
  tpsc::eval::Symmetry sym{model->symmetry_rotation_axes, model->symmetry_translation_axes};

  nlohmann::json j;
  j["frame"] = a.frame;
  j["detector"] = a.detector;
  j["points"] = {{"read", raw->size()}, {"scene", scene->size()}};
  j["ms"] = {{"read", read_ms},
             {"preprocess", prep_ms},
             {"detect_mean", ms_sum / a.repeat},
             {"detect_min", ms_min}};
  j["state"] = hyps.empty() ? "lost" : "found";
  j["hypotheses"] = nlohmann::json::array();
  for (const auto& h : hyps) {
    nlohmann::json e;
    const auto& p = h.world_from_object;
    e["pose"] = {p.t[0], p.t[1], p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]};
    e["score"] = h.score;
    e["inlier_share"] = h.inlier_share;
    e["cue"] = h.cue;
    if (gt) {
      const auto fe = tpsc::eval::frame_error(*gt, p, sym);
      e["error_mm"] = fe.t_norm * 1e3;
      e["error_deg"] = fe.r_angle * 180 / M_PI;
    }
    j["hypotheses"].push_back(e);
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return tpsc::cli::kOk;
  }
  std::printf(
      "%s: %zu points, %zu after voxel %.3f m + normals (read %.1f ms, preprocess %.1f ms)\n",
      a.frame.c_str(), raw->size(), scene->size(), a.leaf, read_ms, prep_ms);
  std::printf("%s: %.1f ms per call (mean of %d; min %.1f ms)\n", a.detector.c_str(),
              ms_sum / a.repeat, a.repeat, ms_min);
  if (hyps.empty()) {
    std::printf("no hypothesis: the object was not found (state lost)\n");
    return tpsc::cli::kOk;
  }
  std::printf("%-4s %-7s %-7s %-9s %-9s %-9s %-8s %-8s %-8s %s%s\n", "rank", "score", "inliers",
              "x [m]", "y [m]", "z [m]", "roll", "pitch", "yaw", gt ? "err mm / deg  " : "", "cue");
  for (std::size_t i = 0; i < hyps.size(); ++i) {
    const auto& h = hyps[i];
    double r[3];
    rpy_deg(h.world_from_object, r);
    std::string err;
    if (gt)
      err = fmt::format("{:6.1f} / {:5.1f}  ", j["hypotheses"][i]["error_mm"].get<double>(),
                        j["hypotheses"][i]["error_deg"].get<double>());
    std::printf("%-4zu %-7.3f %-7.3f %-9.4f %-9.4f %-9.4f %-8.1f %-8.1f %-8.1f %s%s\n", i + 1,
                h.score, h.inlier_share, h.world_from_object.t[0], h.world_from_object.t[1],
                h.world_from_object.t[2], r[0], r[1], r[2], err.c_str(), h.cue.c_str());
  }
  return tpsc::cli::kOk;
}

tpsc::cli::CommandRegistrar reg("detect", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<DetectArgs>();
  auto* sub = app.add_subcommand(
      "detect",
      "Find the object in one frame without a prior pose: print the global pose "
      "detector's hypotheses with their scores and the time taken (docs/detection.md)");
  sub->add_option("frame", a->frame, "Frame (.pcd or .ply), camera frame")->required();
  sub->add_option("--model", a->model, "Object model (YAML, `tpsc model fit`)")->required();
  sub->add_option("--top", a->top, "Hypotheses to print (default 5)");
  sub->add_option("--detector", a->detector,
                  "Detector type (default tpsc.pose_detector.cascade; `tpsc plugins`)");
  sub->add_option("--params", a->params,
                  "Detector parameters, a YAML flow map: \"{min_score: 0.5}\"");
  sub->add_option("--camera-pose", a->camera_pose, "world_from_camera: x y z qx qy qz qw")
      ->expected(7);
  sub->add_option("--cameras", a->cameras, "cameras.yaml (its first camera's pose)");
  sub->add_option("--groundtruth", a->groundtruth,
                  "TUM file: print each hypothesis' error (the pose at the frame's stamp)");
  sub->add_option("--leaf", a->leaf, "Voxel leaf [m] (default 0.007, as pcd_sequence.yaml)");
  sub->add_option("--normal-radius", a->normal_radius, "Normal radius [m] (default 0.018)");
  sub->add_option("--repeat", a->repeat, "Calls to time (default 1)");
  sub->add_flag("--json", a->json, "Print JSON");
  sub->callback([a, &rc] { tpsc::cli::guarded(rc, [a] { return run_detect(*a); }); });
});

}  // namespace
