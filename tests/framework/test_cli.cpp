// The real `tpsc` binary: the bad-pipeline corpus (tests/framework/bad/*.yaml, each stating the
// expected line and message in its header), end-to-end runs, plugins/inspect/validate output.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <regex>

#include "test_util.h"

using tpsc::test::quote;
using tpsc::test::single_error_line;

namespace {

struct BadCase {
  std::string file;
  int line = 0;  // 0: no position expected (e.g. a --set override)
  std::vector<std::string> expect;
  std::string args;
};

// Test names and failure output show the fixture's file, not the struct's bytes.
void PrintTo(const BadCase& c, std::ostream* os) {
  *os << boost::filesystem::path(c.file).filename().string();
}

std::vector<BadCase> bad_cases() {
  std::vector<BadCase> out;
  namespace bfs = boost::filesystem;
  for (bfs::directory_iterator it(TPSC_BAD_PIPELINE_DIR), end; it != end; ++it) {
    if (it->path().extension() != ".yaml") continue;
    BadCase c;
    c.file = it->path().string();
    for (const auto& l : tpsc::test::lines(tpsc::test::read_file(c.file))) {
      if (l.rfind("# expect-line: ", 0) == 0) c.line = std::stoi(l.substr(15));
      if (l.rfind("# expect: ", 0) == 0) c.expect.push_back(l.substr(10));
      if (l.rfind("# args: ", 0) == 0) c.args = l.substr(8);
    }
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](auto& a, auto& b) { return a.file < b.file; });
  return out;
}

std::string case_name(const ::testing::TestParamInfo<BadCase>& info) {
  std::string s = boost::filesystem::path(info.param.file).stem().string();
  for (auto& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
}

std::string plugin_args() { return " --plugin-path " + quote(TPSC_TEST_PLUGIN_DIR); }

}  // namespace

class BadPipeline : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadPipeline, ValidateExitsTwoWithOneLineNamingTheLine) {
  const BadCase& c = GetParam();
  ASSERT_FALSE(c.expect.empty()) << c.file << " has no '# expect:' header";
  const auto r = tpsc::test::tpsc("validate " + quote(c.file) + plugin_args() + " " + c.args);
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(r.out, "");
  const std::string line = single_error_line(r.err);
  if (c.line > 0) {
    const std::string where = c.file + ":" + std::to_string(c.line) + ":";
    EXPECT_NE(line.find(where), std::string::npos) << "expected '" << where << "' in: " << line;
  }
  for (const auto& e : c.expect)
    EXPECT_NE(line.find(e), std::string::npos) << "expected '" << e << "' in: " << line;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadPipeline, ::testing::ValuesIn(bad_cases()), case_name);

TEST(BadPipelineCorpus, HasAtLeastTwelveFixtures) { EXPECT_GE(bad_cases().size(), 12u); }

TEST(Cli, UnreadableFileIsAConfigError) {
  const auto r = tpsc::test::tpsc("validate /nonexistent/pipeline.yaml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(
      single_error_line(r.err),
      "tpsc: error: /nonexistent/pipeline.yaml: cannot read pipeline: No such file or directory");
  const auto d = tpsc::test::tpsc("validate " + quote(TPSC_BAD_PIPELINE_DIR));
  EXPECT_EQ(d.rc, 2);
  EXPECT_NE(single_error_line(d.err).find("is a directory"), std::string::npos);
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(tpsc::test::tpsc("").rc, 2);
  EXPECT_EQ(tpsc::test::tpsc("run").rc, 2);
  EXPECT_EQ(tpsc::test::tpsc("run p.yaml --frames minus").rc, 2);
  const auto r = tpsc::test::tpsc("frobnicate");
  EXPECT_EQ(r.rc, 2);
  single_error_line(r.err);
}

TEST(Cli, HelpAndVersionExitZero) {
  for (const char* a :
       {"--help", "run --help", "validate --help", "plugins --help", "inspect --help"}) {
    const auto r = tpsc::test::tpsc(a);
    EXPECT_EQ(r.rc, 0) << a;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << a;
  }
  EXPECT_NE(tpsc::test::tpsc("--version").out.find("tpsc 0."), std::string::npos);
}

TEST(Cli, ValidatePrintsCounts) {
  const auto r =
      tpsc::test::tpsc("validate " + quote(std::string(TPSC_SOURCE_DIR) + "/pipelines/basic.yaml"));
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "ok: 3 nodes, 2 connections\n");
}

// A pipeline written with a type's name from before the naming scheme still validates and runs
// under the new name; the user is told where, once per node.
TEST(Cli, OldTypeNamesStillLoadWithOneWarningNamingTheLine) {
  const std::string path =
      tpsc::test::write_file("old_names.yaml",
                             "name: old\nnodes:\n  - name: source\n    type: tpsc.test_cloud\n"
                             "  - name: crop\n    type: tpsc.passthrough\nconnections:\n"
                             "  - {from: source.cloud, to: crop.cloud}\n");
  const auto r = tpsc::test::tpsc("validate " + quote(path));
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("old_names.yaml:4:11: type 'tpsc.test_cloud' is now named "
                       "'tpsc.source.test_cloud'"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("type 'tpsc.passthrough' is now named 'tpsc.preprocessor.passthrough'"),
            std::string::npos)
      << r.err;
}

// The components' checks between parameters reject nothing that ships. The recorded-sequence
// pipelines need the frames' location (--set source.path=DIR, as their headers say); without it
// validate says so, as run would.
TEST(Cli, ValidateAcceptsEveryShippedPipeline) {
  namespace bfs = boost::filesystem;
  int checked = 0;
  for (bfs::directory_iterator it(std::string(TPSC_SOURCE_DIR) + "/pipelines"), end; it != end;
       ++it) {
    if (it->path().extension() != ".yaml") continue;
    const std::string file = quote(it->path().string());
    auto r = tpsc::test::tpsc("validate " + file);
    if (r.rc != 0 && r.err.find("unknown component type 'tpsc.cuda.") != std::string::npos)
      continue;  // a build without CUDA
    if (tpsc::test::read_file(it->path().string()).find("type: tpsc.source.sequence") !=
        std::string::npos) {
      EXPECT_EQ(r.rc, 2) << it->path();
      EXPECT_NE(single_error_line(r.err).find("parameter 'path': no frames given"),
                std::string::npos)
          << r.err;
      r = tpsc::test::tpsc("validate " + file + " --set source.path=frames");
    }
    EXPECT_EQ(r.rc, 0) << it->path() << ": " << r.err;
    ++checked;
  }
  EXPECT_GE(checked, 9);
}

TEST(Cli, RunRejectsACrossParameterRuleWithValidatesError) {
  const std::string file = std::string(TPSC_BAD_PIPELINE_DIR) + "/cross_min_particles.yaml";
  const auto v = tpsc::test::tpsc("validate " + quote(file));
  const std::string out = tpsc::test::tmp_dir("cross_run") + "/out";
  const auto r = tpsc::test::tpsc("run " + quote(file) + " --frames 1 --out " + quote(out));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(single_error_line(r.err), single_error_line(v.err));
  EXPECT_FALSE(boost::filesystem::exists(out + "/metrics.json"));
}

TEST(Cli, PluginsListsTheBasicPlugin) {
  const auto r = tpsc::test::tpsc("plugins --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& p : j["plugins"])
    if (p["name"] == "tpsc_basic") {
      found = true;
      EXPECT_EQ(p["version"], "1.0.0");
      EXPECT_EQ(p["fingerprint"], j["host_fingerprint"]);
      bool has = false;
      for (const auto& c : p["components"])
        if (c["type"] == "tpsc.source.test_cloud" && c["kind"] == "source") has = true;
      EXPECT_TRUE(has) << p.dump();
    }
  EXPECT_TRUE(found) << r.out;
  const auto text = tpsc::test::tpsc("plugins");
  EXPECT_NE(text.out.find("tpsc.preprocessor.passthrough"), std::string::npos);
}

TEST(Cli, InspectShowsSchemaAndPorts) {
  const auto r = tpsc::test::tpsc("inspect tpsc.preprocessor.passthrough");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("min"), std::string::npos);
  EXPECT_NE(r.out.find("PointCloud"), std::string::npos);
  const auto md = tpsc::test::tpsc("inspect tpsc.source.test_cloud --markdown");
  EXPECT_NE(md.out.find("### `tpsc.source.test_cloud`"), std::string::npos);
  EXPECT_NE(md.out.find("| `points` | int | `1000` |"), std::string::npos) << md.out;
  const auto bad = tpsc::test::tpsc("inspect tpsc.test_clod");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(single_error_line(bad.err).find("did you mean 'tpsc.source.test_cloud'?"),
            std::string::npos);
  EXPECT_EQ(tpsc::test::tpsc("inspect").rc, 2);
}

TEST(EndToEnd, BasicPipelineWritesMetricsAndPcds) {
  const std::string out = tpsc::test::tmp_dir("e2e_basic");
  const auto r =
      tpsc::test::tpsc("run " + quote(std::string(TPSC_SOURCE_DIR) + "/pipelines/basic.yaml") +
                       " --out " + quote(out));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("stage"), std::string::npos);  // the timing table
  EXPECT_NE(r.out.find("tpsc.preprocessor.passthrough"), std::string::npos);
  const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["pipeline"], "basic");
  EXPECT_EQ(j["frames"], 20);
  EXPECT_EQ(j["seed"], 7);
  EXPECT_GT(j["fps"].get<double>(), 0);
  for (const char* s : {"source", "crop", "writer"}) EXPECT_TRUE(j["stages"].contains(s)) << s;
  EXPECT_EQ(j["nodes"]["writer"]["frames"], 20);
  EXPECT_EQ(j["nodes"]["writer"]["written"], 20);
  const int points = j["nodes"]["writer"]["points"];
  EXPECT_GT(points, 0);
  EXPECT_LT(points, 20 * 2000);  // the crop removed some
  for (int f : {0, 19}) {
    char name[64];
    std::snprintf(name, sizeof name, "/writer/cloud_%05d.pcd", f);
    const std::string pcd = tpsc::test::read_file(out + name);
    EXPECT_NE(pcd.find("FIELDS x y z"), std::string::npos) << name;
    EXPECT_NE(pcd.find("DATA binary"), std::string::npos) << name;
  }
  EXPECT_FALSE(boost::filesystem::exists(out + "/writer/cloud_00020.pcd"));
}

TEST(EndToEnd, SameSeedSameClouds) {
  const std::string a = tpsc::test::tmp_dir("seed_a"), b = tpsc::test::tmp_dir("seed_b"),
                    c = tpsc::test::tmp_dir("seed_c");
  const std::string pipe = quote(std::string(TPSC_SOURCE_DIR) + "/pipelines/basic.yaml");
  ASSERT_EQ(tpsc::test::tpsc("run " + pipe + " -q --frames 2 --out " + quote(a)).rc, 0);
  ASSERT_EQ(tpsc::test::tpsc("run " + pipe + " -q --frames 2 --out " + quote(b)).rc, 0);
  ASSERT_EQ(tpsc::test::tpsc("run " + pipe + " -q --frames 2 --seed 8 --out " + quote(c)).rc, 0);
  const auto f = "/writer/cloud_00001.pcd";
  EXPECT_EQ(tpsc::test::read_file(a + f), tpsc::test::read_file(b + f));
  EXPECT_NE(tpsc::test::read_file(a + f), tpsc::test::read_file(c + f));
}

TEST(EndToEnd, QuietSuppressesTheTable) {
  const auto r =
      tpsc::test::tpsc("run " + quote(std::string(TPSC_SOURCE_DIR) + "/pipelines/basic.yaml") +
                       " --quiet --frames 3");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "");
}

TEST(EndToEnd, PluginExceptionExitsOneNamesTheNodeAndSinksAreFlushed) {
  const std::string out = tpsc::test::tmp_dir("e2e_fail");
  const std::string pipe = tpsc::test::write_file("e2e_fail.yaml", R"(nodes:
  - {name: source, type: tpsc.source.test_cloud, params: {frames: 10, points: 100}}
  - {name: boom, type: fixture.fail, params: {fail_frame: 4}}
  - {name: writer, type: tpsc.sink.cloud_writer, params: {buffer: 100}}
connections:
  - {from: source.cloud, to: boom.cloud}
  - {from: boom.cloud, to: writer.cloud}
)");
  const auto r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --out " + quote(out));
  EXPECT_EQ(r.rc, 1);
  EXPECT_EQ(single_error_line(r.err),
            "tpsc: error: node 'boom' (type fixture.fail) failed on frame 4: boom at frame 4");
  // buffer: 100 means nothing was written before finish(): these files prove the flush.
  for (int f = 0; f < 4; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/writer/cloud_%05d.pcd", f);
    EXPECT_TRUE(boost::filesystem::exists(out + name)) << name;
  }
  EXPECT_FALSE(boost::filesystem::exists(out + "/writer/cloud_00004.pcd"));
  const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["nodes"]["writer"]["written"], 4);
}

TEST(EndToEnd, MissingPluginTypeStopsTheRunWithConfigError) {
  const std::string pipe = tpsc::test::write_file("needs_fixture.yaml", R"(nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
)");
  const auto r = tpsc::test::tpsc("run " + quote(pipe));  // fixture plugins not on the path
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(single_error_line(r.err).find(":2:"), std::string::npos) << r.err;
}

// The host sets OpenMP's wait policy before libgomp (loaded with the command line's library, PCL
// and the plugins) reads it: libgomp's spin count is 0 (passive; its default, shown as PASSIVE
// too, spins 300000 times) in the one process that runs, no re-exec (which would show a second
// environment block).
namespace {
const char* kOpenMpPipeline = R"(nodes:
  - {name: source, type: fixture.counter, params: {frames: 2}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
)";

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}
}  // namespace

TEST(EndToEnd, OpenMpRunsPassiveUnlessTheUserChoseAPolicy) {
  const std::string pipe = tpsc::test::write_file("openmp.yaml", kOpenMpPipeline);
  const auto r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --frames 2",
                                  "-u OMP_WAIT_POLICY OMP_DISPLAY_ENV=verbose");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "OPENMP DISPLAY ENVIRONMENT BEGIN"), 1u) << r.err;
  EXPECT_NE(r.err.find("OMP_WAIT_POLICY = 'PASSIVE'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("GOMP_SPINCOUNT = '0'"), std::string::npos) << r.err;
}

TEST(EndToEnd, OpenMpKeepsTheUsersWaitPolicy) {
  const std::string pipe = tpsc::test::write_file("openmp.yaml", kOpenMpPipeline);
  const auto r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --frames 2",
                                  "OMP_WAIT_POLICY=active OMP_DISPLAY_ENV=verbose");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "OPENMP DISPLAY ENVIRONMENT BEGIN"), 1u) << r.err;
  EXPECT_NE(r.err.find("OMP_WAIT_POLICY = 'ACTIVE'"), std::string::npos) << r.err;
}

// A list of strings reaches the component as written in the YAML, or as `--set` replaces it; the
// schema shows its type and default.
TEST(EndToEnd, StringListFromYamlAndSetReachesTheComponent) {
  const std::string pipe = tpsc::test::write_file("tags.yaml", R"(nodes:
  - {name: source, type: fixture.counter, params: {frames: 1, tags: [/cam0/points, 'b c']}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
)");
  const std::string out = tpsc::test::tmp_dir("tags_yaml");
  auto r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --out " + quote(out));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["nodes"]["source"]["tags"], "/cam0/points|b c") << j["nodes"]["source"].dump();
  r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --out " + quote(out) +
                       " --set 'source.tags=[/x, /y, /z]'");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["nodes"]["source"]["tags"], "/x|/y|/z");
  r = tpsc::test::tpsc("run " + quote(pipe) + plugin_args() + " --set source.tags=3");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(single_error_line(r.err).find("parameter 'tags' expects a list of strings, got '3'"),
            std::string::npos)
      << r.err;
  const auto inspect = tpsc::test::tpsc("inspect fixture.counter --markdown" + plugin_args());
  EXPECT_NE(inspect.out.find("| `tags` | list of string | `[x, 'a b']` |"), std::string::npos)
      << inspect.out;
}
