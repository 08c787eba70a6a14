// Plugin loading with Boost.DLL. Libraries are kept loaded for the life of the process (a
// component, a std::function or a CUDA kernel registered by a plugin may outlive any registry).
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/dll/shared_library.hpp>
#include <boost/filesystem.hpp>
#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <set>

#include "internal.h"
#include "tpsc/framework/host.h"
#include "tpsc/sdk/plugin.h"

namespace tpsc::fw {

namespace {

// Never destroyed: destroying a shared_library would dlclose() it.
std::vector<boost::dll::shared_library>& loaded_libraries() {
  static auto* libs = new std::vector<boost::dll::shared_library>();
  return *libs;
}
std::mutex& loader_mutex() {
  static std::mutex m;
  return m;
}

std::string str(const char* s) { return s ? std::string(s) : std::string(); }

std::string fingerprint_mismatch(const sdk::BuildFingerprint& plugin,
                                 const sdk::BuildFingerprint& host) {
  std::vector<std::string> diffs;
  auto cmp = [&](const char* what, const std::string& p, const std::string& h) {
    if (p != h) diffs.push_back(std::string(what) + " " + p + " (host " + h + ")");
  };
  cmp("compiler", str(plugin.compiler), str(host.compiler));
  cmp("stdlib", str(plugin.stdlib), str(host.stdlib));
  cmp("simd", str(plugin.simd), str(host.simd));
  cmp("eigen-align", std::to_string(plugin.eigen_max_align_bytes),
      std::to_string(host.eigen_max_align_bytes));
  std::string out;
  for (const auto& d : diffs) out += (out.empty() ? "" : ", ") + d;
  return out;
}

}  // namespace

// Trust (docs/security.md): code is loaded only from what no one but its owner (the user running
// tpsc, or root) can change: the file itself neither group- nor world-writable, and no directory
// on the way to it writable by others unless it has the sticky bit (/tmp: others cannot replace
// what is not theirs). The lexical path and the one with symlinks resolved are both checked.
std::string plugin_trust_problem(const std::string& path) {
  namespace bfs = boost::filesystem;
  boost::system::error_code ec;
  const bfs::path lexical = bfs::absolute(path).lexically_normal();
  const bfs::path canon = bfs::canonical(path, ec);
  const uid_t me = ::geteuid();
  struct ::stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::string("cannot stat: ") + std::strerror(errno);
  const char* what = S_ISDIR(st.st_mode) ? "directory" : "file";
  if (st.st_uid != me && st.st_uid != 0)
    return fmt::format("untrusted {}: owned by uid {}, not by you (uid {}) or root", what,
                       st.st_uid, me);
  if (st.st_mode & (S_IWGRP | S_IWOTH))
    return fmt::format("untrusted {}: {}-writable (mode {:04o}); run chmod go-w on it", what,
                       (st.st_mode & S_IWOTH) ? "world" : "group", st.st_mode & 07777);
  for (const bfs::path& full : {lexical, canon}) {
    if (full.empty()) continue;
    for (bfs::path dir = full.parent_path(); !dir.empty(); dir = dir.parent_path()) {
      struct ::stat ds {};
      if (::stat(dir.c_str(), &ds) == 0 && S_ISDIR(ds.st_mode)) {
        if ((ds.st_mode & (S_IWGRP | S_IWOTH)) && !(ds.st_mode & S_ISVTX))
          return fmt::format(
              "untrusted: directory {} on its path is {}-writable without the sticky bit "
              "(mode {:04o}); others could replace it",
              dir.string(), (ds.st_mode & S_IWOTH) ? "world" : "group", ds.st_mode & 07777);
        if (ds.st_uid != me && ds.st_uid != 0)
          return fmt::format(
              "untrusted: directory {} on its path is owned by uid {}, not by you "
              "(uid {}) or root",
              dir.string(), ds.st_uid, me);
      }
      if (dir == dir.root_path()) break;
    }
  }
  return {};
}

struct PluginRegistry::Impl {
  std::vector<PluginRecord> plugins;
  std::vector<PluginLoadError> errors;
  std::map<std::string, sdk::ComponentInfo> components;
  std::map<std::string, std::string> owner;  // type -> .so path
  std::set<std::string> loaded_paths;        // canonical paths
  std::set<std::string> loaded_names;        // file names: the first on the path wins

  void register_components(const std::string& path, const sdk::PluginDescriptor& d,
                           PluginRecord& rec);
  bool refuse(const std::string& path, const std::string& reason) {
    errors.push_back({path, detail::one_line(reason)});
    spdlog::debug("plugin {} refused: {}", path, reason);
    return false;
  }
};

PluginRegistry::PluginRegistry() : impl_(std::make_unique<Impl>()) {}
PluginRegistry::~PluginRegistry() = default;

std::vector<std::string> PluginRegistry::default_search_path(
    const std::vector<std::string>& explicit_dirs) {
  std::vector<std::string> out = explicit_dirs;
  for (auto& d : sdk::search_path_from_env("TPSC_PLUGIN_PATH")) out.push_back(std::move(d));
  // An installed executable (<prefix>/bin/tpsc next to <prefix>/lib/tpsc/plugins) does not look
  // into the build tree it was built from.
  bool installed = false;
  std::string rel_dir;
  try {
    const boost::filesystem::path exe = boost::dll::program_location();
    const boost::filesystem::path rel = exe.parent_path() / TPSC_REL_PLUGIN_DIR;
    if (boost::filesystem::is_directory(rel)) {
      installed = true;
      rel_dir = boost::filesystem::weakly_canonical(rel).string();
    }
  } catch (const std::exception&) {
  }
  if (!installed) out.push_back(TPSC_BUILD_PLUGIN_DIR);
  if (!rel_dir.empty()) out.push_back(rel_dir);
  out.push_back(TPSC_INSTALL_PLUGIN_DIR);
  // Drop repeats, keep order.
  std::vector<std::string> unique;
  for (const auto& d : out)
    if (std::find(unique.begin(), unique.end(), d) == unique.end()) unique.push_back(d);
  return unique;
}

void PluginRegistry::load_directories(const std::vector<std::string>& dirs) {
  namespace bfs = boost::filesystem;
  for (const auto& dir : dirs) {
    boost::system::error_code ec;
    if (!bfs::is_directory(dir, ec)) {
      spdlog::debug("plugin dir {} does not exist", dir);
      continue;
    }
    const std::string problem = plugin_trust_problem(dir);
    if (!problem.empty()) {  // nothing in it is loaded
      impl_->refuse(dir, problem);
      continue;
    }
    std::vector<bfs::path> files;
    for (bfs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string fname = it->path().filename().string();
      if (fname.size() > 8 && fname.rfind("tpsc_", 0) == 0 &&
          fname.compare(fname.size() - 3, 3, ".so") == 0 && bfs::is_regular_file(it->path()))
        files.push_back(it->path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const std::string fname = f.filename().string();
      if (impl_->loaded_names.count(fname)) {
        spdlog::debug("plugin {} shadowed by an earlier {} on the search path", f.string(), fname);
        continue;
      }
      load_file(f.string());
    }
  }
}

namespace {
// Why the descriptor a plugin's entry point returned cannot be used, or "".
std::string descriptor_problem(const sdk::PluginDescriptor* d) {
  if (!d) return "entry point returned no descriptor";
  if (d->abi_version != TPSC_SDK_ABI_VERSION)
    return "wrong SDK ABI version " + std::to_string(d->abi_version) + " (host " +
           std::to_string(TPSC_SDK_ABI_VERSION) + "): rebuild the plugin against this SDK";
  const std::string mismatch = fingerprint_mismatch(d->fingerprint, sdk::kBuildFingerprint);
  if (!mismatch.empty())
    return "build fingerprint mismatch: " + mismatch +
           "; rebuild the plugin with the host's toolchain and flags";
  if (d->error) return std::string("registration threw: ") + d->error;
  const std::string name = str(d->name);
  if (name.empty()) return "plugin descriptor has an empty name";
  if (str(d->version).empty()) return "plugin '" + name + "' has an empty version";
  if (!d->registry) return "plugin '" + name + "' has no registry";
  return {};
}
}  // namespace

bool PluginRegistry::load_file(const std::string& path) {
  namespace bfs = boost::filesystem;
  std::lock_guard<std::mutex> lock(loader_mutex());
  boost::system::error_code ec;
  const std::string canon = bfs::weakly_canonical(path, ec).string();
  if (impl_->loaded_paths.count(canon)) return true;
  if (!bfs::exists(path, ec)) return impl_->refuse(path, "no such file");
  const std::string problem = plugin_trust_problem(path);
  if (!problem.empty()) return impl_->refuse(path, problem);

  boost::dll::shared_library lib;
  try {
    lib.load(path, boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local);
  } catch (const std::exception& e) {
    return impl_->refuse(path, std::string("cannot be loaded: ") + e.what());
  }
  if (!lib.has(TPSC_PLUGIN_ENTRY_SYMBOL)) {
    loaded_libraries().push_back(std::move(lib));
    return impl_->refuse(path, "missing entry point `" TPSC_PLUGIN_ENTRY_SYMBOL
                               "` (not built with TPSC_PLUGIN(), or symbol not exported)");
  }
  using Entry = const sdk::PluginDescriptor*();
  const sdk::PluginDescriptor* d = nullptr;
  try {
    d = lib.get<Entry>(TPSC_PLUGIN_ENTRY_SYMBOL)();
  } catch (const std::exception& e) {
    loaded_libraries().push_back(std::move(lib));
    return impl_->refuse(path, std::string("entry point threw: ") + e.what());
  }
  loaded_libraries().push_back(std::move(lib));  // never unloaded
  const std::string problem_with_descriptor = descriptor_problem(d);
  if (!problem_with_descriptor.empty()) return impl_->refuse(path, problem_with_descriptor);
  const std::string name = str(d->name), version = str(d->version);
  PluginRecord rec;
  rec.path = path;
  rec.name = name;
  rec.version = version;
  rec.fingerprint = sdk::to_string(d->fingerprint);
  impl_->register_components(path, *d, rec);
  impl_->plugins.push_back(std::move(rec));
  impl_->loaded_paths.insert(canon);
  impl_->loaded_names.insert(bfs::path(path).filename().string());
  spdlog::debug("loaded plugin {} {} from {}", name, version, path);
  return true;
}

// Adds the plugin's components to the table; a type with no name or factory, or one already
// registered, is refused (the rest of the plugin loads).
void PluginRegistry::Impl::register_components(const std::string& path,
                                               const sdk::PluginDescriptor& d, PluginRecord& rec) {
  const std::string& name = rec.name;
  std::set<std::string> own;
  for (auto& info : d.registry->components()) {
    if (info.type.empty()) {
      refuse(path, "plugin '" + name + "' registers a component with an empty type");
      continue;
    }
    if (!info.factory) {
      refuse(path, "component '" + info.type + "' has no factory");
      continue;
    }
    if (components.count(info.type) || own.count(info.type)) {
      const std::string first = own.count(info.type) ? path : owner.at(info.type);
      refuse(path, "duplicate component type '" + info.type + "': already registered by " + first +
                       "; the first one is kept");
      continue;
    }
    own.insert(info.type);
    rec.component_types.push_back(info.type);
  }
  for (auto& info : d.registry->components()) {
    if (!own.count(info.type) || components.count(info.type)) continue;
    owner[info.type] = path;
    components.emplace(info.type, info);
  }
  std::sort(rec.component_types.begin(), rec.component_types.end());
}

const std::vector<PluginRecord>& PluginRegistry::plugins() const { return impl_->plugins; }
const std::vector<PluginLoadError>& PluginRegistry::errors() const { return impl_->errors; }

const sdk::ComponentInfo* PluginRegistry::find(const std::string& type) const {
  auto it = impl_->components.find(type);
  if (it == impl_->components.end()) {
    const std::string now = renamed_type(type);
    if (!now.empty()) it = impl_->components.find(now);
  }
  return it == impl_->components.end() ? nullptr : &it->second;
}

std::string PluginRegistry::renamed_type(const std::string& type) {
  // The built-in types' names before the scheme tpsc[.<backend>].<kind>.<name>; pipelines that
  // use them keep working (with a warning at load).
  static const std::map<std::string, std::string> renamed = {
      {"tpsc.voxel_grid", "tpsc.preprocessor.voxel_grid"},
      {"tpsc.crop", "tpsc.preprocessor.crop"},
      {"tpsc.normals", "tpsc.preprocessor.normals"},
      {"tpsc.mls", "tpsc.preprocessor.mls"},
      {"tpsc.fuse", "tpsc.preprocessor.fuse"},
      {"tpsc.passthrough", "tpsc.preprocessor.passthrough"},
      {"tpsc.sequence", "tpsc.source.sequence"},
      {"tpsc.synthetic", "tpsc.source.synthetic"},
      {"tpsc.test_cloud", "tpsc.source.test_cloud"},
      {"tpsc.model", "tpsc.source.model"},
      {"tpsc.primitive_detector", "tpsc.primitive_detector.ransac"},
      {"tpsc.constraint_solver", "tpsc.constraint_solver.psc"},
      {"tpsc.particle_filter", "tpsc.filter.particle"},
      {"tpsc.cuda.particle_filter", "tpsc.cuda.filter.particle"},
      {"tpsc.pcl_tracker", "tpsc.filter.pcl_tracker"},
      {"tpsc.evaluation", "tpsc.sink.evaluation"},
      {"tpsc.cloud_writer", "tpsc.sink.cloud_writer"},
      {"tpsc.scene_recorder", "tpsc.sink.scene_recorder"},
      {"tpsc.dds.pointcloud", "tpsc.dds.source.pointcloud"},
      {"tpsc.dds.pose", "tpsc.dds.sink.pose"},
  };
  auto it = renamed.find(type);
  return it == renamed.end() ? std::string() : it->second;
}

std::vector<std::string> PluginRegistry::types() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : impl_->components) out.push_back(k);
  return out;  // std::map: sorted
}

std::string PluginRegistry::plugin_of(const std::string& type) const {
  auto it = impl_->owner.find(type);
  return it == impl_->owner.end() ? std::string() : it->second;
}

}  // namespace tpsc::fw
