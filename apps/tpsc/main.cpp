// The `tpsc` executable. It owns the process: it sets the environment (OpenMP's wait policy,
// tpsc/framework/environment.h) before any plugin or core library loads, then loads the command
// line, libtpsc_cli.so (the subcommands, the framework and the plugin cores they use, PCL and
// OpenMP with them), and runs it. Its own closure is the C library and libdl: nothing in it reads
// the environment before it is set, so no re-exec is needed.
#include <dlfcn.h>
#include <limits.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "tpsc/framework/environment.h"

namespace {

std::string exe_dir() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<std::size_t>(n));
  return p.substr(0, p.find_last_of('/'));
}

// Next to the executable (the build tree), else the install prefix's lib/tpsc.
void* load_cli(std::string& error) {
  const std::string dir = exe_dir();
  for (const char* rel : {"/libtpsc_cli.so", "/" TPSC_REL_CLI_LIBRARY}) {
    const std::string path = dir + rel;
    if (::access(path.c_str(), F_OK) != 0) continue;
    if (void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) return h;
    const char* e = ::dlerror();
    error = path + ": " + (e ? e : "unknown error");
    return nullptr;
  }
  error = "libtpsc_cli.so is neither in " + dir + " nor in " + dir + "/" TPSC_REL_CLI_LIBRARY;
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  tpsc::fw::prepare_process_environment();
  std::string error;
  void* cli = load_cli(error);
  using Main = int (*)(int, char**);
  auto* run = cli ? reinterpret_cast<Main>(::dlsym(cli, "tpsc_cli_main")) : nullptr;
  if (!run) {
    std::fprintf(stderr, "tpsc: error: cannot load the command line: %s\n",
                 cli ? "no tpsc_cli_main in libtpsc_cli.so" : error.c_str());
    return 1;
  }
  return run(argc, argv);  // the library stays loaded until exit
}
