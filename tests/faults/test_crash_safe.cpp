// Crash-safe output (docs/reliability.md): a real `tpsc run` killed with SIGKILL midway leaves a
// trajectory of complete lines for the frames done and no half-written metrics.json.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "fault_util.h"

namespace {
using namespace tpsc::test;
namespace bfs = boost::filesystem;

int data_lines(const std::string& path) {
  int n = 0;
  for (const auto& l : lines(read_file(path)))
    if (!l.empty() && l[0] != '#') ++n;
  return n;
}

TEST(CrashSafe, RunKilledWithSigkillLeavesCompleteTrajectoryAndNoHalfMetrics) {
  const std::string p = only3d_with("long", 100000, {});
  for (const char* prefetch : {"0", "2"}) {
    const std::string out = tmp_dir(std::string("killed_") + prefetch);
    const std::string traj = out + "/evaluation/trajectory.txt";
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::dup2(null, 2);
      ::execl(TPSC_EXE, TPSC_EXE, "run", p.c_str(), "--out", out.c_str(), "-q", "--prefetch",
              prefetch, static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Kill it once a few frames are written (or after a minute: then the test fails below).
    const auto t0 = std::chrono::steady_clock::now();
    while (data_lines(traj) < 5 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(137));  // somewhere inside a frame
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "exited before the kill";

    const auto rows = tum_rows(traj);  // every line complete: 8 finite numbers
    EXPECT_GE(rows.size(), 5u);
    const auto frames = csv_frames(out + "/evaluation/errors.csv");
    EXPECT_GE(frames.size(), 5u);
    for (std::size_t k = 0; k < frames.size(); ++k) EXPECT_EQ(frames[k], static_cast<int>(k));
    EXPECT_GE(tum_rows(out + "/evaluation/groundtruth.txt").size(), 5u);
    const std::string metrics_file = out + "/metrics.json";
    if (bfs::exists(metrics_file)) {
      EXPECT_TRUE(nlohmann::json::accept(read_file(metrics_file))) << "half-written JSON";
    }
  }
}

TEST(CrashSafe, AtomicWriteReplacesTheFileWholeAndLeavesNoTempFile) {
  const std::string dir = tmp_dir("atomic");
  const std::string f = dir + "/metrics.json";
  tpsc::fw::write_file_atomic(f, "{\"a\": 1}\n");
  EXPECT_EQ(read_file(f), "{\"a\": 1}\n");
  tpsc::fw::write_file_atomic(f, "{\"b\": 2}\n");
  EXPECT_EQ(read_file(f), "{\"b\": 2}\n");
  int entries = 0;
  for (bfs::directory_iterator it(dir), end; it != end; ++it) ++entries;
  EXPECT_EQ(entries, 1);
  try {
    tpsc::fw::write_file_atomic(dir + "/no/such/dir/x.json", "{}");
    FAIL() << "no error";
  } catch (const tpsc::fw::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write " + dir + "/no/such/dir/x.json: "),
              std::string::npos)
        << e.what();
  }
}

TEST(CrashSafe, MetricsJsonOfACompleteRunIsWrittenWhole) {
  const std::string p = only3d_with("short", 3, {});
  const std::string out = tmp_dir("short");
  const Cmd c = tpsc_cmd("run " + quote(p) + " --out " + quote(out) + " -q");
  ASSERT_EQ(c.rc, 0) << c.err;
  const auto m = metrics(out);
  EXPECT_EQ(m["frames"], 3);
  EXPECT_EQ(m["status"], "ok");
  for (bfs::directory_iterator it(out), end; it != end; ++it)
    EXPECT_EQ(it->path().filename().string().find(".tmp."), std::string::npos) << it->path();
}

}  // namespace
