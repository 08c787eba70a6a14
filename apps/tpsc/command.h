// Subcommands of the `tpsc` executable register themselves: each cmd_<name>.cpp defines
//
//   static tpsc::cli::CommandRegistrar reg("score", [](CLI::App& app, tpsc::cli::ExitCode& rc) {
//     auto* sub = app.add_subcommand("score", "Score an estimated TUM trajectory");
//     ...
//     sub->callback([&rc, ...] { rc = ...; });
//   });
//
// so adding a command is adding a file (apps/tpsc/CMakeLists.txt globs cmd_*.cpp).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace tpsc::cli {

// Exit codes of every command: 0 ok, 1 runtime failure, 2 bad configuration or usage.
enum ExitCode : int { kOk = 0, kRuntimeError = 1, kConfigError = 2 };

using CommandSetup = std::function<void(CLI::App& app, int& exit_code)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

inline std::vector<CommandEntry>& command_table() {
  static std::vector<CommandEntry> table;
  return table;
}

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup) {
    command_table().push_back({std::move(name), std::move(setup)});
  }
};

}  // namespace tpsc::cli
