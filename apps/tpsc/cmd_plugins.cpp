// tpsc plugins [--json]: loaded plugins, their versions, fingerprints and components, and the
// files that were refused (with the reason).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "common.h"
#include "tpsc/sdk/abi.h"

namespace {

tpsc::cli::CommandRegistrar reg("plugins", [](CLI::App& app, int& rc) {
  auto json = std::make_shared<bool>(false);
  auto* sub = app.add_subcommand("plugins", "List the loaded plugins, components and load errors");
  sub->add_flag("--json", *json, "Machine-readable output");
  sub->callback([json, &rc] {
    tpsc::cli::guarded(rc, [&] {
      auto& reg = tpsc::cli::registry(false);
      const auto search =
          tpsc::fw::PluginRegistry::default_search_path(tpsc::cli::globals().plugin_paths);
      if (*json) {
        nlohmann::json j;
        j["host_fingerprint"] = tpsc::sdk::to_string(tpsc::sdk::kBuildFingerprint);
        j["abi_version"] = TPSC_SDK_ABI_VERSION;
        j["search_path"] = search;
        j["plugins"] = nlohmann::json::array();
        for (const auto& p : reg.plugins()) {
          nlohmann::json comps = nlohmann::json::array();
          for (const auto& t : p.component_types) {
            const auto* info = reg.find(t);
            comps.push_back({{"type", t},
                             {"kind", info ? tpsc::sdk::to_string(info->kind) : "?"},
                             {"description", info ? info->description : ""}});
          }
          j["plugins"].push_back({{"name", p.name},
                                  {"version", p.version},
                                  {"path", p.path},
                                  {"fingerprint", p.fingerprint},
                                  {"components", comps}});
        }
        j["errors"] = nlohmann::json::array();
        for (const auto& e : reg.errors())
          j["errors"].push_back({{"path", e.path}, {"reason", e.reason}});
        std::printf("%s\n", j.dump(2).c_str());
        return tpsc::cli::kOk;
      }
      std::printf("host: SDK ABI %d, %s\n", TPSC_SDK_ABI_VERSION,
                  tpsc::sdk::to_string(tpsc::sdk::kBuildFingerprint).c_str());
      std::printf("search path:\n");
      for (const auto& d : search) std::printf("  %s\n", d.c_str());
      std::printf("plugins (%zu):\n", reg.plugins().size());
      for (const auto& p : reg.plugins()) {
        std::printf("  %s %s  %s\n    fingerprint %s\n", p.name.c_str(), p.version.c_str(),
                    p.path.c_str(), p.fingerprint.c_str());
        for (const auto& t : p.component_types) {
          const auto* info = reg.find(t);
          std::printf("    %-36s %-18s %s\n", t.c_str(),
                      info ? tpsc::sdk::to_string(info->kind) : "?",
                      info ? info->description.c_str() : "");
        }
      }
      if (!reg.errors().empty()) {
        std::printf("refused (%zu):\n", reg.errors().size());
        for (const auto& e : reg.errors())
          std::printf("  %s: %s\n", e.path.c_str(), e.reason.c_str());
      }
      return tpsc::cli::kOk;
    });
  });
});

}  // namespace
