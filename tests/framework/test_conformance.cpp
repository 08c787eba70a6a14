// Every component type that the build's plugins register (the registry `tpsc plugins` lists, no
// fixtures), held to what the host and the other components rely on: the example in its YAML
// reference validates, its defaults configure, and a cloud with no points or only NaN points
// neither crashes it nor comes out as a result (nothing, an empty or non-finite output, a lost
// estimate, D = 1), or it stops with a one-line exception.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/pose_detector.h"

using namespace tpsc;

namespace {

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();
    r->load_directories({TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

std::vector<std::string> types() { return registry().types(); }

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (auto& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

const sdk::ComponentInfo& info_of(const std::string& type) { return *registry().find(type); }

bool has_required(const sdk::ComponentInfo& info) {
  for (const auto& p : info.params)
    if (p.required) return true;
  return false;
}

// CUDA components without a device stop in configure with "no CUDA device": nothing to test.
bool needs_missing_gpu(const std::string& type, const std::exception& e) {
  return type.rfind("tpsc.cuda.", 0) == 0 &&
         std::string(e.what()).find("no CUDA device") != std::string::npos;
}

bool one_line(const std::string& s) { return !s.empty() && s.find('\n') == std::string::npos; }

// The `params` map of a reference example, as flow YAML ("{}" when it has none).
std::string example_params(const sdk::ComponentInfo& info) {
  const YAML::Node doc = YAML::Load(fw::component_example(info));
  const YAML::Node holder = doc.IsSequence() ? doc[0] : doc["<parameter>"];
  if (!holder["params"]) return "{}";
  YAML::Emitter out;
  out << YAML::Flow << holder["params"];
  return out.c_str();
}

// The built-in juice carton, through the real model node.
std::shared_ptr<const sdk::ObjectModel> juice() {
  static std::shared_ptr<const sdk::ObjectModel> m = [] {
    auto node = std::dynamic_pointer_cast<sdk::Node>(
        fw::create_component(registry(), "tpsc.source.model", "{object: juice}"));
    sdk::FrameIO io;
    node->process(io);
    return std::static_pointer_cast<const sdk::ObjectModel>(io.outputs().at("model").data);
  }();
  return m;
}

// n points: none (n = 0), or all NaN in position (with normals and colours).
sdk::PointCloud degenerate_cloud(std::size_t n) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  sdk::PointCloud c;
  c.xyz.assign(3 * n, nan);
  c.normal.assign(3 * n, nan);
  c.rgb.assign(3 * n, 128);
  c.sensor.assign(n, 0);
  c.viewpoints = {{0.f, 0.f, 0.f}};
  return c;
}

template <class T>
void put(sdk::FrameIO& io, const std::string& port, std::shared_ptr<const T> v) {
  io.inputs()[port] = sdk::FrameIO::Packet{sdk::PortType<T>::name, std::move(v)};
}

bool takes_points(const sdk::ComponentInfo& info) {
  for (const auto& in : info.inputs)
    if (in.type == sdk::PortType<sdk::PointCloud>::name ||
        in.type == sdk::PortType<sdk::RgbdFrame>::name)
      return true;
  return false;
}

std::size_t finite_points(const sdk::PointCloud& c) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    n += std::isfinite(c.xyz[3 * i]) && std::isfinite(c.xyz[3 * i + 1]) &&
         std::isfinite(c.xyz[3 * i + 2]);
  return n;
}

// One frame of `node` on a cloud of n degenerate points (every PointCloud input, and the one view
// of an RgbdFrame input), with the juice model on ObjectModel inputs; outputs checked.
void process_degenerate(const std::string& type, sdk::Node& node, std::size_t n) {
  const auto cloud = std::make_shared<const sdk::PointCloud>(degenerate_cloud(n));
  auto frame = std::make_shared<sdk::RgbdFrame>();
  frame->cameras.resize(1);
  frame->cameras[0].name = "cam0";
  frame->views.push_back(*cloud);
  frame->views[0].frame_id = "cam0";
  for (int index = 0; index < 2; ++index) {  // a second frame: state carried over from the first
    sdk::FrameIO io;
    io.index = index;
    io.stamp = index / 30.0;
    for (const auto& in : info_of(type).inputs) {
      if (in.type == sdk::PortType<sdk::PointCloud>::name) put(io, in.name, cloud);
      if (in.type == sdk::PortType<sdk::RgbdFrame>::name)
        put(io, in.name, std::shared_ptr<const sdk::RgbdFrame>(frame));
      if (in.type == sdk::PortType<sdk::ObjectModel>::name) put(io, in.name, juice());
    }
    try {
      node.process(io);
    } catch (const std::exception& e) {
      EXPECT_TRUE(one_line(e.what())) << type << " on " << n << " points: '" << e.what() << "'";
      return;
    }
    for (const auto& [port, packet] : io.outputs()) {
      if (!packet.data) continue;
      if (packet.type == sdk::PortType<sdk::PointCloud>::name) {
        const auto& out = *std::static_pointer_cast<const sdk::PointCloud>(packet.data);
        EXPECT_EQ(finite_points(out), 0u) << type << "." << port << " made points from none";
      } else if (packet.type == sdk::PortType<sdk::Estimate>::name) {
        const auto& e = *std::static_pointer_cast<const sdk::Estimate>(packet.data);
        EXPECT_NE(e.state, sdk::TrackState::Tracking) << type << "." << port << " frame " << index;
      } else if (packet.type == sdk::PortType<sdk::PrimitiveSet>::name) {
        EXPECT_TRUE(std::static_pointer_cast<const sdk::PrimitiveSet>(packet.data)->items.empty())
            << type << "." << port << " found primitives in no points";
      }
    }
  }
}

}  // namespace

class EveryComponent : public ::testing::TestWithParam<std::string> {};

TEST(Conformance, TheBuildRegistersItsComponentsWithoutLoadErrors) {
  EXPECT_TRUE(registry().errors().empty()) << registry().errors().front().reason;
  EXPECT_GE(types().size(), 20u);
}

// The project's types follow one scheme, tpsc[.<backend>].<kind>.<name> (docs/plugin-guide.md,
// "Type names"), and each old name finds its component under the new one.
TEST(Conformance, BuiltInTypeNamesFollowTheKindScheme) {
  for (const auto& type : types()) {
    if (type.rfind("tpsc.", 0) != 0) continue;  // fixtures and third-party examples
    const std::string kind = sdk::to_string(info_of(type).kind);
    std::string rest = type.substr(5);
    for (const char* backend : {"cuda.", "dds."})
      if (rest.rfind(backend, 0) == 0) rest = rest.substr(std::strlen(backend));
    EXPECT_EQ(rest.rfind(kind + ".", 0), 0u) << type << " (kind " << kind << ")";
    const std::string name = rest.substr(std::min(rest.size(), kind.size() + 1));
    EXPECT_FALSE(name.empty()) << type;
    EXPECT_EQ(name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_"), std::string::npos)
        << type;
  }
  for (const char* old : {"tpsc.voxel_grid", "tpsc.particle_filter", "tpsc.sequence"}) {
    const std::string now = fw::PluginRegistry::renamed_type(old);
    ASSERT_FALSE(now.empty()) << old;
    ASSERT_NE(registry().find(old), nullptr) << old;
    EXPECT_EQ(registry().find(old)->type, now);
  }
  EXPECT_TRUE(fw::PluginRegistry::renamed_type("tpsc.likelihood.point").empty());
}

TEST_P(EveryComponent, ItsReferenceExampleValidates) {
  const auto& info = info_of(GetParam());
  const std::string params = example_params(info);
  if (has_required(info)) {
    // "..." stands for the required values: validation names what is missing.
    EXPECT_THROW(fw::check_component(registry(), info.type, "{}"), fw::ConfigError);
    return;
  }
  bool defaults_valid = true;
  try {
    fw::check_component(registry(), info.type, "{}");
  } catch (const fw::ConfigError&) {
    defaults_valid = false;
  }
  if (!defaults_valid) {
    // Defaults that say "give one of these" (a source's path or cameras): the example writes them
    // out, and validation fails on it as on "{}", naming what to give.
    EXPECT_THROW(fw::check_component(registry(), info.type, params), fw::ConfigError) << params;
    return;
  }
  EXPECT_NO_THROW(fw::check_component(registry(), info.type, params)) << params;
}

// What validates configures: a default that cannot run (a source with no data) is rejected by the
// component's check at validate time, never first by configure().
TEST_P(EveryComponent, ItsDefaultsConfigureOrFailValidation) {
  const auto& info = info_of(GetParam());
  if (has_required(info)) GTEST_SKIP() << "has required parameters";
  try {
    fw::check_component(registry(), info.type, "{}");
  } catch (const fw::ConfigError& e) {
    EXPECT_TRUE(one_line(e.what())) << e.what();
    EXPECT_THROW(fw::create_component(registry(), info.type, "{}"), fw::ConfigError);
    return;
  }
  try {
    auto c = fw::create_component(registry(), info.type, "{}");
    ASSERT_TRUE(c);
    sdk::Report report;
    c->finish(report);
  } catch (const std::exception& e) {
    if (needs_missing_gpu(info.type, e)) GTEST_SKIP() << e.what();
    ADD_FAILURE() << info.type << ": " << e.what();
  }
}

TEST_P(EveryComponent, EmptyAndAllNanCloudsGiveNoResultAndNoCrash) {
  const auto& info = info_of(GetParam());
  if (has_required(info)) GTEST_SKIP() << "has required parameters";
  std::shared_ptr<sdk::Component> c;
  try {
    c = fw::create_component(registry(), info.type, "{}");
  } catch (const std::exception& e) {
    GTEST_SKIP() << "does not configure with defaults (ItsDefaultsConfigure): " << e.what();
  }
  ASSERT_TRUE(juice());
  for (std::size_t n : {std::size_t{0}, std::size_t{500}}) {
    const sdk::PointCloud cloud = degenerate_cloud(n);
    if (auto node = std::dynamic_pointer_cast<sdk::Node>(c)) {
      if (!takes_points(info)) GTEST_SKIP() << "takes no points";
      process_degenerate(info.type, *node, n);
    } else if (auto lik = std::dynamic_pointer_cast<sdk::LikelihoodModel>(c)) {
      try {
        lik->set_model(*juice());
      } catch (const std::exception& e) {  // a GPU model (kind Likelihood too) without a GPU
        if (needs_missing_gpu(info.type, e)) GTEST_SKIP() << e.what();
        throw;
      }
      lik->prepare(cloud);
      sdk::ParticleSet particles;
      particles.resize(8);
      for (std::size_t i = 0; i < 8; ++i) {
        particles.t[3 * i] = 0.01f * static_cast<float>(i);
        particles.q[4 * i + 3] = 1.f;
      }
      sdk::LikelihoodModel::Result r;
      lik->evaluate(particles, r);
      ASSERT_EQ(r.distance.size(), 8u);
      for (std::size_t i = 0; i < 8; ++i) {
        EXPECT_FLOAT_EQ(r.distance[i], 1.f) << info.type << ": nothing to match is D = 1";
        EXPECT_TRUE(std::isfinite(r.log_likelihood[i])) << info.type;
      }
    } else if (auto det = std::dynamic_pointer_cast<sdk::PoseDetector>(c)) {
      det->set_model(*juice());
      EXPECT_TRUE(det->detect(cloud, nullptr, 5).empty()) << info.type << " on " << n << " points";
    } else {
      GTEST_SKIP() << "a component kind this suite does not drive";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Registered, EveryComponent, ::testing::ValuesIn(types()), test_name);
