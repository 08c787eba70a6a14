#include "tpsc/evaluation/plot.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

namespace tpsc::eval {

bool gnuplot_available() {
  static const bool ok = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
  return ok;
}

bool run_gnuplot(const std::string& script, std::string* error) {
  if (!gnuplot_available()) {
    if (error) *error = "gnuplot not found on PATH; plots skipped";
    return false;
  }
  std::FILE* p = popen("gnuplot >/dev/null 2>&1", "w");
  if (!p) {
    if (error) *error = "cannot start gnuplot";
    return false;
  }
  std::fwrite(script.data(), 1, script.size(), p);
  const int rc = pclose(p);
  if (rc != 0) {
    if (error) *error = "gnuplot failed (exit " + std::to_string(WEXITSTATUS(rc)) + ")";
    return false;
  }
  return true;
}

std::string gp_quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'')
      o += "''";
    else
      o += c;
  }
  return o + "'";
}

}  // namespace tpsc::eval
