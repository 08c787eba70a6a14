// The one entry point of a plugin library. Write, in exactly one source file of the plugin:
//
//   TPSC_PLUGIN("my_plugin", "1.0.0", registry) {
//     registry.add(MyDetector::info());
//   }
//
// The macro exports `tpsc_plugin_descriptor` (C linkage), which returns a descriptor whose leading
// plain fields (ABI version, fingerprint) the host checks before it touches anything else.
#pragma once

#include <exception>
#include <string>
#include <vector>

#include "tpsc/sdk/abi.h"
#include "tpsc/sdk/component.h"

namespace tpsc::sdk {

class Registry {
 public:
  void add(ComponentInfo info) { components_.push_back(std::move(info)); }
  std::vector<ComponentInfo>& components() { return components_; }

 private:
  std::vector<ComponentInfo> components_;
};

struct PluginDescriptor {
  // Plain leading fields: readable whatever the plugin's C++ ABI is.
  int abi_version;
  BuildFingerprint fingerprint;
  const char* name;
  const char* version;
  // Valid only once the checks above passed. Empty with `error` set when registration threw.
  Registry* registry;
  const char* error;
};

// Builds T from a ComponentInfo factory; saves every plugin from writing the lambda.
template <class T>
std::unique_ptr<Component> make_component() {
  return std::make_unique<T>();
}

}  // namespace tpsc::sdk

#define TPSC_PLUGIN_ENTRY_SYMBOL "tpsc_plugin_descriptor"

#define TPSC_PLUGIN(NAME, VERSION, REGISTRY)                                                   \
  static void tpsc_plugin_register(::tpsc::sdk::Registry& REGISTRY);                           \
  extern "C" __attribute__((visibility("default"))) const ::tpsc::sdk::PluginDescriptor*       \
  tpsc_plugin_descriptor() {                                                                   \
    static ::tpsc::sdk::Registry registry;                                                     \
    static std::string error;                                                                  \
    static ::tpsc::sdk::PluginDescriptor d = [] {                                              \
      ::tpsc::sdk::PluginDescriptor out{TPSC_SDK_ABI_VERSION, ::tpsc::sdk::kBuildFingerprint, \
                                        NAME, VERSION, &registry, nullptr};                    \
      try {                                                                                    \
        tpsc_plugin_register(registry);                                                        \
      } catch (const std::exception& e) {                                                      \
        error = e.what();                                                                      \
        out.error = error.c_str();                                                             \
      } catch (...) {                                                                          \
        error = "unknown exception";                                                           \
        out.error = error.c_str();                                                             \
      }                                                                                        \
      return out;                                                                              \
    }();                                                                                       \
    return &d;                                                                                 \
  }                                                                                            \
  static void tpsc_plugin_register(::tpsc::sdk::Registry& REGISTRY)
