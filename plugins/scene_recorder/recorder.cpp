#include "recorder.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <unordered_set>

#include "tpsc/sdk/plugin.h"

namespace tpsc::scene_recorder {

using sdk::ParamSpec;

namespace {

// mkdir -p: false when the folder does not exist afterwards.
bool make_dirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  return std::filesystem::is_directory(path, ec);
}

bool in_range(float v) { return std::isfinite(v) && std::fabs(v) < 32.7f; }

// Evenly spaced picks of `keep` out of `n` (all of them when keep >= n).
std::vector<std::size_t> thin(std::size_t n, std::size_t keep) {
  std::vector<std::size_t> out;
  if (keep >= n) {
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = i;
    return out;
  }
  out.reserve(keep);
  for (std::size_t k = 0; k < keep; ++k) out.push_back(k * n / keep);
  return out;
}

std::uint64_t voxel_key(const float* p, double leaf, bool fine) {
  auto cell = [&](float v) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / leaf)) + (1 << 20)) &
           0x1FFFFF;
  };
  return (cell(p[0]) << 43) | (cell(p[1]) << 22) | (cell(p[2]) << 1) | (fine ? 1u : 0u);
}

nlohmann::ordered_json pose_json(const sdk::Pose& p) { return {{"t", p.t}, {"q", p.q}}; }

}  // namespace

void encode_point(const float xyz[3], const std::uint8_t rgb[3], std::uint8_t out[kPointBytes]) {
  for (int k = 0; k < 3; ++k) {
    const auto mm = static_cast<std::int16_t>(std::lround(xyz[k] * 1000.0f));
    const auto u = static_cast<std::uint16_t>(mm);
    out[2 * k] = static_cast<std::uint8_t>(u & 0xFF);
    out[2 * k + 1] = static_cast<std::uint8_t>(u >> 8);
  }
  out[6] = rgb[0];
  out[7] = rgb[1];
  out[8] = rgb[2];
}

std::vector<std::uint8_t> decimate(const sdk::PointCloud& cloud, const Decimation& d) {
  const std::size_t n = cloud.size();
  const bool colors = cloud.has_colors();
  std::vector<std::size_t> near, far;
  std::unordered_set<std::uint64_t> seen;
  seen.reserve(4 * d.max_points);
  const double r2 = d.object_radius * d.object_radius, range2 = d.range * d.range;
  // Away from the object every step-th point only: a fused frame holds ~400k points, and ~30 per
  // kept point fill the coarse voxels (all of them cost the synthetic run 20 ms a frame). Near the
  // object, a small share of the cloud, every point counts.
  const std::size_t step =
      std::max<std::size_t>(1, n / (30 * std::max<std::size_t>(1, d.max_points)));
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &cloud.xyz[3 * i];
    const double dx = p[0] - d.center[0], dy = p[1] - d.center[1], dz = p[2] - d.center[2];
    const double dist2 = dx * dx + dy * dy + dz * dz;
    const bool fine = dist2 <= r2;
    if (!fine && i % step != 0) continue;
    if (range2 > 0 && dist2 > range2) continue;
    if (!in_range(p[0]) || !in_range(p[1]) || !in_range(p[2])) continue;
    if (!seen.insert(voxel_key(p, fine ? d.object_leaf : d.leaf, fine)).second) continue;
    (fine ? near : far).push_back(i);
  }
  // The object's neighbourhood is what the view is for: it keeps its points first; the context
  // keeps at least a quarter of the budget.
  const std::size_t budget = d.max_points;
  std::size_t keep_far =
      std::min(far.size(), std::max(budget / 4, budget - std::min(budget, near.size())));
  std::size_t keep_near = std::min(near.size(), budget - std::min(budget, keep_far));
  std::vector<std::uint8_t> out;
  out.reserve((keep_near + keep_far) * kPointBytes);
  const std::uint8_t grey[3] = {150, 150, 150};
  for (const auto* list : {&near, &far}) {
    const std::size_t keep = list == &near ? keep_near : keep_far;
    for (std::size_t k : thin(list->size(), keep)) {
      const std::size_t i = (*list)[k];
      std::uint8_t enc[kPointBytes];
      encode_point(&cloud.xyz[3 * i], colors ? &cloud.rgb[3 * i] : grey, enc);
      out.insert(out.end(), enc, enc + kPointBytes);
    }
  }
  return out;
}

std::string frames_json(const std::vector<FrameRecord>& frames, const std::string& model_name,
                        std::size_t model_points, double model_radius) {
  nlohmann::ordered_json j;
  j["format"] = "tpsc.sink.scene_recorder/1";
  j["point_bytes"] = kPointBytes;
  j["model"] = {{"name", model_name}, {"points", model_points}, {"radius", model_radius}};
  j["frames"] = nlohmann::ordered_json::array();
  for (const FrameRecord& f : frames) {
    nlohmann::ordered_json jf;
    jf["index"] = f.index;
    jf["stamp"] = f.stamp;
    jf["first"] = f.first;
    jf["count"] = f.count;
    if (f.estimate) {
      jf["estimate"] = pose_json(f.estimate->world_from_object);
      jf["estimate"]["state"] = sdk::to_string(f.estimate->state);
      jf["estimate"]["particles"] = f.estimate->particles;
    }
    if (f.groundtruth) jf["groundtruth"] = pose_json(*f.groundtruth);
    j["frames"].push_back(std::move(jf));
  }
  // A model name that is not valid UTF-8 gets U+FFFD in place of its bad bytes.
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

sdk::ComponentInfo SceneRecorder::info() {
  sdk::ComponentInfo i;
  i.type = "tpsc.sink.scene_recorder";
  i.kind = sdk::ComponentKind::Sink;
  i.description =
      "Keeps a small decimated scene cloud per frame, the model's points, the estimated and true "
      "poses and the state under <out>/<node>/ for the 3-D view of `tpsc report` (nothing "
      "without --out); `tpsc run --record-scene` adds it";
  i.params = {
      ParamSpec::real("leaf", 0.04, "voxel edge away from the object [m]").range(0.001, 10),
      ParamSpec::real("object_leaf", 0.01, "voxel edge near the object [m]").range(0.0005, 10),
      ParamSpec::real("margin", 0.05,
                      "'near the object': within its bounding sphere plus this margin [m]")
          .range(0, 10),
      ParamSpec::real("range", 1.0,
                      "scene points farther than this from the object are left out (0: none) [m]")
          .range(0, 1000),
      ParamSpec::integer("max_points", 1500, "scene points kept per frame").range(1, 1000000),
      ParamSpec::integer("model_points", 800, "model surface points kept").range(1, 1000000)};
  i.inputs = {sdk::port<sdk::PointCloud>("cloud", "the scene (world frame)", true),
              sdk::port<sdk::ObjectModel>("model", "the tracked object", true),
              sdk::port<sdk::Estimate>("estimate", "the filter's estimate", true),
              sdk::port<sdk::GroundTruth>("groundtruth", "the true pose", true)};
  i.factory = sdk::make_component<SceneRecorder>;
  return i;
}

void SceneRecorder::configure(const sdk::Config& config) {
  dec_.leaf = config.params.get_double("leaf");
  dec_.object_leaf = config.params.get_double("object_leaf");
  dec_.max_points = static_cast<std::size_t>(config.params.get_int("max_points"));
  margin_ = config.params.get_double("margin");
  range_ = config.params.get_double("range");
  model_points_ = static_cast<std::size_t>(config.params.get_int("model_points"));
  if (config.out_dir.empty()) return;
  dir_ = config.out_dir + "/" + config.name;
  if (!make_dirs(dir_)) throw std::runtime_error(config.name + ": cannot create directory " + dir_);
  scene_.reset(std::fopen((dir_ + "/scene.bin").c_str(), "wb"));
  if (!scene_)
    throw std::runtime_error(config.name + ": cannot write " + dir_ +
                             "/scene.bin: " + std::strerror(errno));
}

bool SceneRecorder::process(sdk::FrameIO& io) {
  FrameRecord rec;
  rec.index = io.index;
  rec.stamp = io.stamp;
  auto est = io.input<sdk::Estimate>("estimate");
  if (est && sdk::is_finite(est->world_from_object)) rec.estimate = *est;
  auto gt = io.input<sdk::GroundTruth>("groundtruth");
  if (gt && gt->valid) rec.groundtruth = gt->world_from_object;
  if (rec.estimate) rec.estimate->constraints.clear();  // not recorded: keeps the copy small
  if (rec.estimate)
    last_pose_ = rec.estimate->world_from_object;
  else if (rec.groundtruth)
    last_pose_ = *rec.groundtruth;

  auto model = io.input<sdk::ObjectModel>("model");
  if (model && model.get() != model_seen_ && !dir_.empty()) {
    model_seen_ = model.get();
    model_name_ = model->name;
    const auto& h = model->half_extent;
    model_radius_ = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    const sdk::PointCloud& s = model->surface;
    const std::uint8_t grey[3] = {200, 200, 200};
    std::vector<std::uint8_t> bytes;
    for (std::size_t i : thin(s.size(), model_points_)) {
      if (!in_range(s.xyz[3 * i]) || !in_range(s.xyz[3 * i + 1]) || !in_range(s.xyz[3 * i + 2]))
        continue;
      std::uint8_t enc[kPointBytes];
      encode_point(&s.xyz[3 * i], s.has_colors() ? &s.rgb[3 * i] : grey, enc);
      bytes.insert(bytes.end(), enc, enc + kPointBytes);
    }
    model_count_ = bytes.size() / kPointBytes;
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen((dir_ + "/model.bin").c_str(), "wb"));
    if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f.get()) != bytes.size())
      throw std::runtime_error("cannot write " + dir_ + "/model.bin");
  }

  auto cloud = io.input<sdk::PointCloud>("cloud");
  rec.first = points_;
  if (cloud && scene_) {
    Decimation d = dec_;
    if (last_pose_) {
      d.center = {last_pose_->t[0], last_pose_->t[1], last_pose_->t[2]};
      d.object_radius = model_radius_ + margin_;
      d.range = range_;
    }
    const std::vector<std::uint8_t> bytes = decimate(*cloud, d);
    if (std::fwrite(bytes.data(), 1, bytes.size(), scene_.get()) != bytes.size())
      throw std::runtime_error("cannot write " + dir_ + "/scene.bin");
    rec.count = bytes.size() / kPointBytes;
    points_ += rec.count;
  }
  if (!dir_.empty()) frames_.push_back(std::move(rec));
  return true;
}

void SceneRecorder::finish(sdk::Report& report) {
  report.set("frames", static_cast<double>(frames_.size()));
  report.set("points", static_cast<double>(points_));
  if (dir_.empty()) return;
  const bool closed = !scene_ || std::fclose(scene_.release()) == 0;
  const std::string text = frames_json(frames_, model_name_, model_count_, model_radius_);
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen((dir_ + "/frames.json").c_str(), "w"));
  const bool ok = f && std::fwrite(text.data(), 1, text.size(), f.get()) == text.size() &&
                  std::fclose(f.release()) == 0;
  if (!ok || !closed) throw std::runtime_error("cannot write the scene record in " + dir_);
  report.set("dir", dir_);
  report.set("bytes", static_cast<double>(points_ * kPointBytes + model_count_ * kPointBytes));
}

}  // namespace tpsc::scene_recorder
