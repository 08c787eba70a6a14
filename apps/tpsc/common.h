// Shared helpers of the `tpsc` subcommands: global options, the loaded plugin registry, and the
// mapping of exceptions to exit codes and one-line error messages.
#pragma once

#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "tpsc/framework/host.h"

namespace tpsc::cli {

struct GlobalOptions {
  std::vector<std::string> plugin_paths;  // --plugin-path, repeatable, searched first
  int verbose = 0;                        // -v (info), -vv (debug)
};
GlobalOptions& globals();

// The registry, loaded once from PluginRegistry::default_search_path(--plugin-path...).
// With `warn`, every plugin load error is printed as one "tpsc: warning: " line on stderr.
fw::PluginRegistry& registry(bool warn = true);

// Prints "tpsc: error: <message>" (one line) on stderr.
void print_error(const std::string& message);
void print_warning(const std::string& message);

// Maps the exception being handled to an exit code (ConfigError, CLI usage, std::invalid_argument
// -> 2; everything else -> 1) and prints it as one line. Call from a catch block.
int handle_current_exception();

// Runs `body` (which returns an exit code), catching everything: rc = body() or the mapped code.
void guarded(int& rc, const std::function<int()>& body);

}  // namespace tpsc::cli
