// The loader against real broken plugin .so files in one directory with a good one.
#include <gtest/gtest.h>

#include "test_util.h"
#include "tpsc/sdk/abi.h"

namespace {

const tpsc::fw::PluginRegistry& bad_dir_registry() {
  static auto* reg = [] {
    auto* r = new tpsc::fw::PluginRegistry();
    r->load_directories({TPSC_BAD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

std::string reason_for(const std::string& file) {
  std::string out;
  for (const auto& e : bad_dir_registry().errors())
    if (boost::filesystem::path(e.path).filename() == file) out += e.reason + "\n";
  return out;
}

}  // namespace

TEST(Loader, GoodPluginLoadsBesideBrokenOnes) {
  const auto& r = bad_dir_registry();
  ASSERT_NE(r.find("fixture.good"), nullptr);
  EXPECT_EQ(boost::filesystem::path(r.plugin_of("fixture.good")).filename(),
            "tpsc_fixture_a_good.so");
}

TEST(Loader, WrongAbiVersionIsRefused) {
  const auto why = reason_for("tpsc_fixture_wrong_abi.so");
  const std::string expected = "wrong SDK ABI version " +
                               std::to_string(TPSC_SDK_ABI_VERSION + 100) + " (host " +
                               std::to_string(TPSC_SDK_ABI_VERSION) + ")";
  EXPECT_NE(why.find(expected), std::string::npos) << why;
  EXPECT_EQ(bad_dir_registry().find("fixture.wrong_abi"), nullptr);
}

TEST(Loader, MissingEntryPointIsRefused) {
  const auto why = reason_for("tpsc_fixture_noentry.so");
  EXPECT_NE(why.find("missing entry point `tpsc_plugin_descriptor`"), std::string::npos) << why;
}

TEST(Loader, ThrowingRegistrationIsRefusedWithTheMessage) {
  const auto why = reason_for("tpsc_fixture_throws.so");
  EXPECT_NE(why.find("registration threw: fixture registration exploded"), std::string::npos)
      << why;
}

TEST(Loader, DuplicateTypeKeepsTheFirstAndNamesBothFiles) {
  const auto why = reason_for("tpsc_fixture_dup.so");
  EXPECT_NE(why.find("duplicate component type 'fixture.good'"), std::string::npos) << why;
  EXPECT_NE(why.find("tpsc_fixture_a_good.so"), std::string::npos) << why;
  // The first registration wins; the duplicate's other type is still available.
  EXPECT_EQ(boost::filesystem::path(bad_dir_registry().plugin_of("fixture.good")).filename(),
            "tpsc_fixture_a_good.so");
  EXPECT_NE(bad_dir_registry().find("fixture.dup_unique"), nullptr);
}

TEST(Loader, FingerprintMismatchIsRefused) {
  const auto why = reason_for("tpsc_fixture_fingerprint.so");
  EXPECT_NE(why.find("build fingerprint mismatch: eigen-align"), std::string::npos) << why;
  EXPECT_EQ(bad_dir_registry().find("fixture.fingerprint"), nullptr);
}

TEST(Loader, CudaFlagDifferenceIsInformationalOnly) {
  EXPECT_EQ(reason_for("tpsc_fixture_cuda_flag.so"), "");
  EXPECT_NE(bad_dir_registry().find("fixture.cuda_flag"), nullptr);
}

TEST(Loader, EmptyNameOrVersionIsRefused) {
  EXPECT_NE(reason_for("tpsc_fixture_empty_name.so").find("empty name"), std::string::npos);
  EXPECT_NE(reason_for("tpsc_fixture_empty_version.so").find("empty version"), std::string::npos);
}

TEST(Loader, OnlyTpscPrefixedFilesAreScanned) {
  EXPECT_EQ(bad_dir_registry().find("fixture.other"), nullptr);
  EXPECT_EQ(reason_for("other_fixture.so"), "");
  // Loading it explicitly works: it is a valid plugin, just not named tpsc_*.so.
  tpsc::fw::PluginRegistry r;
  EXPECT_TRUE(r.load_file(std::string(TPSC_BAD_PLUGIN_DIR) + "/other_fixture.so"));
  EXPECT_NE(r.find("fixture.other"), nullptr);
}

TEST(Loader, EveryErrorNamesItsFile) {
  EXPECT_EQ(bad_dir_registry().errors().size(), 7u);
  for (const auto& e : bad_dir_registry().errors()) {
    EXPECT_EQ(boost::filesystem::path(e.path).parent_path(), TPSC_BAD_PLUGIN_DIR);
    EXPECT_EQ(e.reason.find('\n'), std::string::npos);
  }
}

TEST(Loader, SearchPathOrder) {
  ::setenv("TPSC_PLUGIN_PATH", "/env/a:/env/b", 1);
  const auto path = tpsc::fw::PluginRegistry::default_search_path({"/explicit"});
  ::setenv("TPSC_PLUGIN_PATH", TPSC_BUILD_PLUGIN_DIR, 1);
  ASSERT_GE(path.size(), 4u);
  EXPECT_EQ(path[0], "/explicit");
  EXPECT_EQ(path[1], "/env/a");
  EXPECT_EQ(path[2], "/env/b");
  EXPECT_EQ(path[3], TPSC_BUILD_PLUGIN_DIR);
}

TEST(Loader, CliReportsRefusedPluginsAndStillListsTheGoodOne) {
  const auto c =
      tpsc::test::tpsc("plugins --json --plugin-path " + tpsc::test::quote(TPSC_BAD_PLUGIN_DIR));
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(c.out.find("\"fixture.good\""), std::string::npos);
  EXPECT_NE(c.out.find("tpsc_fixture_wrong_abi.so"), std::string::npos);
  EXPECT_NE(c.out.find("registration threw"), std::string::npos);
  const auto v = tpsc::test::tpsc(
      "validate " + tpsc::test::quote(std::string(TPSC_SOURCE_DIR) + "/pipelines/basic.yaml") +
      " --plugin-path " + tpsc::test::quote(TPSC_BAD_PLUGIN_DIR));
  EXPECT_EQ(v.rc, 0) << v.err;
  EXPECT_NE(v.err.find("tpsc: warning: plugin " TPSC_BAD_PLUGIN_DIR
                       "/tpsc_fixture_noentry.so refused: missing entry point"),
            std::string::npos)
      << v.err;
}
