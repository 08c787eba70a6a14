// The `tpsc` command line. Subcommands live in cmd_<name>.cpp and register themselves in
// tpsc::cli::command_table() (command.h).
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>

#include "command.h"
#include "common.h"

namespace tpsc::cli {

GlobalOptions& globals() {
  static GlobalOptions g;
  return g;
}

fw::PluginRegistry& registry(bool warn) {
  static std::unique_ptr<fw::PluginRegistry> reg;
  static bool warned = false;
  if (!reg) {
    reg = std::make_unique<fw::PluginRegistry>();
    reg->load_directories(fw::PluginRegistry::default_search_path(globals().plugin_paths));
  }
  if (warn && !warned) {
    warned = true;
    for (const auto& e : reg->errors()) print_warning("plugin " + e.path + " refused: " + e.reason);
  }
  return *reg;
}

namespace {
std::string one_line(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\r') continue;
    o += c == '\n' ? ' ' : c;
  }
  while (!o.empty() && o.back() == ' ') o.pop_back();
  return o;
}
}  // namespace

void print_error(const std::string& message) {
  std::fflush(stdout);
  std::fprintf(stderr, "tpsc: error: %s\n", one_line(message).c_str());
  std::fflush(stderr);
}

void print_warning(const std::string& message) {
  std::fprintf(stderr, "tpsc: warning: %s\n", one_line(message).c_str());
}

int handle_current_exception() {
  try {
    throw;
  } catch (const fw::ConfigError& e) {
    print_error(e.what());
    return kConfigError;
  } catch (const CLI::Error& e) {
    print_error(e.what());
    return kConfigError;
  } catch (const std::invalid_argument& e) {
    print_error(e.what());
    return kConfigError;
  } catch (const std::exception& e) {
    print_error(e.what());
    return kRuntimeError;
  } catch (...) {
    print_error("unknown exception");
    return kRuntimeError;
  }
}

void guarded(int& rc, const std::function<int()>& body) {
  try {
    rc = body();
  } catch (...) {
    rc = handle_current_exception();
  }
}

}  // namespace tpsc::cli

namespace {
// OpenMP reads its waiting policy once, when libgomp loads (before main). Under the default
// policy a team's worker spins for a while after each parallel region and so takes its core from
// the pipeline's other threads (prefetched sources, the sequence source's read-ahead): the real
// sequence ran ~15 % slower end to end on 2 cores (docs/real-data.md). Unless the user chose a
// policy, the commands that run pipelines run tpsc again with OMP_WAIT_POLICY=passive.
void prefer_passive_openmp(int argc, char** argv) {
  if (std::getenv("OMP_WAIT_POLICY")) return;
  const char* runs[] = {"run", "compare", "bench", "eval"};
  bool pipeline = false;
  for (int i = 1; i < argc; ++i) {
    if (argv[i][0] == '-') {
      if (std::strcmp(argv[i], "--plugin-path") == 0) ++i;  // its value
      continue;
    }
    for (const char* r : runs) pipeline = pipeline || std::strcmp(argv[i], r) == 0;
    break;  // the subcommand
  }
  if (!pipeline || setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  execv("/proc/self/exe", argv);  // returns only if that failed: go on with the default policy
  unsetenv("OMP_WAIT_POLICY");
}
}  // namespace

int main(int argc, char** argv) {
  using namespace tpsc::cli;
  prefer_passive_openmp(argc, argv);
  auto logger = spdlog::stderr_color_mt("tpsc");
  logger->set_pattern("tpsc: %^%l%$: %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::warn);

  CLI::App app{"tpsc: plugin-based 6-DoF object tracking (pipelines of runtime-loaded plugins)",
               "tpsc"};
  app.require_subcommand(1);
  app.fallthrough();
  app.add_option("--plugin-path", globals().plugin_paths,
                 "Directory searched for tpsc_*.so plugins before $TPSC_PLUGIN_PATH and the "
                 "defaults (repeatable)")
      ->type_name("DIR")
      ->allow_extra_args(false)
      ->take_all();
  app.add_flag("-v,--verbose", globals().verbose, "More log output (-v info, -vv debug)");
  app.set_version_flag("--version", std::string("tpsc ") + TPSC_VERSION);
  app.parse_complete_callback([] {
    spdlog::set_level(globals().verbose >= 2   ? spdlog::level::debug
                      : globals().verbose == 1 ? spdlog::level::info
                                               : spdlog::level::warn);
  });

  int rc = kOk;
  for (auto& entry : command_table()) entry.setup(app, rc);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    print_error(std::string(e.what()) + " (see tpsc --help)");
    return kConfigError;
  } catch (...) {
    return handle_current_exception();
  }
  std::fflush(stdout);
  return rc;
}
