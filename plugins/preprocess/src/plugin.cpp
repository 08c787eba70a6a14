// Plugin tpsc_preprocess: fuse, crop, voxel grid, normals, MLS as pipeline nodes.
#include "tpsc/sdk/plugin.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/region.h"

namespace {

using tpsc::sdk::ComponentInfo;
using tpsc::sdk::ComponentKind;
using tpsc::sdk::FrameIO;
using tpsc::sdk::ParamSpec;
using tpsc::sdk::PointCloud;
using tpsc::sdk::port;

// Counts points in and out, reported in metrics.
class Counting : public tpsc::sdk::Node {
 public:
  void finish(tpsc::sdk::Report& r) override {
    if (frames_ == 0) return;
    r.set("points_in_mean", static_cast<double>(in_) / frames_);
    r.set("points_out_mean", static_cast<double>(out_) / frames_);
  }

 protected:
  void count(std::size_t in, std::size_t out) {
    ++frames_;
    in_ += in;
    out_ += out;
  }

 private:
  std::uint64_t frames_ = 0, in_ = 0, out_ = 0;
};

// Output clouds of earlier frames that nobody holds any more, reused (their vectors keep their
// capacity): no allocation, zero filling and page faults per frame. A small pool, since with
// the host's prefetch a node may run a few frames ahead of its consumers, in another thread
// (the fence orders our writes after their last reads).
class CloudPool {
 public:
  std::shared_ptr<PointCloud> take() {
    for (auto& b : pool_)
      if (b.use_count() == 1) {
        std::atomic_thread_fence(std::memory_order_acquire);
        return b;
      }
    auto buf = std::make_shared<PointCloud>();
    if (pool_.size() < 6) pool_.push_back(buf);
    return buf;
  }

 private:
  std::vector<std::shared_ptr<PointCloud>> pool_;
};

class Fuse final : public Counting {
 public:
  bool process(FrameIO& io) override {
    auto frame = io.input<tpsc::sdk::RgbdFrame>("frame");
    // The usual case: crop copies what it keeps, so last frame's 6 MB cloud is free again.
    std::shared_ptr<PointCloud> buf = pool_.take();
    PointCloud& out = *buf;
    if (frame) {
      tpsc::pre::fuse(*frame, out);
      std::size_t in = 0;
      for (const auto& v : frame->views) in += v.size();
      count(in, out.size());
    } else {
      out = PointCloud{};
      out.stamp = io.stamp;
    }
    io.output<PointCloud>("cloud", std::shared_ptr<const PointCloud>(std::move(buf)));
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.fuse";
    i.kind = ComponentKind::Preprocessor;
    i.description =
        "fuses the cameras' clouds into one world-frame cloud (per-point sensor, viewpoints)";
    i.inputs = {port<tpsc::sdk::RgbdFrame>("frame", "per-camera clouds and camera poses")};
    i.outputs = {port<PointCloud>("cloud", "world-frame cloud, non-finite points dropped")};
    i.factory = tpsc::sdk::make_component<Fuse>;
    return i;
  }

 private:
  CloudPool pool_;
};

// The model's bounding sphere, computed once per model (the sources hand the same pointer on
// every frame).
class ModelSphere {
 public:
  // `log` hears of each new model's sphere (-v), the size the margins are added to.
  const tpsc::sdk::Sphere& of(
      const std::shared_ptr<const tpsc::sdk::ObjectModel>& model,
      const std::function<void(tpsc::sdk::LogLevel, const std::string&)>& log) {
    if (model != model_) {
      model_ = model;
      sphere_ = tpsc::sdk::bounding_sphere(*model);
      if (log) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "model '%s': bounding sphere centre [%.4f %.4f %.4f], radius %.4f m",
                      model->name.c_str(), sphere_.centre[0], sphere_.centre[1], sphere_.centre[2],
                      sphere_.radius);
        log(tpsc::sdk::LogLevel::Info, text);
      }
    }
    return sphere_;
  }

 private:
  std::shared_ptr<const tpsc::sdk::ObjectModel> model_;
  tpsc::sdk::Sphere sphere_;
};

// Where one object's crop sphere lies on a frame: the model's bounding sphere placed by the
// previous estimate, by the ground truth before the first estimate, or around `center`; the
// rules of tpsc.preprocessor.crop, shared with tpsc.preprocessor.crop_objects.
class ObjectRegion {
 public:
  void configure(const tpsc::sdk::Config& c) {
    if (c.params.has("radius")) radius_ = c.params.get_double("radius");
    margin_ = c.params.get_double("margin");
    start_margin_ = c.params.get_double("start_margin");
    use_groundtruth_ = c.params.get_string("roi_initial") == "groundtruth";
    log_ = c.log;
    if (c.params.has("center")) {
      const auto& v = c.params.get_list("center");
      center_ = tpsc::sdk::Vec3{v.at(0), v.at(1), v.at(2)};
    }
  }

  // The sphere to keep this frame, or none (keep every finite point). Order: estimate (not
  // lost) > ground truth (only before the first estimate) > `center` > none. With a model the
  // model's sphere, unless `radius` is set: then that radius around the pose's origin.
  std::optional<tpsc::sdk::Sphere> next(
      double stamp, const std::shared_ptr<const tpsc::sdk::Estimate>& est,
      std::shared_ptr<const tpsc::sdk::GroundTruth> gt,
      const std::shared_ptr<const tpsc::sdk::ObjectModel>& model) {
    using tpsc::sdk::Sphere;
    // The ground truth stands in for the estimate only until the first estimate arrives (frame 0
    // of a delayed feedback edge); after that a lost track never falls back to it.
    if (est) seen_estimate_ = true;
    if (!use_groundtruth_) gt.reset();
    const bool lost = !est || est->state == tpsc::sdk::TrackState::Lost;
    std::optional<Sphere> s;
    if (model && !radius_) {
      const Sphere& ms = model_sphere_.of(model, log_);
      const double start = margin_ + start_margin_;
      if (!lost)
        s = tpsc::sdk::predicted_region(ms, *est, stamp, margin_);
      else if (!seen_estimate_ && gt && gt->valid)
        s = tpsc::sdk::placed_region(ms, gt->world_from_object, start);
      else if (center_)
        s = Sphere{*center_, ms.radius + start};
    } else {
      const double r = radius_.value_or(kDefaultRadius);
      if (!lost)
        s = Sphere{est->world_from_object.t, r};
      else if (!seen_estimate_ && gt && gt->valid)
        s = Sphere{gt->world_from_object.t, r};
      else if (center_)
        s = Sphere{*center_, r};
    }
    return s;
  }

  static constexpr double kDefaultRadius = 0.25;

 private:
  std::optional<double> radius_;
  double margin_ = 0.02, start_margin_ = 0.02;
  std::optional<tpsc::sdk::Vec3> center_;
  bool seen_estimate_ = false;   // an estimate input was present on some earlier or this frame
  bool use_groundtruth_ = true;  // roi_initial: groundtruth
  ModelSphere model_sphere_;
  std::function<void(tpsc::sdk::LogLevel, const std::string&)> log_;
};

// The parameters of a crop region (crop and crop_objects alike).
std::vector<ParamSpec> region_params() {
  return {ParamSpec::real("radius", ObjectRegion::kDefaultRadius,
                          "crop sphere radius [m] around the pose's origin; set, it wins over the "
                          "model's sphere (the model is then not used); unset and no model: 0.25")
              .range(1e-3, 100.0)
              .no_default(),
          ParamSpec::real("margin", 0.02,
                          "with `model`: added to the model's bounding radius (and the filter's "
                          "search radius) [m]")
              .range(0.0, 10.0),
          ParamSpec::real("start_margin", 0.02,
                          "with `model`: added to margin while there is no estimate (ground truth "
                          "or `center`) [m]")
              .range(0.0, 10.0),
          ParamSpec::list("center", {},
                          "crop centre [m] while no usable estimate (none yet, or lost) "
                          "nor ground truth is available (unset: pass everything through)")
              .size(3)
              .no_default(),
          ParamSpec::string("roi_initial", "groundtruth",
                            "before the first estimate: 'groundtruth' = around the ground truth "
                            "when connected and valid, 'whole' = never look at it (a filter that "
                            "starts from its detector, init: detect)")
              .one_of({"groundtruth", "whole"})};
}

// Outputs `in` itself when every point is kept, else the kept points into a pooled buffer.
void output_kept(FrameIO& io, const std::shared_ptr<const PointCloud>& in,
                 const std::vector<std::uint32_t>& keep, std::size_t m, CloudPool& pool) {
  if (m == in->size()) {  // nothing to drop (the source read only the sphere): no copy
    io.output<PointCloud>("cloud", in);
    return;
  }
  std::shared_ptr<PointCloud> buf = pool.take();
  tpsc::pre::gather_points(*in, keep.data(), m, *buf);
  io.output<PointCloud>("cloud", std::shared_ptr<const PointCloud>(std::move(buf)));
}

class Crop final : public Counting {
 public:
  void configure(const tpsc::sdk::Config& c) override { region_.configure(c); }
  bool process(FrameIO& io) override {
    auto in = io.input<PointCloud>("cloud");
    const auto where = region_.next(io.stamp, io.input<tpsc::sdk::Estimate>("estimate"),
                                    io.input<tpsc::sdk::GroundTruth>("groundtruth"),
                                    io.input<tpsc::sdk::ObjectModel>("model"));
    if (in) {
      float c[3];
      if (where)
        for (int k = 0; k < 3; ++k) c[k] = static_cast<float>(where->centre[k]);
      const float r = where ? static_cast<float>(where->radius) : 0.0f;
      const std::size_t m = tpsc::pre::crop_indices(*in, where ? c : nullptr, r, keep_);
      count(in->size(), m);
      output_kept(io, in, keep_, m, pool_);
    } else {
      io.output<PointCloud>("cloud", PointCloud{});
    }
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.crop";
    i.kind = ComponentKind::Preprocessor;
    i.description =
        "keeps the finite points within a sphere around the predicted object: with `model`, the "
        "model's bounding sphere placed by the previous estimate (unless lost) and moved on by "
        "its motion, radius = bounding radius + margin + the filter's search radius; without, "
        "`radius` around the estimate's origin. Before the first estimate (frame 0) the ground "
        "truth's pose if `groundtruth` is connected and valid (with a model: + start_margin); "
        "else `center`; else everything. An explicit `radius` wins over the model";
    i.params = region_params();
    i.inputs = {
        port<PointCloud>("cloud", "world-frame cloud"),
        port<tpsc::sdk::Estimate>("estimate", "previous frame's estimate (connect with delay: 1)",
                                  true),
        port<tpsc::sdk::GroundTruth>(
            "groundtruth",
            "ground truth (world_from_object): the crop centre until the first estimate "
            "has arrived, for filters started from it (init: groundtruth); never used "
            "after that, not even while the track is lost",
            true),
        port<tpsc::sdk::ObjectModel>(
            "model", "the tracked object: the region is its bounding sphere + margin", true)};
    i.outputs = {port<PointCloud>("cloud", "cropped cloud")};
    i.factory = tpsc::sdk::make_component<Crop>;
    return i;
  }

 private:
  ObjectRegion region_;
  CloudPool pool_;
  std::vector<std::uint32_t> keep_;  // crop_sphere's index buffer, reused
};

// The union of several objects' crop regions, one pass over the cloud: the shared crop of a
// multi-object pipeline (docs/multi-object.md), so that voxel grid and normals run once on what
// any object may need. Object k's inputs are estimate/groundtruth/model for k = 0 and
// estimate<k>/groundtruth<k>/model<k> after, the ports of tpsc.source.synthetic.
class CropObjects final : public Counting {
 public:
  static constexpr std::size_t kSlots = tpsc::sdk::kMaxObjects;

  void configure(const tpsc::sdk::Config& c) override {
    for (auto& r : regions_) r.configure(c);
  }
  bool process(FrameIO& io) override {
    auto in = io.input<PointCloud>("cloud");
    bool whole = false, any = false;
    spheres_.clear();
    for (std::size_t k = 0; k < kSlots; ++k) {
      auto est = io.input<tpsc::sdk::Estimate>(tpsc::sdk::object_port("estimate", k));
      auto gt = io.input<tpsc::sdk::GroundTruth>(tpsc::sdk::object_port("groundtruth", k));
      auto model = io.input<tpsc::sdk::ObjectModel>(tpsc::sdk::object_port("model", k));
      if (!est && !gt && !model) continue;  // an object slot nothing feeds
      any = true;
      const auto where = regions_[k].next(io.stamp, est, gt, model);
      if (!where) {
        whole = true;  // this object may be anywhere: keep everything, as crop does
        continue;
      }
      tpsc::pre::CropSphere s;
      for (int j = 0; j < 3; ++j) s.centre[j] = static_cast<float>(where->centre[j]);
      s.radius = static_cast<float>(where->radius);
      spheres_.push_back(s);
    }
    if (!in) {
      io.output<PointCloud>("cloud", PointCloud{});
      return true;
    }
    const std::size_t m = whole || !any ? tpsc::pre::crop_indices(*in, nullptr, 0.0f, keep_)
                                        : tpsc::pre::crop_indices_any(*in, spheres_, keep_);
    count(in->size(), m);
    output_kept(io, in, keep_, m, pool_);
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.crop_objects";
    i.kind = ComponentKind::Preprocessor;
    i.description =
        "keeps the finite points within any of up to 6 objects' crop spheres (each placed as "
        "tpsc.preprocessor.crop places its one, same parameters for all), in one pass: the "
        "shared crop before voxel grid and normals when several objects are tracked. Object k "
        "reads estimate/groundtruth/model (k = 0) and estimate<k>/groundtruth<k>/model<k>; an "
        "object with no input connected is ignored, one whose region is unknown keeps everything";
    i.params = region_params();
    i.inputs = {port<PointCloud>("cloud", "world-frame cloud")};
    for (std::size_t k = 0; k < kSlots; ++k) {
      const std::string n = "object " + std::to_string(k);
      i.inputs.push_back(port<tpsc::sdk::Estimate>(tpsc::sdk::object_port("estimate", k),
                                                   n + ": previous frame's estimate (delay: 1)",
                                                   true));
      i.inputs.push_back(
          port<tpsc::sdk::GroundTruth>(tpsc::sdk::object_port("groundtruth", k),
                                       n + ": ground truth, until its first estimate", true));
      i.inputs.push_back(port<tpsc::sdk::ObjectModel>(
          tpsc::sdk::object_port("model", k), n + ": the model, for its bounding sphere", true));
    }
    i.outputs = {port<PointCloud>("cloud", "the points of all objects' regions")};
    i.factory = tpsc::sdk::make_component<CropObjects>;
    return i;
  }

 private:
  ObjectRegion regions_[kSlots];
  std::vector<tpsc::pre::CropSphere> spheres_;
  CloudPool pool_;
  std::vector<std::uint32_t> keep_;
};

// Per object, its model without the surface points that the other objects' estimates hide from
// every camera facing them (docs/multi-object.md, "Mutual occlusion"): fed to each object's
// filter, the likelihood no longer expects to see what stands behind a neighbour. Slot k reads
// model/estimate (k = 0) and model<k>/estimate<k>, and outputs model (k = 0) or model<k>.
class VisibleModels final : public tpsc::sdk::Node {
 public:
  static constexpr std::size_t kSlots = CropObjects::kSlots;
  using Model = tpsc::sdk::ObjectModel;

  void configure(const tpsc::sdk::Config& c) override { margin_ = c.params.get_double("margin"); }
  bool process(FrameIO& io) override {
    auto cloud = io.input<PointCloud>("cloud");
    const std::vector<std::array<float, 3>> none;
    const auto& views = cloud ? cloud->viewpoints : none;
    std::shared_ptr<const Model> models[kSlots];
    std::shared_ptr<const tpsc::sdk::Estimate> est[kSlots];
    for (std::size_t k = 0; k < kSlots; ++k) {
      models[k] = io.input<Model>(tpsc::sdk::object_port("model", k));
      est[k] = io.input<tpsc::sdk::Estimate>(tpsc::sdk::object_port("estimate", k));
      if (est[k] && est[k]->state == tpsc::sdk::TrackState::Lost) est[k].reset();
    }
    for (std::size_t k = 0; k < kSlots; ++k) {
      if (!models[k]) continue;
      std::vector<std::pair<tpsc::pre::OccluderBox, tpsc::sdk::Pose>> others;
      for (std::size_t j = 0; j < kSlots; ++j)
        if (j != k && models[j] && est[j])
          others.push_back({slots_[j].box(models[j], margin_), est[j]->world_from_object});
      io.output<Model>(tpsc::sdk::object_port("model", k),
                       slots_[k].visible(models[k], est[k], views, others));
    }
    return true;
  }
  void finish(tpsc::sdk::Report& r) override {
    for (std::size_t k = 0; k < kSlots; ++k) {
      if (slots_[k].frames == 0) continue;
      const std::string key = tpsc::sdk::object_port("model", k);
      r.set(key + ".hidden_points_mean", slots_[k].hidden_sum / slots_[k].frames);
      r.set(key + ".frames_with_hidden", static_cast<double>(slots_[k].frames_hidden));
    }
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.visible_models";
    i.kind = ComponentKind::Preprocessor;
    i.description =
        "mutual occlusion of up to 6 tracked objects: per object, its model without the surface "
        "points that the other objects (boxes around their models, at their previous estimates) "
        "hide from every camera facing them; feed it to the object's filter, so that the "
        "likelihood does not expect what a neighbour hides. Slot k: model/estimate (k = 0), "
        "model<k>/estimate<k>; the unchanged model when nothing is hidden or an estimate is "
        "missing";
    i.params = {ParamSpec::real("margin", 0.005,
                                "grown on every side of the other objects' boxes [m] (their "
                                "estimates are a little off)")
                    .range(0.0, 0.2)};
    i.inputs = {port<PointCloud>("cloud", "the scene, for its viewpoints (the cameras)", true)};
    for (std::size_t k = 0; k < kSlots; ++k) {
      const std::string n = "object " + std::to_string(k);
      i.inputs.push_back(port<tpsc::sdk::ObjectModel>(tpsc::sdk::object_port("model", k),
                                                      n + ": its model", true));
      i.inputs.push_back(port<tpsc::sdk::Estimate>(tpsc::sdk::object_port("estimate", k),
                                                   n + ": previous frame's estimate (delay: 1)",
                                                   true));
      i.outputs.push_back(port<tpsc::sdk::ObjectModel>(
          tpsc::sdk::object_port("model", k), n + ": its model without what the others hide"));
    }
    i.factory = tpsc::sdk::make_component<VisibleModels>;
    return i;
  }

 private:
  struct Slot {
    std::shared_ptr<const Model> source, last;  // the model in, and the last model out
    std::vector<std::uint8_t> hidden, last_hidden;
    const Model* boxed = nullptr;
    tpsc::pre::OccluderBox occluder;
    double hidden_sum = 0;
    std::size_t frames = 0, frames_hidden = 0;

    const tpsc::pre::OccluderBox& box(const std::shared_ptr<const Model>& m, double margin) {
      if (m.get() != boxed) {
        boxed = m.get();
        occluder = tpsc::pre::occluder_box(*m, margin);
      }
      return occluder;
    }
    // The model, or a copy without its hidden points; the previous output again when the same
    // points are hidden (the filter then keeps its likelihood's model as it is).
    std::shared_ptr<const Model> visible(
        const std::shared_ptr<const Model>& m, const std::shared_ptr<const tpsc::sdk::Estimate>& e,
        const std::vector<std::array<float, 3>>& views,
        const std::vector<std::pair<tpsc::pre::OccluderBox, tpsc::sdk::Pose>>& others) {
      ++frames;
      std::size_t n = 0;
      if (e && !others.empty())
        n = tpsc::pre::hidden_points(*m, e->world_from_object, views, others, hidden);
      hidden_sum += static_cast<double>(n);
      if (n == 0 || n == m->surface.size()) {  // nothing hidden, or all: the whole model
        source = last = m;
        last_hidden.clear();
        return m;
      }
      ++frames_hidden;
      if (m == source && hidden == last_hidden && last) return last;
      auto out = std::make_shared<Model>(*m);
      tpsc::sdk::PointCloud& s = out->surface;
      std::vector<std::uint32_t> keep;
      for (std::size_t i = 0; i < hidden.size(); ++i)
        if (!hidden[i]) keep.push_back(static_cast<std::uint32_t>(i));
      tpsc::pre::gather_points(m->surface, keep.data(), keep.size(), s);
      source = m;
      last = out;
      last_hidden = hidden;
      return out;
    }
  };
  double margin_ = 0.005;
  Slot slots_[kSlots];
};

class Voxel final : public Counting {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    leaf_ = static_cast<float>(c.params.get_double("leaf"));
    pcl_ = c.params.get_string("method") == "pcl";
  }
  bool process(FrameIO& io) override {
    auto in = io.input<PointCloud>("cloud");
    PointCloud out;
    if (in) {
      if (pcl_)
        tpsc::pre::voxel_grid_pcl(*in, leaf_, out);
      else
        tpsc::pre::voxel_grid(*in, leaf_, out, ws_);
      count(in->size(), out.size());
    }
    io.output<PointCloud>("cloud", std::move(out));
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.voxel_grid";
    i.kind = ComponentKind::Preprocessor;
    i.description = "voxel-grid downsampling: the mean point (xyz, rgb, normal) per voxel";
    i.params = {ParamSpec::real("leaf", 0.005, "leaf size [m]").range(1e-4, 1.0),
                ParamSpec::string("method", "hash",
                                  "hash (own grid: dense over the bounding box, hashed where that "
                                  "is sparse; keeps the first point's sensor) | pcl "
                                  "(pcl::VoxelGrid)")
                    .one_of({"hash", "pcl"})};
    i.inputs = {port<PointCloud>("cloud", "cloud")};
    i.outputs = {port<PointCloud>("cloud", "downsampled cloud")};
    i.factory = tpsc::sdk::make_component<Voxel>;
    return i;
  }

 private:
  float leaf_ = 0.005f;
  bool pcl_ = false;
  tpsc::pre::VoxelWorkspace ws_;  // reused every frame
};

class Normals final : public Counting {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    opt_.radius = static_cast<float>(c.params.get_double("radius"));
    opt_.k = static_cast<int>(c.params.get_int("k"));
    opt_.min_neighbours = static_cast<int>(c.params.get_int("min_neighbours"));
    opt_.threads = static_cast<int>(c.params.get_int("threads"));
    pcl_ = c.params.get_string("method") == "pcl";
  }
  bool process(FrameIO& io) override {
    auto in = io.input<PointCloud>("cloud");
    PointCloud out;
    if (in) {
      out = *in;
      if (pcl_)
        tpsc::pre::normals_pcl(out, opt_);
      else
        tpsc::pre::normals_grid(out, opt_);
      count(in->size(), out.size());
    }
    io.output<PointCloud>("cloud", std::move(out));
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.normals";
    i.kind = ComponentKind::Preprocessor;
    i.description =
        "normals by PCA of the neighbourhood, oriented towards the sensor that saw each point; "
        "points without enough neighbours are dropped";
    i.params = {
        ParamSpec::real("radius", 0.015, "neighbourhood radius [m]").range(1e-4, 1.0),
        ParamSpec::integer("k", 0, "> 0: use the k nearest within radius").range(0, 1000),
        ParamSpec::integer("min_neighbours", 3, "fewer neighbours: point dropped").range(3, 1000),
        ParamSpec::integer("threads", 0, "OpenMP threads (0 = all)").range(0, 1024),
        ParamSpec::string("method", "grid",
                          "grid (own uniform grid + closed-form 3x3 eigen) | pcl "
                          "(pcl::NormalEstimationOMP, kd-tree)")
            .one_of({"grid", "pcl"})};
    i.inputs = {port<PointCloud>("cloud", "cloud with sensor indices and viewpoints")};
    i.outputs = {port<PointCloud>("cloud", "cloud with normals")};
    i.factory = tpsc::sdk::make_component<Normals>;
    return i;
  }

 private:
  tpsc::pre::NormalOptions opt_;
  bool pcl_ = false;
};

class Mls final : public Counting {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    radius_ = static_cast<float>(c.params.get_double("radius"));
    order_ = static_cast<int>(c.params.get_int("order"));
  }
  bool process(FrameIO& io) override {
    auto in = io.input<PointCloud>("cloud");
    PointCloud out;
    if (in) {
      tpsc::pre::mls(*in, radius_, order_, out);
      count(in->size(), out.size());
    }
    io.output<PointCloud>("cloud", std::move(out));
    return true;
  }
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.preprocessor.mls";
    i.kind = ComponentKind::Preprocessor;
    i.description = "moving-least-squares smoothing (pcl::MovingLeastSquares) with normals";
    i.params = {ParamSpec::real("radius", 0.02, "search radius [m]").range(1e-4, 1.0),
                ParamSpec::integer("order", 2, "polynomial order").range(0, 5)};
    i.inputs = {port<PointCloud>("cloud", "cloud")};
    i.outputs = {port<PointCloud>("cloud", "smoothed cloud with normals")};
    i.factory = tpsc::sdk::make_component<Mls>;
    return i;
  }

 private:
  float radius_ = 0.02f;
  int order_ = 2;
};

}  // namespace

TPSC_PLUGIN("tpsc_preprocess", "1.0.0", registry) {
  registry.add(Fuse::info());
  registry.add(Crop::info());
  registry.add(CropObjects::info());
  registry.add(VisibleModels::info());
  registry.add(Voxel::info());
  registry.add(Normals::info());
  registry.add(Mls::info());
}
