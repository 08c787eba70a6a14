// Plugin tpsc_synthetic: node `tpsc.source.synthetic`, the built-in default scene
// (docs/synthetic.md).
#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "tpsc/model/model.h"
#include "tpsc/sdk/sdk.h"
#include "tpsc/synthetic/synthetic.h"

namespace {

using namespace tpsc;

// Object k (0-based, in `objects` order) leaves on `model`/`groundtruth` for k = 0, on
// `model<k>`/`groundtruth<k>` after (sdk::object_port).
using sdk::kMaxObjects;
using sdk::object_port;

// The entries of `objects`: names or paths separated by commas and/or spaces ("box, soda_can").
// An empty entry (",,") is kept as "" so that check() can refuse it.
std::vector<std::string> split_objects(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  bool comma_pending = false;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur);
    cur.clear();
  };
  for (char c : text) {
    if (c == ',') {
      if (cur.empty() && (comma_pending || out.empty())) out.push_back("");
      flush();
      comma_pending = true;
    } else if (c == ' ' || c == '\t') {
      flush();
    } else {
      cur += c;
      comma_pending = false;
    }
  }
  if (comma_pending && cur.empty()) out.push_back("");
  flush();
  return out;
}

// The tracked objects' names: `objects` when set, else `object`.
std::vector<std::string> object_names(const sdk::Params& p) {
  const std::string& objects = p.get_string("objects");
  if (objects.find_first_not_of(" \t") == std::string::npos) return {p.get_string("object")};
  return split_objects(objects);
}

void check_objects(const sdk::Params& p) {
  const std::vector<std::string> names = object_names(p);
  for (const auto& n : names)
    if (n.empty())
      throw sdk::ParamError({"objects"}, "objects: an empty entry in '" + p.get_string("objects") +
                                             "'; give names or model paths separated by commas");
  if (names.size() > kMaxObjects)
    throw sdk::ParamError({"objects"}, "objects: " + std::to_string(names.size()) +
                                           " objects, the source has ports for at most " +
                                           std::to_string(kMaxObjects));
  if (p.has("offsets") && p.get_list("offsets").size() != 2 * names.size())
    throw sdk::ParamError({"offsets", "objects"},
                          "offsets: " + std::to_string(p.get_list("offsets").size()) +
                              " values for " + std::to_string(names.size()) +
                              " object(s); give one x, y pair per object");
}

class SyntheticNode : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    using P = sdk::ParamSpec;
    sdk::ComponentInfo i;
    i.type = "tpsc.source.synthetic";
    i.kind = sdk::ComponentKind::Source;
    i.description =
        "Built-in synthetic tabletop scene: 1-3 Kinect-v2-like depth cameras, analytic ray casting "
        "of a primitive object on the paper's two-segment trajectory (6-DoF onto the table, then a "
        "3-DoF slide), depth noise, optional distractors and occluder. Needs no data on disk.";
    i.params = {
        P::string("object", "juice",
                  "built-in model (box, juice, milk, kinectbox, soda_can, ball, woodbox) or a "
                  "model .yaml path"),
        P::string("objects", "",
                  "several tracked objects, names or model paths separated by commas "
                  "(\"box, soda_can, juice\", at most 6); set, it replaces `object`. Object k "
                  "leaves on model/groundtruth (k = 0) and model<k>/groundtruth<k> "
                  "(docs/multi-object.md)"),
        P::list("offsets", {},
                "x, y shift [m] of each object's path on the table, one pair per object in "
                "`objects` order (unset: side by side along x, 4 cm apart beyond their reach, in "
                "more rows when one leaves the table; one object: 0, 0, the paper's path)")
            .no_default(),
        P::integer("cameras", 3, "number of cameras (1-3)").range(1, 3),
        P::integer("frames", 150,
                   "sequence length at speed 1 (the path's length); the source is exhausted "
                   "with the path")
            .at_least(1),
        P::real("rate_hz", 30.0, "frame rate [Hz] (stamps = index / rate_hz)").range(0.1, 1000),
        P::real("speed", 1.0,
                "trajectory speed: frame i shows the path at speed * i (same path, in 1/speed "
                "of the frames; the source ends with the path)")
            .range(0.01, 100),
        P::boolean("loop", false,
                   "after the path's end run it back to the start and forward again, without "
                   "end (continuous motion, stamps counting on): a scene that repeats, for soaks; "
                   "stop with --frames"),
        P::integer("seed", -1, "noise seed; -1 = the run's --seed").at_least(-1),
        P::real("noise", 1.0, "global noise scale: 0 = noise-free, unquantised depth").range(0, 10),
        P::real("axial_noise", 1.0, "scale of the axial sigma(z) = 1.5 mm + 1.5 mm (z - 0.5)^2")
            .range(0, 10),
        P::real("lateral_noise_px", 0.3, "std of the per-ray sub-pixel jitter [px]").range(0, 5),
        P::real("quantization", 0.001, "depth quantisation step [m] (0 = off)").range(0, 0.05),
        P::real("dropout", 0.01, "probability of a random missing pixel").range(0, 1),
        P::real("grazing_deg", 75.0, "no return above this incidence angle [deg] (90 = off)")
            .range(0, 90),
        P::real("min_range", 0.5, "minimum depth [m]").range(0, 10),
        P::real("max_range", 4.5, "maximum depth [m]").range(0.1, 100),
        P::real("shading", 0.25, "Lambert shading amount (0 = flat face colours)").range(0, 1),
        P::real("table_height", 0.75, "z of the table top [m]").range(0.1, 3),
        P::list("table_size", {1.4, 0.9}, "table top size x, y [m]").size(2).range(0.3, 10),
        P::boolean("legs", true, "render the table legs"),
        P::boolean("floor", true, "render the floor (z = 0)"),
        P::boolean("distractors", false, "a static box and can on the table"),
        P::boolean("occluder", false, "a pole passing in front of camera 0 (frames 40%-60%)"),
        P::real("camera_distance", 1.4,
                "horizontal distance of the cameras from the table centre [m]")
            .range(0.3, 10),
        P::real("camera_height", 0.75, "camera height above the table top [m]").range(-1, 5),
        P::integer("stride", 1, "render every stride-th pixel in x and y").range(1, 16),
        P::integer("threads", 0,
                   "OpenMP threads casting rays: 0 = OpenMP's default, -N = all cores but N (at "
                   "least 1; with prefetch the render runs beside the frame loop's own OpenMP "
                   "stages, which then keep N cores)")
            .range(-1024, 1024),
        P::boolean("write", false,
                   "also write <out>/<node>/cloud_%04d_cam%d.pcd, groundtruth.txt (TUM), "
                   "cameras.yaml"),
    };
    i.outputs = {
        sdk::port<sdk::RgbdFrame>(
            "frame", "one cloud per camera, in its camera frame, with rgb, no normals"),
        sdk::port<sdk::GroundTruth>("groundtruth",
                                    "world_from_object of the tracked object (the first one)"),
        sdk::port<sdk::ObjectModel>(
            "model", "the tracked object's model (the first one), same pointer every frame"),
    };
    for (std::size_t k = 1; k < kMaxObjects; ++k) {
      const std::string n = std::to_string(k);
      i.outputs.push_back(sdk::port<sdk::GroundTruth>(
          object_port("groundtruth", k), "world_from_object of object " + n + " of `objects`"));
      i.outputs.push_back(sdk::port<sdk::ObjectModel>(object_port("model", k),
                                                      "the model of object " + n +
                                                          " of `objects` (from 0), same pointer "
                                                          "every frame"));
    }
    i.factory = sdk::make_component<SyntheticNode>;
    i.check = [](const sdk::Params& p) {
      if (!(p.get_double("max_range") > p.get_double("min_range")))
        throw sdk::ParamError({"max_range", "min_range"}, "max_range must be > min_range");
      check_objects(p);
    };
    return i;
  }

  void configure(const sdk::Config& config) override {
    const sdk::Params& p = config.params;
    name_ = config.name;
    const std::vector<std::string> names = object_names(p);
    const bool listed =
        names.size() > 1 || p.get_string("objects").find_first_not_of(" \t") != std::string::npos;
    std::vector<model::Model> models;
    for (const auto& n : names) models.push_back(load_object(config, n, listed));
    synthetic::SceneOptions so;
    so.cameras = static_cast<int>(p.get_int("cameras"));
    so.frames = static_cast<int>(p.get_int("frames"));
    so.rate_hz = p.get_double("rate_hz");
    so.speed = p.get_double("speed");
    so.table_height = p.get_double("table_height");
    const auto& ts = p.get_list("table_size");
    so.table_size = {ts.at(0), ts.at(1)};
    so.legs = p.get_bool("legs");
    so.floor = p.get_bool("floor");
    so.distractors = p.get_bool("distractors");
    so.occluder = p.get_bool("occluder");
    so.camera_distance = p.get_double("camera_distance");
    so.camera_height = p.get_double("camera_height");
    const auto offsets = object_offsets(p, models);
    for (std::size_t k = 0; k < models.size(); ++k)
      warn_off_table(config, so, models[k], offsets[k]);
    opt_.noise.scale = p.get_double("noise");
    opt_.noise.axial = p.get_double("axial_noise");
    opt_.noise.lateral_px = p.get_double("lateral_noise_px");
    opt_.noise.quantization = p.get_double("quantization");
    opt_.noise.dropout = p.get_double("dropout");
    opt_.noise.grazing_deg = p.get_double("grazing_deg");
    opt_.noise.min_range = p.get_double("min_range");
    opt_.noise.max_range = p.get_double("max_range");
    opt_.shading = p.get_double("shading");
    opt_.stride = static_cast<int>(p.get_int("stride"));
    const int threads = static_cast<int>(p.get_int("threads"));
    opt_.threads = threads >= 0 ? threads : std::max(1, omp_get_num_procs() + threads);
    const std::int64_t s = p.get_int("seed");
    seed_ = s >= 0 ? static_cast<std::uint64_t>(s) : config.seed;
    std::vector<synthetic::SceneObject> objects;
    for (std::size_t k = 0; k < models.size(); ++k) {
      models_.push_back(std::make_shared<const sdk::ObjectModel>(models[k].object));
      objects.push_back({std::move(models[k]), offsets[k]});
    }
    model_ = models_.front();
    scene_ = std::make_unique<synthetic::Scene>(std::move(objects), so);
    loop_ = p.get_bool("loop");
    write_ = p.get_bool("write");
    if (write_) {
      if (config.out_dir.empty())
        throw std::invalid_argument(config.name +
                                    ": write: true needs an output directory (--out)");
      dir_ = (std::filesystem::path(config.out_dir) / config.name).string();
      std::error_code ec;
      std::filesystem::create_directories(dir_, ec);
      if (ec) throw std::runtime_error(dir_ + ": cannot create directory: " + ec.message());
      synthetic::write_cameras_yaml(dir_ + "/cameras.yaml", scene_->cameras());
      gt_.open(dir_ + "/groundtruth.txt");
      if (!gt_) throw std::runtime_error(dir_ + "/groundtruth.txt: cannot write");
      gt_ << "# timestamp tx ty tz qx qy qz qw (world_from_object, " << model_->name << ")\n";
    }
  }

  bool process(sdk::FrameIO& io) override {
    const int f = scene_frame(io.index);
    if (f >= scene_->frame_count()) return false;
    const auto t0 = std::chrono::steady_clock::now();
    // Reuse a frame buffer nobody downstream holds any more (no allocation, no page faults).
    std::shared_ptr<sdk::RgbdFrame> frame;
    // With prefetch (docs/architecture.md) this runs in the host's prefetch thread while the
    // frame loop releases older frames: use_count() == 1 means no one else holds the buffer any
    // more; the fence orders our writes after the last reader's release.
    for (auto& p : pool_)
      if (p.use_count() == 1) {
        std::atomic_thread_fence(std::memory_order_acquire);
        frame = p;
        break;
      }
    if (!frame) {
      frame = std::make_shared<sdk::RgbdFrame>();
      if (pool_.size() < kPool) pool_.push_back(frame);
    }
    scene_->render_frame(f, opt_, seed_, *frame);
    if (loop_) retime(*frame, io.index);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    render_ms_.push_back(ms);
    std::size_t pts = 0;
    for (const auto& v : frame->views) pts += v.size();
    points_ += static_cast<double>(pts);
    if (write_) {
      synthetic::write_frame_pcd(dir_, *frame);
      gt_ << synthetic::tum_line(frame->stamp, scene_->object_pose(f)) << "\n";
    }
    io.stamp = frame->stamp;
    io.output<sdk::RgbdFrame>("frame", std::shared_ptr<const sdk::RgbdFrame>(frame));
    for (std::size_t k = 0; k < models_.size(); ++k) {
      sdk::GroundTruth gt;
      gt.index = io.index;
      gt.stamp = frame->stamp;
      gt.valid = true;
      gt.object = models_[k]->name;
      gt.world_from_object = scene_->object_pose(f, k);
      io.output<sdk::GroundTruth>(object_port("groundtruth", k), std::move(gt));
      io.output<sdk::ObjectModel>(object_port("model", k), models_[k]);
    }
    return true;
  }

  void finish(sdk::Report& report) override {
    if (gt_.is_open()) gt_.flush();
    if (!scene_) return;
    report.set("object", model_->name);
    if (models_.size() > 1) {
      std::string all;
      for (const auto& m : models_) all += (all.empty() ? "" : ", ") + m->name;
      report.set("objects", all);
      std::string xy;
      for (std::size_t k = 0; k < scene_->object_count(); ++k) {
        char pair[64];
        std::snprintf(pair, sizeof pair, "%s[%.4f, %.4f]", k ? ", " : "", scene_->offset(k)[0],
                      scene_->offset(k)[1]);
        xy += pair;
      }
      report.set_json("offsets", "[" + xy + "]");
    }
    report.set("cameras", static_cast<double>(scene_->cameras().size()));
    report.set("frames", static_cast<double>(render_ms_.size()));
    if (render_ms_.empty()) return;
    double sum = 0, mx = 0;
    for (double v : render_ms_) sum += v, mx = std::max(mx, v);
    std::vector<double> sorted = render_ms_;
    std::sort(sorted.begin(), sorted.end());
    report.set("render_ms_mean", sum / render_ms_.size());
    report.set("render_ms_median", sorted[sorted.size() / 2]);
    report.set("render_ms_max", mx);
    report.set("points_per_frame_mean", points_ / render_ms_.size());
    if (write_) report.set("written_to", dir_);
  }

 private:
  // The scene frame that pipeline frame `index` shows: itself, or with `loop` the path back and
  // forth (0 1 .. n-1 n-2 .. 1 0 1 ..), so the motion never jumps.
  int scene_frame(int index) const {
    const int n = scene_->frame_count();
    if (!loop_ || n < 2) return loop_ ? 0 : index;
    const int r = index % (2 * (n - 1));
    return r < n ? r : 2 * (n - 1) - r;
  }
  // A looped frame carries the pipeline frame's index and stamp, not the scene frame's.
  void retime(sdk::RgbdFrame& frame, int index) const {
    frame.index = index;
    frame.stamp = scene_->stamp(index);
    for (auto& v : frame.views) v.stamp = frame.stamp;
  }

  // One tracked object's model: `objects` entries are refused as bad configuration (exit 2),
  // naming the key; a bad `object` stays a run-time failure, as it always was.
  static model::Model load_object(const sdk::Config& config, std::string obj, bool listed) {
    model::Model m;
    const std::string key = listed ? "objects" : "object";
    try {
      const bool is_path = obj.find('/') != std::string::npos ||
                           (obj.size() > 5 && obj.compare(obj.size() - 5, 5, ".yaml") == 0);
      if (is_path && obj[0] != '/' && !config.pipeline_dir.empty() && !std::filesystem::exists(obj))
        obj = config.pipeline_dir + "/" + obj;
      m = model::load_model(obj, config.data_path);
    } catch (const model::ModelError& e) {
      if (listed) throw std::invalid_argument(config.name + ": " + key + ": " + e.what());
      throw std::runtime_error(config.name + ": " + e.what());
    }
    if (m.object.primitives.empty())
      throw std::invalid_argument(
          config.name + ": " + key + ": model '" + m.object.name + "' (" + m.source +
          ") has no primitives; the synthetic scene renders primitives only");
    return m;
  }

  // `offsets` as pairs, else the side-by-side layout.
  static std::vector<std::array<double, 2>> object_offsets(
      const sdk::Params& p, const std::vector<model::Model>& models) {
    if (!p.has("offsets")) {
      const auto& ts = p.get_list("table_size");
      return synthetic::side_by_side(models, {ts.at(0), ts.at(1)});
    }
    const auto& v = p.get_list("offsets");
    std::vector<std::array<double, 2>> out;
    for (std::size_t k = 0; k < models.size(); ++k) out.push_back({v.at(2 * k), v.at(2 * k + 1)});
    return out;
  }

  // An object whose path leaves the table would hang beyond its edge.
  static void warn_off_table(const sdk::Config& config, const synthetic::SceneOptions& so,
                             const model::Model& m, const std::array<double, 2>& offset) {
    const double ext = std::max({m.object.half_extent[0], m.object.half_extent[1]});
    const double r = synthetic::object_reach(m);
    const double lo[2] = {synthetic::kPathMinX, synthetic::kPathMinY};
    const double hi[2] = {synthetic::kPathMaxX, synthetic::kPathMaxY};
    bool off = 2 * ext + 0.3 > std::min(so.table_size[0], so.table_size[1]) + 0.5;
    for (int k = 0; k < 2; ++k)
      off = off || offset[k] + lo[k] - r < -0.5 * so.table_size[k] ||
            offset[k] + hi[k] + r > 0.5 * so.table_size[k];
    if (off)
      config.log(sdk::LogLevel::Warn, config.name + ": object '" + m.object.name +
                                          "' is large for the table or its path comes near the "
                                          "edge; it may hang beyond the edge");
  }

  std::string name_, dir_;
  synthetic::RenderOptions opt_;
  std::uint64_t seed_ = 0;
  std::unique_ptr<synthetic::Scene> scene_;
  std::shared_ptr<const sdk::ObjectModel> model_;  // the first object's, models_.front()
  std::vector<std::shared_ptr<const sdk::ObjectModel>> models_;
  bool loop_ = false;
  bool write_ = false;
  std::ofstream gt_;
  std::vector<double> render_ms_;
  // Frames in flight: the one the loop works on, the previous one (delayed edges), the prefetch
  // queue (2 by default) and the one being rendered.
  static constexpr std::size_t kPool = 6;
  std::vector<std::shared_ptr<sdk::RgbdFrame>> pool_;
  double points_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_synthetic", "1.0.0", registry) { registry.add(SyntheticNode::info()); }
