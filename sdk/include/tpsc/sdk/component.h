// Stage interfaces. A pipeline is a graph of Nodes (sources, preprocessors, detectors, constraint
// solvers, filters, sinks) joined by typed ports; a node may also hold Components that are not
// graph nodes (the filter's likelihood model), named by a Component parameter so that swapping
// them is one line of YAML.
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tpsc/sdk/host_services.h"
#include "tpsc/sdk/params.h"
#include "tpsc/sdk/types.h"

namespace tpsc::sdk {

enum class ComponentKind {
  Source,             // produces frames until exhausted (process() returns false)
  Preprocessor,       // cloud in, cloud out
  PrimitiveDetector,  // cloud in, primitives out
  ConstraintSolver,   // primitives + model + previous estimate in, constraint set out
  Filter,             // cloud + model (+ constraints) in, estimate out
  Sink,               // consumes, writes files/metrics; flushed on every exit path
  Likelihood,         // not a node: a likelihood model held by a filter (CPU or GPU)
  PoseDetector,       // not a node: a global pose detector held by a filter (pose_detector.h)
};

inline const char* to_string(ComponentKind k) {
  switch (k) {
    case ComponentKind::Source:
      return "source";
    case ComponentKind::Preprocessor:
      return "preprocessor";
    case ComponentKind::PrimitiveDetector:
      return "primitive_detector";
    case ComponentKind::ConstraintSolver:
      return "constraint_solver";
    case ComponentKind::Filter:
      return "filter";
    case ComponentKind::Sink:
      return "sink";
    case ComponentKind::Likelihood:
      return "likelihood";
    case ComponentKind::PoseDetector:
      return "pose_detector";
  }
  return "?";
}

inline bool is_node_kind(ComponentKind k) {
  return k != ComponentKind::Likelihood && k != ComponentKind::PoseDetector;
}

struct PortSpec {
  std::string name;
  std::string type;       // PortType<T>::name
  bool optional = false;  // inputs: may stay unconnected, and may be empty on a frame
  std::string description;
};
template <class T>
PortSpec port(std::string name, std::string description, bool optional = false) {
  return PortSpec{std::move(name), PortType<T>::name, optional, std::move(description)};
}

// Several tracked objects (docs/multi-object.md): object k's port of a kind is `base` for k = 0
// and `base<k>` after ("model", "model1", ...), for at most kMaxObjects objects, in every plugin
// that serves or reads them (the synthetic source, crop_objects, visible_models).
constexpr std::size_t kMaxObjects = 6;
inline std::string object_port(const char* base, std::size_t k) {
  return k == 0 ? std::string(base) : base + std::to_string(k);
}

enum class LogLevel { Debug, Info, Warn, Error };

class Component;

// What a component gets once, before the first frame.
struct Config {
  std::string name;  // node name in the pipeline (or "<node>.<param>" for a held component)
  Params params;     // validated against the schema, defaults filled in
  std::uint64_t seed = 0;
  std::string out_dir;                 // empty when the run has no --out
  std::string pipeline_dir;            // directory of the pipeline file, for relative paths
  std::vector<std::string> data_path;  // where models and data are looked up, in order
  std::map<std::string, std::shared_ptr<Component>> components;  // Component params, by key
  std::function<void(LogLevel, const std::string&)> log = [](LogLevel, const std::string&) {};
  // What the host owns for the process (host_services.h): clock, memory and thread policy, CUDA
  // context. The host sets it before configure(); it outlives every component.
  HostServices* host = nullptr;

  template <class T>
  std::shared_ptr<T> component(const std::string& key) const {
    auto it = components.find(key);
    if (it == components.end()) throw std::runtime_error("component parameter '" + key + "' unset");
    auto p = std::dynamic_pointer_cast<T>(it->second);
    if (!p) throw std::runtime_error("component parameter '" + key + "' has the wrong interface");
    return p;
  }
};

// Key/value results a component reports at the end of a run; they land in metrics.json under
// nodes.<name>. Keys may be dotted ("rms_mm.x") to nest; values are numbers, strings or raw JSON.
class Report {
 public:
  void set(const std::string& key, double v) { entries_.push_back({key, number(v)}); }
  void set(const std::string& key, const std::string& v) { entries_.push_back({key, quote(v)}); }
  void set_json(const std::string& key, std::string raw_json) {
    entries_.push_back({key, std::move(raw_json)});
  }
  const std::vector<std::pair<std::string, std::string>>& entries() const { return entries_; }

 private:
  static std::string number(double v) {
    if (!(v == v) || v > 1e300 || v < -1e300) return "null";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
  }
  // A JSON string: quotes, backslashes and every control character escaped (a tab or a CR in a
  // value must not make metrics.json invalid).
  static std::string quote(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') {
        o += '\\';
        o += c;
      } else if (static_cast<unsigned char>(c) < 0x20) {
        char esc[8];
        std::snprintf(esc, sizeof esc, "\\u%04x", static_cast<unsigned>(c));
        o += esc;
      } else {
        o += c;
      }
    }
    return o + "\"";
  }
  std::vector<std::pair<std::string, std::string>> entries_;
};

// The ports of one node for one frame. Inputs that carry nothing this frame (an optional port, a
// delayed edge on the first frame, an upstream node that produced nothing) read as null.
class FrameIO {
 public:
  struct Packet {
    std::string type;
    std::shared_ptr<const void> data;
  };
  int index = 0;       // frame number, from 0
  double stamp = 0.0;  // seconds

  template <class T>
  std::shared_ptr<const T> input(const std::string& port) const {
    auto it = inputs_.find(port);
    if (it == inputs_.end() || !it->second.data) return nullptr;
    if (it->second.type != PortType<T>::name)
      throw std::logic_error("input '" + port + "' carries " + it->second.type + ", read as " +
                             PortType<T>::name);
    return std::static_pointer_cast<const T>(it->second.data);
  }
  template <class T>
  void output(const std::string& port, std::shared_ptr<const T> value) {
    outputs_[port] = Packet{PortType<T>::name, std::move(value)};
  }
  template <class T>
  void output(const std::string& port, T value) {
    output<T>(port, std::make_shared<const T>(std::move(value)));
  }

  // Used by the host.
  std::map<std::string, Packet>& inputs() { return inputs_; }
  std::map<std::string, Packet>& outputs() { return outputs_; }

 private:
  std::map<std::string, Packet> inputs_;
  std::map<std::string, Packet> outputs_;
};

class Component {
 public:
  virtual ~Component() = default;
  // Called once with validated parameters; throw std::invalid_argument for bad values the schema
  // could not catch (the host reports it as a configuration error, exit 2) and std::runtime_error
  // for failures (missing files...).
  virtual void configure(const Config& config) { (void)config; }
  // End of run, on every exit path: flush files, report metrics.
  virtual void finish(Report& report) { (void)report; }
};

class Node : public Component {
 public:
  // One frame. A Source returns false when it is exhausted (then nothing it output is used);
  // every other node's return value is ignored.
  virtual bool process(FrameIO& io) = 0;
};

// The likelihood interface (method.md §6), of every filter: the CPU filter and the CUDA filter
// each take any model. prepare() is called once per frame and builds the scene's neighbour
// structure; evaluate() is then called for all particles of that frame, on the host. A model that
// can also evaluate particles in device memory implements sdk::CudaLikelihood
// (cuda_likelihood.h), its device facet; the CUDA filter uses it when present, and otherwise
// evaluates on the host, copying the particles out and the results in.
class LikelihoodModel : public Component {
 public:
  struct Result {
    std::vector<float> log_likelihood;    // -D^2 / sigma, per particle
    std::vector<float> distance;          // D (D_p, D_c or D_f), per particle, in [0, 1]
    std::uint64_t point_evaluations = 0;  // visible model points, summed over particles
  };
  virtual void set_model(const ObjectModel& model) = 0;
  virtual void prepare(const PointCloud& scene) = 0;
  virtual void evaluate(const ParticleSet& particles, Result& out) = 0;
  // The colour weight alpha_c (eq. 6); models without a colour term report 0 and ignore set.
  virtual double color_weight() const { return 0.0; }
  virtual void set_color_weight(double alpha_c) { (void)alpha_c; }
};

struct ComponentInfo {
  std::string type;  // unique, dotted: "tpsc.voxel_grid"
  ComponentKind kind = ComponentKind::Preprocessor;
  std::string description;
  std::vector<ParamSpec> params;
  std::vector<PortSpec> inputs;
  std::vector<PortSpec> outputs;
  std::function<std::unique_ptr<Component>()> factory;
  // Optional: the rules between parameters (min <= max), over the validated values with defaults
  // filled in. The host runs it when it loads a pipeline (`tpsc validate` as `tpsc run`), before
  // anything is configured; it throws ParamError. Keep it free of files and state: configure()
  // still owns everything that needs more than the values.
  std::function<void(const Params&)> check;
};

}  // namespace tpsc::sdk
