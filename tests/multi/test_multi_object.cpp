// pipelines/multi_object.yaml on the built-in scene through the real plugins: every object tracked
// about as well as when it is tracked alone on the same path (pipelines/tpsc.yaml, the scene
// holding only that object), its files in <out>/evaluation/<object>/, the same trajectories for
// the same seed; and the one-line errors of a bad `objects` value.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/filesystem.hpp>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"
#include "tpsc/testing/files.h"

using namespace tpsc;
namespace bfs = boost::filesystem;

namespace {

const std::string kPipelines = std::string(TPSC_SOURCE_DIR) + "/pipelines/";
const std::vector<std::string> kObjects = {"box", "soda_can", "juice"};

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();  // never destroyed: plugins are never unloaded
    r->load_directories(fw::PluginRegistry::default_search_path({}));
    return r;
  }();
  return *reg;
}

bool have_chain() {
  for (const char* t : {"tpsc.source.synthetic", "tpsc.preprocessor.crop_objects",
                        "tpsc.primitive_detector.ransac", "tpsc.constraint_solver.psc",
                        "tpsc.filter.particle", "tpsc.likelihood.fused", "tpsc.sink.evaluation"})
    if (!registry().find(t)) return false;
  return true;
}

std::string tmp_dir(const std::string& name) {
  return tpsc::test::fresh_dir(TPSC_TEST_TMP, "" + name);
}
using tpsc::test::count_data_lines;
using tpsc::test::read_file;

nlohmann::json run_pipeline(const std::string& file, const std::string& out,
                            std::vector<std::string> overrides, int frames = -1) {
  fw::RunOptions o;
  o.overrides = std::move(overrides);
  if (frames > 0) o.frames = frames;
  o.seed = 1;
  o.out_dir = out;
  o.progress = false;
  o.quiet = true;
  auto p = fw::Pipeline::load(file, registry(), o);
  return nlohmann::json::parse(p.run().metrics_json);
}

// RMS of the translation error [mm] and of the rotation error [deg] over the three axes.
double rms_mm(const nlohmann::json& e) {
  double s = 0;
  for (const char* a : {"x", "y", "z"}) s += std::pow(e["rms_mm"][a].get<double>(), 2);
  return std::sqrt(s);
}
double rms_deg(const nlohmann::json& e) {
  double s = 0;
  for (const char* a : {"roll", "pitch", "yaw"}) s += std::pow(e["rms_deg"][a].get<double>(), 2);
  return std::sqrt(s);
}

struct Cmd {
  int rc = -1;
  std::string err;
};

// The real `tpsc` with `args`; stderr kept.
Cmd tpsc_cli(const std::string& args) {
  static int counter = 0;
  const std::string err = (bfs::path(TPSC_TEST_TMP) / ("cli_" + std::to_string(::getpid()) + "_" +
                                                       std::to_string(counter++) + ".err"))
                              .string();
  bfs::create_directories(TPSC_TEST_TMP);
  const std::string cmd =
      "'" + std::string(TPSC_EXE) + "' " + args + " >/dev/null 2>'" + err + "' </dev/null";
  const int status = std::system(cmd.c_str());
  Cmd c;
  c.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  c.err = read_file(err);
  return c;
}

// The one line of stderr that is an error (every other one must be a warning).
std::string single_error_line(const std::string& err) {
  std::stringstream ss(err);
  std::string l, found;
  int n = 0;
  while (std::getline(ss, l)) {
    if (l.rfind("tpsc: error: ", 0) == 0) {
      ++n;
      found = l;
    } else {
      EXPECT_EQ(l.rfind("tpsc: warning: ", 0), 0u) << "unexpected stderr line: " << l;
    }
  }
  EXPECT_EQ(n, 1) << "stderr:\n" << err;
  return found;
}

}  // namespace

// The multi-object run and, per object, its single-object run on the same path: once for the
// suite (each is a 150-frame run).
class MultiObjectRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!have_chain()) return;
    out_ = new std::string(tmp_dir("multi"));
    multi_ = new nlohmann::json(run_pipeline(kPipelines + "multi_object.yaml", *out_, {}));
    single_ = new std::map<std::string, nlohmann::json>();
    const nlohmann::json& offsets = (*multi_)["nodes"]["source"]["offsets"];
    for (std::size_t k = 0; k < kObjects.size(); ++k) {
      const std::string xy = "[" + std::to_string(offsets.at(k).at(0).get<double>()) + ", " +
                             std::to_string(offsets.at(k).at(1).get<double>()) + "]";
      (*single_)[kObjects[k]] =
          run_pipeline(kPipelines + "tpsc.yaml", tmp_dir("single_" + kObjects[k]),
                       {"source.objects=" + kObjects[k], "source.offsets=" + xy});
    }
  }
  void SetUp() override {
    if (!multi_) GTEST_SKIP() << "the tracking chain's plugins are not all built";
  }
  static std::string* out_;
  static nlohmann::json* multi_;
  static std::map<std::string, nlohmann::json>* single_;
};
std::string* MultiObjectRun::out_ = nullptr;
nlohmann::json* MultiObjectRun::multi_ = nullptr;
std::map<std::string, nlohmann::json>* MultiObjectRun::single_ = nullptr;

TEST_F(MultiObjectRun, EachObjectIsTrackedWithinTwentyPercentOfItsSingleObjectRun) {
  ASSERT_EQ((*multi_)["status"], "ok");
  for (const auto& o : kObjects) {
    SCOPED_TRACE(o);
    const nlohmann::json& m = (*multi_)["nodes"]["evaluation_" + o];
    const nlohmann::json& s = (*single_)[o]["nodes"]["evaluation"];
    ASSERT_EQ(m["frames"].get<int>(), 150);
    // 1.2 x the single-object run, plus a slack far below the errors themselves (~0.3-0.6 mm,
    // ~0.6-0.8 deg) for the run-to-run noise of a different random draw.
    EXPECT_LE(rms_mm(m), 1.2 * rms_mm(s) + 0.05) << "single " << rms_mm(s) << " mm";
    EXPECT_LE(rms_deg(m), 1.2 * rms_deg(s) + 0.05) << "single " << rms_deg(s) << " deg";
    EXPECT_GE(m["tracked_fraction"].get<double>(), s["tracked_fraction"].get<double>() - 0.02);
  }
}

TEST_F(MultiObjectRun, EachObjectsFilesAreInItsOwnEvaluationFolder) {
  for (const auto& o : kObjects) {
    SCOPED_TRACE(o);
    const std::string dir = *out_ + "/evaluation/" + o;
    EXPECT_EQ(count_data_lines(dir + "/trajectory.txt"), 150);
    EXPECT_EQ(count_data_lines(dir + "/groundtruth.txt"), 150);
    const auto own = nlohmann::json::parse(read_file(dir + "/metrics.json"));
    EXPECT_EQ(own["rms_mm"], (*multi_)["nodes"]["evaluation_" + o]["rms_mm"]);
  }
  // Every object's ground truth is its own: the paths are apart by the offsets.
  const std::string a = read_file(*out_ + "/evaluation/box/groundtruth.txt");
  const std::string b = read_file(*out_ + "/evaluation/juice/groundtruth.txt");
  EXPECT_NE(a, b);
}

TEST_F(MultiObjectRun, TheReportPageFindsEachObjectsFilesInItsFolder) {
  EXPECT_EQ((*multi_)["nodes"]["evaluation_box"]["folder"], "evaluation/box");
  const Cmd r = tpsc_cli("report '" + *out_ + "' --out '" + *out_ + "/report.html'");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.find("is missing"), std::string::npos) << r.err;
  const std::string page = read_file(*out_ + "/report.html");
  for (const auto& o : kObjects) EXPECT_NE(page.find("evaluation_" + o), std::string::npos) << o;
}

TEST_F(MultiObjectRun, SharedPreprocessingRunsOnceAndTheSharedCropKeepsEveryObjectsRegion) {
  const nlohmann::json& st = (*multi_)["stages"];
  for (const char* s : {"fuse", "crop", "voxel", "normals"})
    EXPECT_EQ(st[s]["calls"].get<int>(), 150) << s;
  // Each object's own crop takes the shared cloud and keeps a part of it: the shared crop holds
  // at least what every object needs and less than the three of them together.
  const nlohmann::json& n = (*multi_)["nodes"];
  const double shared = n["normals"]["points_out_mean"].get<double>();
  double sum = 0;
  for (const auto& o : kObjects) {
    const double own = n["crop_" + o]["points_out_mean"].get<double>();
    EXPECT_LT(own, shared) << o;
    sum += own;
  }
  EXPECT_LT(shared, sum);
}

TEST(MultiObject, TheSameSeedGivesTheSameTrajectoriesForEveryObject) {
  if (!have_chain()) GTEST_SKIP() << "the tracking chain's plugins are not all built";
  const std::string a = tmp_dir("seed_a"), b = tmp_dir("seed_b");
  run_pipeline(kPipelines + "multi_object.yaml", a, {}, 20);
  run_pipeline(kPipelines + "multi_object.yaml", b, {}, 20);
  for (const auto& o : kObjects) {
    const std::string ta = read_file(a + "/evaluation/" + o + "/trajectory.txt");
    EXPECT_EQ(count_data_lines(a + "/evaluation/" + o + "/trajectory.txt"), 20) << o;
    EXPECT_EQ(ta, read_file(b + "/evaluation/" + o + "/trajectory.txt")) << o;
  }
}

TEST(MultiObjectCli, ABadObjectsValueIsOneLineNamingTheKeyWithExitCode2) {
  const std::string file = "'" + kPipelines + "multi_object.yaml'";
  struct Case {
    std::string set, words;
  } cases[] = {
      {"source.objects=box,,juice", "objects"},
      {"source.objects=box, soda_can, juice, milk, ball, box, juice", "objects"},
      {"source.offsets=[0, 0]", "offsets"},
      {"evaluation_box.folder=../box", "folder"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.set);
    const Cmd r = tpsc_cli("validate " + file + " --set '" + c.set + "'");
    EXPECT_EQ(r.rc, 2);
    const std::string line = single_error_line(r.err);
    EXPECT_NE(line.find("'" + c.words + "'"), std::string::npos) << line;
  }
  // An unknown model is found when the source is configured: still exit 2, naming the key.
  const Cmd r = tpsc_cli("run " + file + " --frames 1 --quiet --set 'source.objects=box, boxx' " +
                         "--set 'source.offsets=[-0.3, 0, 0.3, 0]'");
  EXPECT_EQ(r.rc, 2);
  const std::string line = single_error_line(r.err);
  EXPECT_NE(line.find("objects: unknown object model 'boxx'"), std::string::npos) << line;
}

// With the objects 25 cm apart the box and the carton hide parts of the can from some cameras:
// tpsc.preprocessor.visible_models drops those points from the can's model. Over seeds 1-4 that
// gains nothing measurable (docs/multi-object.md: can 0.595 against 0.580 mm, mean RMS), so what
// is asserted is that it hides points and costs no object more than the 20 %.
TEST(MultiObject, MutualOcclusionHidesPointsOfCloseNeighboursWithoutCostingAccuracy) {
  if (!have_chain() || !registry().find("tpsc.preprocessor.visible_models"))
    GTEST_SKIP() << "the tracking chain's plugins are not all built";
  const std::string shipped = read_file(kPipelines + "multi_object.yaml");
  std::string whole = shipped;
  for (std::size_t at; (at = whole.find("{from: visible.model")) != std::string::npos;)
    whole.replace(at, 20, "{from: source.model");
  ASSERT_NE(whole, shipped);
  const std::string whole_file = tmp_dir("whole_models") + "/multi_object_whole.yaml";
  std::ofstream(whole_file) << whole;
  const std::vector<std::string> close = {"source.offsets=[-0.25, 0, 0, 0, 0.25, 0]"};
  const auto with = run_pipeline(kPipelines + "multi_object.yaml", tmp_dir("occl_on"), close);
  const auto without = run_pipeline(whole_file, tmp_dir("occl_off"), close);
  EXPECT_GT(with["nodes"]["visible"]["model1"]["hidden_points_mean"].get<double>(), 5.0);
  const double on = rms_mm(with["nodes"]["evaluation_soda_can"]);
  const double off = rms_mm(without["nodes"]["evaluation_soda_can"]);
  EXPECT_LE(on, 1.2 * off) << "with " << on << " mm, without " << off << " mm";
  // The others lose nothing by it.
  for (const char* o : {"box", "juice"}) {
    const std::string key = std::string("evaluation_") + o;
    EXPECT_LE(rms_mm(with["nodes"][key]), 1.05 * rms_mm(without["nodes"][key]) + 0.02) << o;
  }
}
