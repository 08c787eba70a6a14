// The plugins of the build, loaded once per test process from the default search path (ctest
// sets TPSC_PLUGIN_PATH to the build's plugin folder): the real .so files, no mocks.
#pragma once

#include "tpsc/framework/host.h"

namespace tpsc::test_plugins {

inline const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry;  // never destroyed: plugins are never unloaded
    r->load_directories(fw::PluginRegistry::default_search_path({}));
    return r;
  }();
  return *reg;
}

}  // namespace tpsc::test_plugins
