// Plugin trust (docs/security.md): plugin files and folders that others can write are refused,
// with one line naming the file; real temp dirs, real chmod, the real tpsc_faults.so.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fault_util.h"

namespace {
using namespace tpsc::test;
namespace bfs = boost::filesystem;

// A private copy of the faults plugin in <tmp>/trust/<name>/ (dir 0755, file 0644).
std::string plugin_copy(const std::string& name, std::string* dir_out = nullptr) {
  const std::string dir = tmp_dir("trust/" + name);
  ::chmod((std::string(TPSC_TEST_TMP) + "/trust").c_str(), 0755);
  ::chmod(dir.c_str(), 0755);
  const std::string file = dir + "/tpsc_faults_" + name + ".so";
  bfs::copy_file(TPSC_FAULT_PLUGIN_FILE, file, bfs::copy_options::overwrite_existing);
  ::chmod(file.c_str(), 0644);
  if (dir_out) *dir_out = dir;
  return file;
}

std::string only_error(const tpsc::fw::PluginRegistry& r) {
  EXPECT_EQ(r.errors().size(), 1u);
  return r.errors().empty() ? "" : r.errors()[0].path + ": " + r.errors()[0].reason;
}

TEST(Trust, PluginOwnedByYouAndWritableOnlyByYouLoads) {
  const std::string f = plugin_copy("ok");
  tpsc::fw::PluginRegistry r;
  EXPECT_TRUE(r.load_file(f));
  EXPECT_NE(r.find("fault.throw"), nullptr);
  EXPECT_EQ(tpsc::fw::plugin_trust_problem(f), "");
}

TEST(Trust, GroupOrWorldWritablePluginFileIsRefusedNamingIt) {
  for (const mode_t mode : {0666, 0664}) {
    const std::string f = plugin_copy(mode == 0666 ? "world" : "group");
    ::chmod(f.c_str(), mode);
    tpsc::fw::PluginRegistry r;
    EXPECT_FALSE(r.load_file(f));
    EXPECT_EQ(r.find("fault.throw"), nullptr);
    const std::string e = only_error(r);
    EXPECT_EQ(e.rfind(f + ": untrusted file: ", 0), 0u) << e;
    EXPECT_NE(e.find(mode == 0666 ? "world-writable (mode 0666)" : "group-writable (mode 0664)"),
              std::string::npos)
        << e;
  }
}

TEST(Trust, WritableFolderIsRefusedWholeUnlessSticky) {
  std::string dir;
  const std::string f = plugin_copy("opendir", &dir);
  ::chmod(dir.c_str(), 0777);
  {
    tpsc::fw::PluginRegistry r;
    r.load_directories({dir});
    EXPECT_EQ(r.find("fault.throw"), nullptr);
    const std::string e = only_error(r);
    EXPECT_EQ(e.rfind(dir + ": untrusted directory: world-writable", 0), 0u) << e;
    tpsc::fw::PluginRegistry r2;  // the file in it, named directly
    EXPECT_FALSE(r2.load_file(f));
    EXPECT_NE(only_error(r2).find("directory " + dir +
                                  " on its path is world-writable without the sticky bit"),
              std::string::npos)
        << only_error(r2);
  }
  // A world-writable parent with the sticky bit (like /tmp): others cannot replace what is not
  // theirs, so the plugin (yours, 0644) in a private folder under it loads.
  const std::string parent = tmp_dir("trust_sticky");
  const std::string sub = parent + "/mine";
  bfs::create_directories(sub);
  ::chmod(sub.c_str(), 0755);
  bfs::copy_file(f, sub + "/tpsc_faults_sticky.so", bfs::copy_options::overwrite_existing);
  ::chmod((sub + "/tpsc_faults_sticky.so").c_str(), 0644);
  ::chmod(parent.c_str(), 01777);
  tpsc::fw::PluginRegistry r;
  r.load_directories({sub});
  EXPECT_TRUE(r.errors().empty()) << only_error(r);
  EXPECT_NE(r.find("fault.throw"), nullptr);
  ::chmod(parent.c_str(), 0777);  // the same without the sticky bit: refused
  tpsc::fw::PluginRegistry r2;
  r2.load_directories({sub});
  EXPECT_EQ(r2.find("fault.throw"), nullptr);
  EXPECT_NE(only_error(r2).find("directory " + parent + " on its path is world-writable"),
            std::string::npos);
  ::chmod(parent.c_str(), 0755);
}

TEST(Trust, PluginOwnedBySomeoneElseIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to chown";
  const std::string f = plugin_copy("foreign");
  ASSERT_EQ(::chown(f.c_str(), 65534, 65534), 0);
  tpsc::fw::PluginRegistry r;
  EXPECT_FALSE(r.load_file(f));
  EXPECT_NE(only_error(r).find("untrusted file: owned by uid 65534"), std::string::npos)
      << only_error(r);
}

TEST(Trust, CliWarnsOnceNamingTheRefusedFolderAndTheRunIsAConfigurationError) {
  std::string dir;
  plugin_copy("cli", &dir);
  ::chmod(dir.c_str(), 0777);
  const std::string p = only3d_with(
      "trust_cli", 3,
      {{"  - name: evaluation\n",
        "  - name: boom\n    type: fault.throw\n    params: {frame: 1}\n"
        "  - name: evaluation\n"},
       {"  - {from: voxel.cloud, to: normals.cloud}",
        "  - {from: voxel.cloud, to: boom.cloud}\n  - {from: boom.cloud, to: normals.cloud}"}});
  const Cmd c = tpsc_cmd("--plugin-path " + quote(dir) + " run " + quote(p) + " -q");
  EXPECT_EQ(c.rc, 2);
  EXPECT_NE(c.err.find("tpsc: warning: plugin " + dir +
                       " refused: untrusted directory: "
                       "world-writable (mode 0777)"),
            std::string::npos)
      << c.err;
  EXPECT_NE(single_error_line(c.err).find("unknown component type 'fault.throw'"),
            std::string::npos);
  ::chmod(dir.c_str(), 0755);
  EXPECT_EQ(tpsc_cmd("--plugin-path " + quote(dir) + " run " + quote(p) + " -q").rc,
            1);  // it loads
}

TEST(Trust, PipelineFileCannotNameAPluginPath) {
  const std::string p =
      only3d_with("plugin_key", 3, {{"\nnodes:", "\nplugin_path: /tmp/evil\nnodes:"}});
  const Cmd c = tpsc_cmd("validate " + quote(p));
  EXPECT_EQ(c.rc, 2);
  EXPECT_NE(single_error_line(c.err).find("unknown top-level key 'plugin_path'"), std::string::npos)
      << c.err;
}

}  // namespace
