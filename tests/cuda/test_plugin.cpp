// The plugin tpsc_cuda through the framework (real .so, no mocks): registration, one-line
// switching (same parameters as tpsc.filter.particle), either filter with either kind of
// likelihood, and the graceful fallback. Most run on CI without a GPU too: there, configure must
// fail with "no CUDA device", or run on the CPU with `fallback: cpu`; the rest skip.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "fixture.h"
#include "tpsc/framework/host.h"
#include "tpsc/sdk/cuda_likelihood.h"

namespace {

using namespace tpsc;

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry r;
  static bool loaded = false;
  if (!loaded) {
    r.load_directories(fw::PluginRegistry::default_search_path({}));
    loaded = true;
  }
  return r;
}

TEST(CudaPlugin, RegistersTheGpuComponentsWithTheCpuFilterParameters) {
  const auto* gpu = registry().find("tpsc.cuda.filter.particle");
  const auto* cpu = registry().find("tpsc.filter.particle");
  ASSERT_NE(gpu, nullptr) << "tpsc_cuda plugin not found on the plugin path";
  ASSERT_NE(cpu, nullptr) << "tpsc_filter plugin not found on the plugin path";
  EXPECT_EQ(gpu->kind, sdk::ComponentKind::Filter);
  std::set<std::string> kg, kc;
  for (const auto& p : gpu->params) kg.insert(p.key);
  for (const auto& p : cpu->params) kc.insert(p.key);
  for (const auto& k : kc) EXPECT_TRUE(kg.count(k)) << "missing parameter " << k;
  EXPECT_TRUE(kg.count("fallback"));
  for (const auto& p : gpu->params)
    if (p.key == "likelihood") {
      EXPECT_EQ(p.component_kind, "likelihood");  // any model, as the CPU filter's
    }
  ASSERT_EQ(gpu->inputs.size(), cpu->inputs.size());
  for (std::size_t i = 0; i < gpu->inputs.size(); ++i) {
    EXPECT_EQ(gpu->inputs[i].name, cpu->inputs[i].name);
    EXPECT_EQ(gpu->inputs[i].type, cpu->inputs[i].type);
    EXPECT_EQ(gpu->inputs[i].optional, cpu->inputs[i].optional);
  }
  for (const char* t :
       {"tpsc.cuda.likelihood.point", "tpsc.cuda.likelihood.color", "tpsc.cuda.likelihood.fused"}) {
    const auto* l = registry().find(t);
    ASSERT_NE(l, nullptr) << t;
    EXPECT_EQ(l->kind, sdk::ComponentKind::Likelihood) << t;
  }
}

TEST(CudaPlugin, CpuLikelihoodParametersCarryOverUnchanged) {
  // {alpha_c, structure, threads} as written for tpsc.likelihood.fused: accepted by the GPU model.
  auto c = fw::create_component(registry(), "tpsc.cuda.likelihood.fused",
                                "{alpha_c: 0.4, structure: hash, threads: 2, radius: 0.012}");
  auto l = std::dynamic_pointer_cast<sdk::CudaLikelihood>(c);
  ASSERT_TRUE(l);
  EXPECT_DOUBLE_EQ(l->color_weight(), 0.4);
}

TEST(CudaPlugin, WithoutGpuConfigureFailsClearlyElseRunsOnTheGpu) {
  std::string why;
  const bool gpu = cuda::device_available(&why);
  const std::string params = "{particles: 200, likelihood: tpsc.cuda.likelihood.point}";
  if (gpu) {
    EXPECT_NO_THROW(fw::create_component(registry(), "tpsc.cuda.filter.particle", params));
  } else {
    try {
      fw::create_component(registry(), "tpsc.cuda.filter.particle", params);
      FAIL() << "configure must fail without a GPU";
    } catch (const fw::ConfigError& e) {  // exit code 2
      EXPECT_NE(std::string(e.what()).find("no CUDA device"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("fallback: cpu"), std::string::npos) << e.what();
    }
  }
}

// Runs `node` over 8 frames of a box moving on the table, initialized from the ground truth;
// the worst translation error of the estimates [m].
double track_box(sdk::Node& node) {
  auto model = std::make_shared<const sdk::ObjectModel>(test::box_model());
  double worst = 0;
  for (int f = 0; f < 8; ++f) {
    const sdk::Pose pose = test::pose_rpy(0.002 * f, 0.0, 0.1, 0.0, 0.0, 0.5 + 0.01 * f);
    sdk::FrameIO io;
    io.index = f;
    io.stamp = 0.1 * f;
    auto cloud = std::make_shared<const sdk::PointCloud>(test::make_scene(pose, 40, 100, 500, f));
    sdk::GroundTruth gt;
    gt.valid = true;
    gt.world_from_object = pose;
    io.inputs()["cloud"] = {sdk::PortType<sdk::PointCloud>::name, cloud};
    io.inputs()["model"] = {sdk::PortType<sdk::ObjectModel>::name, model};
    io.inputs()["groundtruth"] = {sdk::PortType<sdk::GroundTruth>::name,
                                  std::make_shared<const sdk::GroundTruth>(gt)};
    node.process(io);
    auto it = io.outputs().find("estimate");
    if (it == io.outputs().end()) {
      ADD_FAILURE() << "no estimate at frame " << f;
      return 1.0;
    }
    const auto* e = static_cast<const sdk::Estimate*>(it->second.data.get());
    double d = 0;
    for (int k = 0; k < 3; ++k) d += std::pow(e->world_from_object.t[k] - pose.t[k], 2);
    worst = std::max(worst, std::sqrt(d));
  }
  return worst;
}

std::shared_ptr<sdk::Node> make_node(const std::string& type, const std::string& params) {
  return std::dynamic_pointer_cast<sdk::Node>(fw::create_component(registry(), type, params, 3));
}

std::string report_value(sdk::Node& node, const std::string& key) {
  sdk::Report r;
  node.finish(r);
  for (const auto& [k, v] : r.entries())
    if (k == key) return v;
  return "";
}

TEST(CudaPlugin, FallbackCpuTracksWithOrWithoutGpu) {
  auto node = make_node("tpsc.cuda.filter.particle",
                        "{particles: 300, fallback: cpu, "
                        "likelihood: {type: tpsc.cuda.likelihood.fused, params: {alpha_c: 0.2}}}");
  ASSERT_TRUE(node);
  EXPECT_LT(track_box(*node), 0.01);
  EXPECT_FALSE(report_value(*node, "device").empty());
}

TEST(CudaPlugin, CpuFilterTakesAGpuLikelihoodAndConfiguresWithoutTouchingTheDevice) {
  const std::string params = "{particles: 200, likelihood: tpsc.cuda.likelihood.point}";
  EXPECT_NO_THROW(fw::check_component(registry(), "tpsc.filter.particle", params));
  auto node = make_node("tpsc.filter.particle", params);
  ASSERT_TRUE(node);
  std::string why;
  if (cuda::device_available(&why)) return;  // CpuFilterTracksWithAGpuLikelihood runs it
  // Without a GPU the first frame fails, clearly: the model upload needs the device.
  try {
    track_box(*node);
    FAIL() << "a GPU likelihood must fail without a GPU";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no CUDA device"), std::string::npos) << e.what();
  }
}

TEST(CudaPlugin, CpuFilterTracksWithAGpuLikelihood) {
  TPSC_REQUIRE_GPU();
  auto node = make_node("tpsc.filter.particle",
                        "{particles: 300, likelihood: {type: tpsc.cuda.likelihood.fused, "
                        "params: {alpha_c: 0.2}}}");
  ASSERT_TRUE(node);
  EXPECT_LT(track_box(*node), 0.01);
}

TEST(CudaPlugin, GpuFilterTakesACpuLikelihoodAndWithoutGpuFailsOrFallsBack) {
  const std::string lik = "likelihood: {type: tpsc.likelihood.fused, params: {alpha_c: 0.2}}";
  EXPECT_NO_THROW(fw::check_component(registry(), "tpsc.cuda.filter.particle",
                                      "{particles: 300, " + lik + "}"));
  std::string why;
  if (cuda::device_available(&why)) return;  // GpuFilterTracksWithACpuLikelihoodOnTheHost
  try {
    make_node("tpsc.cuda.filter.particle", "{particles: 300, " + lik + "}");
    FAIL() << "configure must fail without a GPU";
  } catch (const fw::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no CUDA device"), std::string::npos) << e.what();
  }
  // fallback: cpu runs the CPU filter with the CPU likelihood as given.
  auto node =
      make_node("tpsc.cuda.filter.particle", "{particles: 300, fallback: cpu, " + lik + "}");
  ASSERT_TRUE(node);
  EXPECT_LT(track_box(*node), 0.01);
  EXPECT_EQ(report_value(*node, "device").rfind("\"cpu (fallback", 0), 0u);
}

TEST(CudaPlugin, GpuFilterTracksWithACpuLikelihoodOnTheHost) {
  TPSC_REQUIRE_GPU();
  auto node = make_node("tpsc.cuda.filter.particle",
                        "{particles: 300, likelihood: {type: tpsc.likelihood.fused, "
                        "params: {alpha_c: 0.2}}}");
  ASSERT_TRUE(node);
  EXPECT_LT(track_box(*node), 0.01);
  EXPECT_EQ(report_value(*node, "device").find("cpu"), std::string::npos);
  EXPECT_NE(report_value(*node, "point_evaluations"), "0");  // counted on the host
}

TEST(CudaPlugin, FiltersRefuseAHeldComponentThatIsNotALikelihood) {
  for (const char* filter : {"tpsc.filter.particle", "tpsc.cuda.filter.particle"}) {
    try {
      fw::check_component(registry(), filter, "{likelihood: tpsc.pose_detector.primitives}");
      ADD_FAILURE() << filter << " took a pose detector as its likelihood";
    } catch (const fw::ConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("expected a likelihood"), std::string::npos) << m;
      EXPECT_NE(m.find("tpsc.cuda.likelihood.point"), std::string::npos) << m;  // listed
      EXPECT_NE(m.find("tpsc.likelihood.point"), std::string::npos) << m;
    }
  }
}

}  // namespace
