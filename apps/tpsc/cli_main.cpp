// The `tpsc` command line, in libtpsc_cli.so: global options, exit codes, and the subcommands,
// which live in cmd_<name>.cpp and register themselves in tpsc::cli::command_table()
// (command.h). The `tpsc` executable (main.cpp) loads this library and calls tpsc_cli_main().
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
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

// Called by the `tpsc` executable (main.cpp) once it has set the process environment.
extern "C" __attribute__((visibility("default"))) int tpsc_cli_main(int argc, char** argv) {
  using namespace tpsc::cli;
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
