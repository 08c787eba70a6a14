#include "corpus_metrics.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

namespace tpsc::cli::corpus {
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

bool to_double(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

}  // namespace

bool read_errors_csv(const std::string& path, std::vector<ScoredFrame>& out, std::string& error) {
  out.clear();
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot read";
    return false;
  }
  std::string line;
  if (!std::getline(in, line)) {
    error = path + ": empty (no header)";
    return false;
  }
  std::map<std::string, std::size_t> col;
  const auto header = split_csv(line);
  for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  for (const char* need : {"frame", "stamp", "et_mm", "er_deg", "tracked", "state"})
    if (!col.count(need)) {
      error = path + ":1: no column '" + need + "'";
      return false;
    }
  for (int lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty()) continue;
    const auto c = split_csv(line);
    double frame = 0, tracked = 0;
    ScoredFrame f;
    const bool ok = c.size() == header.size() && to_double(c[col["frame"]], frame) &&
                    to_double(c[col["stamp"]], f.stamp) && to_double(c[col["et_mm"]], f.et_mm) &&
                    to_double(c[col["er_deg"]], f.er_deg) && to_double(c[col["tracked"]], tracked);
    if (!ok) {
      error = path + ":" + std::to_string(lineno) + ": malformed row '" + line + "'";
      return false;
    }
    f.frame = static_cast<int>(frame);
    f.tracked = tracked != 0;
    f.state = c[col["state"]];
    out.push_back(f);
  }
  return true;
}

int recording_frame(const ScoredFrame& f, double rate_hz) {
  return rate_hz > 0 ? static_cast<int>(std::lround(f.stamp * rate_hz)) : f.frame;
}

int recovery_frames(const std::vector<ScoredFrame>& frames, double rate_hz, int jump_frame) {
  std::size_t first = 0;
  while (first < frames.size() && recording_frame(frames[first], rate_hz) < jump_frame) ++first;
  if (frames.size() - first < static_cast<std::size_t>(kRecoveryRun)) return kJumpNotScored;
  int run = 0;
  for (std::size_t i = first; i < frames.size(); ++i) {
    run = frames[i].tracked ? run + 1 : 0;
    if (run == kRecoveryRun)
      return recording_frame(frames[i + 1 - kRecoveryRun], rate_hz) - jump_frame;
  }
  return kNeverRecovered;
}

StateCounts& StateCounts::operator+=(const StateCounts& o) {
  frames += o.frames;
  tracked += o.tracked;
  tracking += o.tracking;
  tracking_wrong += o.tracking_wrong;
  flagged += o.flagged;
  false_alarms += o.false_alarms;
  return *this;
}

double StateCounts::tracked_share() const {
  return frames ? static_cast<double>(tracked) / frames : std::nan("");
}

double StateCounts::wrong_tracking_share() const {
  return tracking ? static_cast<double>(tracking_wrong) / tracking : 0.0;
}

double StateCounts::false_alarm_share() const {
  return frames ? static_cast<double>(false_alarms) / frames : std::nan("");
}

StateCounts count_states(const std::vector<ScoredFrame>& frames) {
  StateCounts c;
  for (const auto& f : frames) {
    ++c.frames;
    c.tracked += f.tracked ? 1 : 0;
    if (f.state == "tracking") {
      ++c.tracking;
      if (f.et_mm > kWrongTrackingMm || f.er_deg > kWrongTrackingDeg) ++c.tracking_wrong;
    } else if (f.state == "degraded" || f.state == "lost") {
      ++c.flagged;
      if (f.et_mm <= kFalseAlarmMm && f.er_deg <= kFalseAlarmDeg) ++c.false_alarms;
    }
  }
  return c;
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

bool started_within(const std::vector<ScoredFrame>& frames, int frame) {
  for (const auto& f : frames)
    if (f.frame == frame) return f.et_mm <= kStartMm && f.er_deg <= kStartDeg;
  return false;
}

}  // namespace tpsc::cli::corpus
