// gnuplot through popen, shared by the evaluation sink and `tpsc eval`.
#pragma once

#include <string>

namespace tpsc::eval {

// True when a gnuplot executable is on PATH (checked once per process).
bool gnuplot_available();
// Runs `script` through gnuplot; returns false with a one-line reason in *error when gnuplot is
// missing or exits non-zero.
bool run_gnuplot(const std::string& script, std::string* error);
// Single-quoted gnuplot string literal of a path.
std::string gp_quote(const std::string& s);

}  // namespace tpsc::eval
