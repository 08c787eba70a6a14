// What the host owns for the process (sdk/include/tpsc/sdk/host_services.h): the search-path
// splitter every TPSC_*_PATH reader uses, and the heap policy components ask for and the
// pipeline's `memory:` key decides, applied by the host before the first frame.
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "test_util.h"
#include "tpsc/framework/process.h"
#include "tpsc/sdk/host_services.h"

namespace {

namespace fw = tpsc::fw;
namespace sdk = tpsc::sdk;
using Dirs = std::vector<std::string>;

TEST(SearchPath, UnsetVariableGivesNoEntries) {
  EXPECT_EQ(sdk::split_search_path(nullptr), Dirs{});
  ::unsetenv("TPSC_TEST_SEARCH_PATH");
  EXPECT_EQ(sdk::search_path_from_env("TPSC_TEST_SEARCH_PATH"), Dirs{});
}

TEST(SearchPath, EmptyEntriesAreDropped) {
  EXPECT_EQ(sdk::split_search_path(""), Dirs{});
  EXPECT_EQ(sdk::split_search_path(":"), Dirs{});
  EXPECT_EQ(sdk::split_search_path("::a::b:"), (Dirs{"a", "b"}));
}

TEST(SearchPath, TrailingColonAddsNothing) {
  EXPECT_EQ(sdk::split_search_path("/x/y:"), Dirs{"/x/y"});
  EXPECT_EQ(sdk::split_search_path("/x/y"), Dirs{"/x/y"});
}

TEST(SearchPath, EntriesKeepTheirOrderAndSpaces) {
  ::setenv("TPSC_TEST_SEARCH_PATH", "/b dir:/a:/b dir", 1);
  EXPECT_EQ(sdk::search_path_from_env("TPSC_TEST_SEARCH_PATH"), (Dirs{"/b dir", "/a", "/b dir"}));
  ::unsetenv("TPSC_TEST_SEARCH_PATH");
}

TEST(SearchPath, DataPathHoldsTheVariablesEntriesAfterThePipelineDir) {
  ::setenv("TPSC_DATA_PATH", ":/data/one::/data/two:", 1);
  const Dirs d = fw::default_data_path("/pipelines");
  ::unsetenv("TPSC_DATA_PATH");
  ASSERT_GE(d.size(), 3u);
  EXPECT_EQ(d[0], "/pipelines");
  EXPECT_EQ(d[1], "/data/one");
  EXPECT_EQ(d[2], "/data/two");
}

TEST(SearchPath, PluginPathHoldsTheVariablesEntriesAfterTheExplicitDirs) {
  ::setenv("TPSC_PLUGIN_PATH", "/p/one::/p/two:", 1);
  const Dirs d = fw::PluginRegistry::default_search_path({"/explicit"});
  ::unsetenv("TPSC_PLUGIN_PATH");
  ASSERT_GE(d.size(), 3u);
  EXPECT_EQ((Dirs{d[0], d[1], d[2]}), (Dirs{"/explicit", "/p/one", "/p/two"}));
}

// The heap policy is process-wide and, once retained, stays so: a test that needs the allocator's
// defaults skips when an earlier test of the same process retained it (ctest runs each test in a
// process of its own).
bool heap_already_retained() {
  return fw::ProcessHost::instance().heap_policy() == sdk::HeapPolicy::Retain;
}

nlohmann::json run(const std::string& yaml, const std::vector<std::string>& sets = {}) {
  fw::RunOptions o;
  o.overrides = sets;
  o.progress = false;
  o.quiet = true;
  auto p = fw::Pipeline::load(tpsc::test::write_file("host.yaml", yaml), tpsc::test::registry(), o);
  return nlohmann::json::parse(p.run().metrics_json);
}

const char* kAsking = R"(
nodes:
  - {name: src, type: fixture.counter, params: {frames: 2, retain_heap: true}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: rec.a}
)";

TEST(HostServices, ComponentsGetTheHostInTheirConfig) {
  const auto j = run(kAsking);
  EXPECT_EQ(j["nodes"]["src"]["host"], 1);
}

TEST(HostServices, AutoRetainsTheHeapWhenAComponentAsks) {
  if (heap_already_retained()) GTEST_SKIP() << "an earlier test of this process retained it";
  run(kAsking);
  EXPECT_EQ(fw::ProcessHost::instance().heap_policy(), sdk::HeapPolicy::Retain);
}

TEST(HostServices, ReleaseKeepsTheAllocatorDefaultsThoughAComponentAsks) {
  if (heap_already_retained()) GTEST_SKIP() << "an earlier test of this process retained it";
  run(std::string("memory: release\n") + kAsking);
  EXPECT_EQ(fw::ProcessHost::instance().heap_policy(), sdk::HeapPolicy::Release);
  run(kAsking, {"memory=release"});
  EXPECT_EQ(fw::ProcessHost::instance().heap_policy(), sdk::HeapPolicy::Release);
}

TEST(HostServices, NoRequestLeavesTheAllocatorDefaults) {
  if (heap_already_retained()) GTEST_SKIP() << "an earlier test of this process retained it";
  run(R"(
nodes:
  - {name: src, type: fixture.counter, params: {frames: 2}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: rec.a}
)");
  EXPECT_EQ(fw::ProcessHost::instance().heap_policy(), sdk::HeapPolicy::Release);
}

TEST(HostServices, RetainSettingRetainsWithoutARequest) {
  run(R"(
memory: retain
nodes:
  - {name: src, type: fixture.counter, params: {frames: 2}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: rec.a}
)");
  EXPECT_EQ(fw::ProcessHost::instance().heap_policy(), sdk::HeapPolicy::Retain);
}

TEST(HostServices, UnknownMemorySettingIsAConfigError) {
  EXPECT_THROW(run(std::string("memory: forever\n") + kAsking), fw::ConfigError);
  EXPECT_THROW(run(kAsking, {"memory=forever"}), fw::ConfigError);
}

TEST(HostServices, FallbackStampIsThirtyHertz) {
  EXPECT_DOUBLE_EQ(fw::ProcessHost::instance().fallback_stamp(0), 0.0);
  EXPECT_DOUBLE_EQ(fw::ProcessHost::instance().fallback_stamp(3), 0.1);
}

TEST(HostServices, CudaContextIsUnsetUntilTheHostAssignsOne) {
  auto& host = fw::ProcessHost::instance();
  EXPECT_EQ(host.cuda().device, -1);
  EXPECT_EQ(host.cuda().stream, nullptr);
  host.set_cuda({1, nullptr});
  EXPECT_EQ(host.cuda().device, 1);
}

}  // namespace
