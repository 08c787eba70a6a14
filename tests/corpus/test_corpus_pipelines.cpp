// The pipelines `tpsc eval --corpus` adds are copies of shipped ones with one node swapped; these
// tests keep them in step when the originals change.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <string>

namespace {

YAML::Node load(const std::string& name) {
  return YAML::LoadFile(std::string(TPSC_SOURCE_DIR) + "/pipelines/" + name);
}

std::map<std::string, YAML::Node> nodes_by_name(const YAML::Node& pipeline) {
  std::map<std::string, YAML::Node> out;
  const YAML::Node nodes = pipeline["nodes"];
  for (std::size_t i = 0; i < nodes.size(); ++i) out[nodes[i]["name"].as<std::string>()] = nodes[i];
  return out;
}

std::string dump(const YAML::Node& n) {
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

TEST(CorpusPipelines, CudaSequencePipelineIsPcdSequenceWithTheGpuFilterAndLikelihood) {
  const YAML::Node cpu = load("pcd_sequence.yaml"), gpu = load("pcd_sequence_cuda.yaml");
  ASSERT_EQ(cpu["nodes"].size(), gpu["nodes"].size());
  for (std::size_t i = 0; i < cpu["nodes"].size(); ++i) {
    YAML::Node c = YAML::Clone(cpu["nodes"][i]);
    const YAML::Node g = gpu["nodes"][i];
    if (c["name"].as<std::string>() == "filter") {
      EXPECT_EQ(c["type"].as<std::string>(), "tpsc.filter.particle");
      c["type"] = "tpsc.cuda.filter.particle";
      EXPECT_EQ(c["params"]["likelihood"]["type"].as<std::string>(), "tpsc.likelihood.fused");
      c["params"]["likelihood"]["type"] = "tpsc.cuda.likelihood.fused";
    }
    EXPECT_EQ(dump(c), dump(g)) << "node " << i;
  }
  EXPECT_EQ(dump(cpu["connections"]), dump(gpu["connections"]));
  EXPECT_EQ(dump(cpu["seed"]), dump(gpu["seed"]));
}

TEST(CorpusPipelines, PclSyntheticPipelineHasTpscYamlsInputAndPclBaselinesTracker) {
  auto tpsc = nodes_by_name(load("tpsc.yaml"));
  auto base = nodes_by_name(load("pcl_baseline.yaml"));
  const YAML::Node pcl = load("pcl_synthetic.yaml");
  auto mine = nodes_by_name(pcl);
  for (const char* n : {"source", "fuse", "crop", "voxel", "evaluation"})
    EXPECT_EQ(dump(mine[n]), dump(tpsc[n])) << n;
  EXPECT_EQ(dump(mine["filter"]), dump(base["filter"]));
  EXPECT_EQ(mine.size(), 6u);
  EXPECT_EQ(dump(pcl["frames"]), dump(load("tpsc.yaml")["frames"]));
}

}  // namespace
