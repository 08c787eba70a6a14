// The host API: plugin loading, component creation and pipelines. Used by the `tpsc` command
// line and by tests (which load the real plugin .so files through it; no mocks).
// Boost.DLL stays inside framework/src; nothing here exposes it.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tpsc/sdk/component.h"

namespace tpsc::fw {

// A bad configuration (YAML, schema, ports, graph, --set): exit code 2. what() is one line,
// "file:line:col: message" where a position is known.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// A failure while running (a plugin threw, a file could not be read): exit code 1.
class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PluginRecord {
  std::string path;
  std::string name;
  std::string version;
  std::string fingerprint;
  std::vector<std::string> component_types;
};

struct PluginLoadError {
  std::string path;
  std::string reason;  // one line: what is wrong and what to do
};

// (additive) Why `path` (a plugin file or directory) must not be loaded, or "" when it may be:
// owned by someone else than the user running tpsc or root, group/world-writable, or under a
// directory writable by others without the sticky bit (docs/security.md).
std::string plugin_trust_problem(const std::string& path);

class PluginRegistry {
 public:
  PluginRegistry();
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  // The search path, in order: explicit dirs (--plugin-path), $TPSC_PLUGIN_PATH (colon separated),
  // the build tree's plugin dir, the install prefix's plugin dir.
  static std::vector<std::string> default_search_path(
      const std::vector<std::string>& explicit_dirs);

  // Loads every tpsc_*.so in each directory (not recursive). Failures are recorded in errors()
  // and do not stop the other plugins. Libraries are never unloaded. A directory or file that
  // others could change is refused (plugin_trust_problem, docs/security.md).
  void load_directories(const std::vector<std::string>& dirs);
  bool load_file(const std::string& path);

  const std::vector<PluginRecord>& plugins() const;
  const std::vector<PluginLoadError>& errors() const;
  // nullptr if unknown; a type's name before the naming scheme of docs/plugin-guide.md
  // ("Type names") finds the component under its new name (renamed_type).
  const sdk::ComponentInfo* find(const std::string& type) const;
  std::vector<std::string> types() const;                // sorted
  std::string plugin_of(const std::string& type) const;  // path of the .so
  // The current name of a built-in type that was renamed (e.g. "tpsc.voxel_grid" ->
  // "tpsc.preprocessor.voxel_grid"); empty for any other name.
  static std::string renamed_type(const std::string& type);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Creates and configures one component (a node or a held component) from parameters written as
// YAML (a flow map such as "{leaf: 0.01, likelihood: {type: tpsc.likelihood.point}}"), validated
// against the schema exactly as in a pipeline. Throws ConfigError / RuntimeError.
std::shared_ptr<sdk::Component> create_component(const PluginRegistry& registry,
                                                 const std::string& type,
                                                 const std::string& yaml_params = "{}",
                                                 std::uint64_t seed = 1);

// (additive) Validates parameters as create_component() does (schema, ranges, the component's
// check between parameters) and instantiates nothing. Throws ConfigError.
void check_component(const PluginRegistry& registry, const std::string& type,
                     const std::string& yaml_params = "{}");

// (additive) Where models and data files are looked up, in order: the pipeline's directory (when
// given), $TPSC_DATA_PATH (colon separated), the source tree root, the install prefix's
// share/tpsc. This is what Config::data_path holds.
std::vector<std::string> default_data_path(const std::string& pipeline_dir);

// (additive) Human-readable (or Markdown) reference of one component type: kind, description,
// parameters with type/default/range/choices, ports. yaml_reference_markdown() concatenates all
// loaded types, sorted: the text of docs/yaml-reference.md.
std::string describe_component(const sdk::ComponentInfo& info, bool markdown);
std::string yaml_reference_markdown(const PluginRegistry& registry);
// (additive) The example of one type in that reference: a pipeline node ("- name: ...\n  type:
// ...\n  params: {...}") or, for a held component, "<parameter>: {type: ..., params: {...}}";
// defaults filled in, "..." for required parameters.
std::string component_example(const sdk::ComponentInfo& info);
// (additive) "unknown component type 'x' (did you mean 'y'?); run `tpsc plugins` ..." (one line).
std::string unknown_type_message(const PluginRegistry& registry, const std::string& type);

// (additive) Writes `text` to `path` so that no reader ever sees it half written: into a temp
// file in the same directory, fsync'ed, then rename()d over `path` (atomic on POSIX). A process
// killed before the rename leaves the previous file (or none) and, at worst, a stray
// ".<name>.tmp.<pid>". Throws RuntimeError("cannot write <path>: <reason>").
void write_file_atomic(const std::string& path, const std::string& text);

struct RunOptions {
  std::vector<std::string> overrides;  // "node.param=value"
  std::optional<int> frames;           // stop after N frames
  std::optional<std::uint64_t> seed;   // overrides the pipeline's seed
  std::string out_dir;                 // empty: no files
  bool progress = true;                // progress line on stderr
  bool quiet = false;                  // no timing table
  // (additive) When set and it becomes true, the run stops after the current frame (Ctrl-C);
  // finish() still runs and run() throws RuntimeError("interrupted ...").
  const std::atomic<bool>* stop = nullptr;
  // (additive) Prefetch depth: Sources with no connected input (nothing downstream, no feedback,
  // reaches them) run up to N frames ahead in their own thread, so that e.g. rendering frame n+1
  // overlaps the processing of frame n. Same frame indices, same outputs, same run. 0 = off.
  // Unset: the pipeline's `prefetch:` (or --set prefetch=N), else 2.
  std::optional<int> prefetch;
};

struct StageTiming {
  std::string node;
  std::string type;
  double total_ms = 0, mean_ms = 0, median_ms = 0, max_ms = 0;
};

struct RunResult {
  int frames = 0;
  double wall_s = 0;
  std::vector<StageTiming> stages;
  std::string metrics_json;  // what was (or would be) written to metrics.json
};

class Pipeline {
 public:
  // Parses and validates the file (and the overrides); throws ConfigError with file:line:col.
  static Pipeline load(const std::string& path, const PluginRegistry& registry,
                       const RunOptions& options = {});
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;
  ~Pipeline();

  std::vector<std::string> node_names() const;  // in execution order
  // (additive) What `tpsc validate` prints and metrics.json records.
  const std::string& name() const;  // the pipeline's `name:` (or the file's stem)
  const std::string& path() const;  // the file it was loaded from
  std::size_t connection_count() const;
  std::uint64_t seed() const;  // the run seed (--seed, else `seed:`, else 1)
  // Instantiates, configures and runs frame by frame. A plugin exception stops the run with a
  // RuntimeError naming the node; every component's finish() runs on every exit path.
  RunResult run();

 private:
  Pipeline();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tpsc::fw
