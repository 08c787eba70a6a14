// Parameter schema validation, did-you-mean, component parameters, pipeline loading errors.
#include <gtest/gtest.h>

#include "internal.h"
#include "test_util.h"

using tpsc::fw::ConfigError;
using tpsc::test::registry;
using tpsc::test::write_file;

namespace {

std::string config_error(const std::string& type, const std::string& params) {
  try {
    tpsc::fw::create_component(registry(), type, params);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string load_error(const std::string& name, const std::string& yaml,
                       std::vector<std::string> overrides = {}) {
  const std::string path = write_file(name, yaml);
  tpsc::fw::RunOptions opt;
  opt.overrides = std::move(overrides);
  try {
    tpsc::fw::Pipeline::load(path, registry(), opt);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

const char* kGood = R"(nodes:
  - name: source
    type: fixture.counter
    params: {frames: 3}
  - name: filter
    type: fixture.filter
    params:
      likelihood: {type: fixture.likelihood, params: {alpha_c: 0.25}}
connections:
  - {from: source.cloud, to: filter.cloud}
)";

}  // namespace

TEST(EditDistance, SuggestsTheClosestCandidateOnly) {
  using tpsc::fw::detail::closest;
  EXPECT_EQ(tpsc::fw::detail::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(closest("partcles", {"particles", "sigma", "seed"}), "particles");
  EXPECT_EQ(closest("voxel_grid", {"tpsc.preprocessor.voxel_grid", "tpsc.preprocessor.crop"}), "tpsc.preprocessor.voxel_grid");
  EXPECT_EQ(closest("zzzzzz", {"particles", "sigma"}), "");
  EXPECT_EQ(closest("c", {"a", "b"}), "");  // short names: no wild guesses
  EXPECT_EQ(closest("alpha", {"alpha_c", "beta"}), "alpha_c");
}

TEST(Schema, DefaultsAreFilledAndGivenValuesKept) {
  auto c = tpsc::fw::create_component(registry(), "tpsc.source.test_cloud", "{points: 12}");
  ASSERT_NE(c, nullptr);
  auto* src = dynamic_cast<tpsc::sdk::Node*>(c.get());
  ASSERT_NE(src, nullptr);
  tpsc::sdk::FrameIO io;
  EXPECT_TRUE(src->process(io));
  auto cloud = io.outputs().at("cloud");
  EXPECT_EQ(static_cast<const tpsc::sdk::PointCloud*>(cloud.data.get())->size(), 12u);
}

TEST(Schema, WrongValueTypeNamesParameterAndExpectedType) {
  const auto e = config_error("tpsc.source.test_cloud", "{points: many}");
  EXPECT_NE(e.find("parameter 'points' expects int, got 'many'"), std::string::npos) << e;
  EXPECT_NE(config_error("tpsc.source.test_cloud", "{points: 1.5}").find("expects int"),
            std::string::npos);
  EXPECT_NE(config_error("tpsc.sink.cloud_writer", "{binary: maybe}").find("expects bool"),
            std::string::npos);
  EXPECT_NE(config_error("tpsc.source.test_cloud", "{radius: [1]}").find("expects a number, got a list"),
            std::string::npos);
}

TEST(Schema, OutOfRangeReportsTheRange) {
  const auto e = config_error("tpsc.source.test_cloud", "{clutter: 1.5}");
  EXPECT_NE(e.find("parameter 'clutter' 1.5 is out of range [0, 1]"), std::string::npos) << e;
  EXPECT_NE(config_error("tpsc.source.test_cloud", "{points: 0}").find("out of range"), std::string::npos);
  EXPECT_NE(config_error("fixture.counter", "{frames: -1}").find(">= 0"), std::string::npos);
}

TEST(Schema, ChoicesAreEnforcedWithSuggestion) {
  const auto e = config_error("fixture.fail", "{fail_frame: 1, fail_in: proces}");
  EXPECT_NE(e.find("must be one of none, process, configure, finish, invalid"), std::string::npos)
      << e;
  EXPECT_NE(e.find("did you mean 'process'?"), std::string::npos) << e;
}

TEST(Schema, ListSizeAndElementsAreChecked) {
  EXPECT_NE(config_error("tpsc.preprocessor.passthrough", "{min: [0, 0]}").find("expects 3 numbers, got 2"),
            std::string::npos);
  EXPECT_NE(config_error("tpsc.preprocessor.passthrough", "{min: [0, x, 0]}").find("element 1"),
            std::string::npos);
  EXPECT_NE(config_error("tpsc.preprocessor.passthrough", "{min: 3}").find("expects a list of numbers"),
            std::string::npos);
}

TEST(Schema, MissingRequiredParameterIsAnError) {
  const auto e = config_error("fixture.fail", "{}");
  EXPECT_NE(e.find("missing required parameter 'fail_frame'"), std::string::npos) << e;
}

TEST(Schema, UnknownParameterSuggestsAndListsKnownKeys) {
  const auto e = config_error("tpsc.source.test_cloud", "{pionts: 3}");
  EXPECT_NE(e.find("unknown parameter 'pionts' (did you mean 'points'?)"), std::string::npos) << e;
  EXPECT_NE(e.find("known: frames, points, radius, clutter"), std::string::npos) << e;
}

TEST(Schema, UnknownTypeSuggestsAndPointsToPluginsCommand) {
  const auto e = config_error("tpsc.test_clod", "{}");
  EXPECT_NE(e.find("did you mean 'tpsc.source.test_cloud'?"), std::string::npos) << e;
  EXPECT_NE(e.find("tpsc plugins"), std::string::npos) << e;
}

TEST(Schema, InvalidArgumentFromConfigureIsAConfigError) {
  const auto e = config_error("tpsc.preprocessor.passthrough", "{min: [2, 0, 0], max: [1, 1, 1]}");
  EXPECT_NE(e.find("min[0]"), std::string::npos) << e;
  EXPECT_THROW(
      tpsc::fw::create_component(registry(), "fixture.fail", "{fail_frame: 0, fail_in: configure}"),
      tpsc::fw::RuntimeError);
}

TEST(Schema, ComponentParameterAcceptsTypeNameOrMap) {
  auto a =
      tpsc::fw::create_component(registry(), "fixture.filter", "{likelihood: fixture.likelihood}");
  auto b = tpsc::fw::create_component(
      registry(), "fixture.filter",
      "{likelihood: {type: fixture.likelihood, params: {alpha_c: 0.5}}}");
  EXPECT_NE(a, nullptr);
  EXPECT_NE(b, nullptr);
  const auto e = config_error("fixture.filter",
                              "{likelihood: {type: fixture.likelihood, params: {alpha: 0.5}}}");
  EXPECT_NE(e.find("component 'fixture.filter.likelihood' (fixture.likelihood): unknown parameter "
                   "'alpha' (did you mean 'alpha_c'?)"),
            std::string::npos)
      << e;
  EXPECT_NE(config_error("fixture.filter", "{likelihood: {type: fixture.likelihood, param: {}}}")
                .find("did you mean 'params'?"),
            std::string::npos);
}

TEST(Schema, ComponentParameterChecksTheComponentKind) {
  const auto e = config_error("fixture.filter", "{likelihood: tpsc.preprocessor.passthrough}");
  EXPECT_NE(e.find("'tpsc.preprocessor.passthrough' is a preprocessor component, expected a likelihood"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("fixture.likelihood"), std::string::npos) << e;  // lists what fits
}

TEST(PipelineLoad, GoodPipelineLoadsInTopologicalOrder) {
  const std::string path = write_file("order.yaml", R"(nodes:
  - {name: rec, type: fixture.recorder}
  - {name: mid, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: src, type: fixture.counter}
connections:
  - {from: mid.cloud, to: rec.a}
  - {from: src.cloud, to: mid.cloud}
)");
  auto p = tpsc::fw::Pipeline::load(path, registry());
  EXPECT_EQ(p.node_names(), (std::vector<std::string>{"src", "mid", "rec"}));
  EXPECT_EQ(p.connection_count(), 2u);
}

TEST(PipelineLoad, ErrorsCarryFileLineAndColumn) {
  const auto e = load_error("unknown_param.yaml", R"(nodes:
  - name: source
    type: fixture.counter
    params: {frames: 3, framse: 4}
)");
  EXPECT_NE(e.find("unknown_param.yaml:4:25: node 'source' (fixture.counter): unknown parameter "
                   "'framse' (did you mean 'frames'?)"),
            std::string::npos)
      << e;
}

TEST(PipelineLoad, OverridesAreValidatedLikeTheFile) {
  EXPECT_EQ(load_error("good1.yaml", kGood, {"source.frames=7"}), "");
  const auto e = load_error("good2.yaml", kGood, {"source.frames=seven"});
  EXPECT_EQ(e.rfind("--set 'source.frames=seven': ", 0), 0u) << e;
  EXPECT_NE(e.find("expects int"), std::string::npos) << e;
  EXPECT_NE(load_error("good3.yaml", kGood, {"source.frame=1"}).find("did you mean 'frames'?"),
            std::string::npos);
  EXPECT_NE(load_error("good4.yaml", kGood, {"sourc.frames=1"}).find("did you mean 'source'?"),
            std::string::npos);
  EXPECT_NE(load_error("good5.yaml", kGood, {"source.frames"}).find("expected node.param=value"),
            std::string::npos);
}

TEST(PipelineLoad, NestedComponentOverride) {
  EXPECT_EQ(load_error("nested1.yaml", kGood, {"filter.likelihood.alpha_c=0.5"}), "");
  const auto e = load_error("nested2.yaml", kGood, {"filter.likelihood.alpha_c=2"});
  EXPECT_NE(e.find("--set 'filter.likelihood.alpha_c=2'"), std::string::npos) << e;
  EXPECT_NE(e.find("out of range [0, 1]"), std::string::npos) << e;
  EXPECT_NE(load_error("nested3.yaml", kGood, {"source.frames.x=1"}).find("not a component"),
            std::string::npos);
  EXPECT_NE(load_error("nested4.yaml", kGood, {"filter.likelihood=tpsc.preprocessor.passthrough"})
                .find("expected a likelihood"),
            std::string::npos);
}

TEST(PipelineLoad, NoSourceAndNoFrameLimitIsAnError) {
  const auto e = load_error("nosource.yaml", R"(nodes:
  - {name: p, type: fixture.fail, params: {fail_frame: 0}}
)");
  EXPECT_NE(e.find("required input 'cloud'"), std::string::npos) << e;
}

namespace {

// fixture.counter's `tags` (a StringList) as the schema resolves it from a YAML params map.
std::vector<std::string> resolved_tags(const std::string& params_yaml) {
  tpsc::fw::detail::RawSpec spec;
  spec.type = "fixture.counter";
  tpsc::fw::detail::parse_params_map(YAML::Load(params_yaml), "tags.yaml", spec);
  return tpsc::fw::detail::resolve(registry(), spec, "source", "", true)
      ->params.get_strings("tags");
}

const char* kTagsPipeline = R"(nodes:
  - name: source
    type: fixture.counter
    params:
      tags: [a, 3]
)";

}  // namespace

TEST(StringList, YamlListsAndTheDefaultResolve) {
  EXPECT_EQ(resolved_tags("{tags: [/cam0/points, /cam1/points]}"),
            (std::vector<std::string>{"/cam0/points", "/cam1/points"}));
  EXPECT_EQ(resolved_tags("{tags: [a, 'b, c', 3]}"), (std::vector<std::string>{"a", "b, c", "3"}));
  EXPECT_EQ(resolved_tags("{tags: []}"), std::vector<std::string>{});
  EXPECT_EQ(resolved_tags("{frames: 2}"), (std::vector<std::string>{"x", "a b"}));
}

TEST(StringList, FormattedAsAFlowListThatReadsBack) {
  using tpsc::fw::detail::format_value;
  const std::vector<std::string> v{"a", "b c", "", "x,y"};
  EXPECT_EQ(format_value(v), "[a, 'b c', '', 'x,y']");
  EXPECT_EQ(resolved_tags("{tags: " + format_value(v) + "}"), v);
}

TEST(StringList, BadValuesNameFileLineAndKey) {
  auto e = load_error("tags_scalar.yaml", R"(nodes:
  - name: source
    type: fixture.counter
    params: {tags: 3}
)");
  EXPECT_NE(e.find("tags_scalar.yaml:4:20: node 'source' (fixture.counter): parameter 'tags' "
                   "expects a list of strings, got '3'"),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  e = load_error("tags_nested.yaml", R"(nodes:
  - name: source
    type: fixture.counter
    params:
      tags: [a, [b]]
)");
  EXPECT_NE(e.find("tags_nested.yaml:5:17: node 'source' (fixture.counter): parameter 'tags' "
                   "element 1 expects a string, got a list"),
            std::string::npos)
      << e;
  e = load_error("tags_map.yaml", R"(nodes:
  - name: source
    type: fixture.counter
    params: {tags: {a: 1}}
)");
  EXPECT_NE(e.find("expects a list of strings, got a map"), std::string::npos) << e;
}

TEST(StringList, SetOverridesTakeAFlowList) {
  EXPECT_EQ(load_error("tags_set1.yaml", kTagsPipeline, {"source.tags=[/a/points,/b/points]"}), "");
  EXPECT_EQ(load_error("tags_set2.yaml", kTagsPipeline, {"source.tags=[]"}), "");
  auto e = load_error("tags_set3.yaml", kTagsPipeline, {"source.tags=3"});
  EXPECT_EQ(e,
            "--set 'source.tags=3': node 'source' (fixture.counter): parameter 'tags' expects "
            "a list of strings, got '3'");
  e = load_error("tags_set4.yaml", kTagsPipeline, {"source.tags=[a,{b: 1}]"});
  EXPECT_NE(e.find("--set 'source.tags=[a,{b: 1}]': "), std::string::npos) << e;
  EXPECT_NE(e.find("element 1 expects a string, got a map"), std::string::npos) << e;
}
