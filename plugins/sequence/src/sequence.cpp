#include "tpsc/sequence/sequence.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "tpsc/sequence/cloud_io.h"

namespace tpsc::seq {
namespace fs = std::filesystem;

// ---------------------------------------------------------------- poses
namespace {
Eigen::Isometry3d to_iso(const sdk::Pose& p) {
  Eigen::Quaterniond q(p.q[3], p.q[0], p.q[1], p.q[2]);
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  return T;
}
sdk::Pose from_iso(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  sdk::Pose p;
  p.t = {T.translation().x(), T.translation().y(), T.translation().z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}
std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool is_cloud_file(const fs::path& p) {
  const std::string e = lower(p.extension().string());
  return e == ".pcd" || e == ".ply";
}
}  // namespace

sdk::Pose compose(const sdk::Pose& a, const sdk::Pose& b) {
  return from_iso(to_iso(a) * to_iso(b));
}
sdk::Pose inverse(const sdk::Pose& a) { return from_iso(to_iso(a).inverse()); }
sdk::Pose pose_from_list(const std::vector<double>& v) {
  sdk::Pose p;
  if (v.size() >= 3) p.t = {v[0], v[1], v[2]};
  if (v.size() >= 7) {
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (q.norm() > 1e-12) q.normalize();
    p.q = {q.x(), q.y(), q.z(), q.w()};
  }
  return p;
}
void pose_to_matrix(const sdk::Pose& p, double m[16]) {
  const Eigen::Matrix4d M = to_iso(p).matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[4 * r + c] = M(r, c);
}
bool pose_from_matrix(const double m[16], sdk::Pose& out) {
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[4 * r + c];
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
    return false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Re-orthonormalize (files carry ~6 digits).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = Eigen::Vector3d(m[3], m[7], m[11]);
  out = from_iso(T);
  return true;
}

// ---------------------------------------------------------------- names
std::optional<double> stamp_from_name(const std::string& file_name) {
  const std::string stem = fs::path(file_name).stem().string();
  static const std::regex grabber(R"((\d{8})T(\d{6})(\.\d+)?)");
  std::smatch m;
  if (std::regex_search(stem, m, grabber)) {
    const std::string d = m[1].str(), t = m[2].str();
    std::tm tm{};
    tm.tm_year = std::stoi(d.substr(0, 4)) - 1900;
    tm.tm_mon = std::stoi(d.substr(4, 2)) - 1;
    tm.tm_mday = std::stoi(d.substr(6, 2));
    tm.tm_hour = std::stoi(t.substr(0, 2));
    tm.tm_min = std::stoi(t.substr(2, 2));
    tm.tm_sec = std::stoi(t.substr(4, 2));
    double s = static_cast<double>(timegm(&tm));
    if (m[3].matched) s += std::stod("0" + m[3].str());
    return s;
  }
  static const std::regex decimal(R"(^(\d+\.\d+)$)");
  if (std::regex_match(stem, m, decimal)) return std::stod(m[1].str());
  return std::nullopt;
}

std::optional<long long> index_from_name(const std::string& file_name) {
  const std::string stem = fs::path(file_name).stem().string();
  static const std::regex digits(R"((\d+)\D*$)");
  std::smatch m;
  if (std::regex_search(stem, m, digits) && m[1].length() < 18) return std::stoll(m[1].str());
  return std::nullopt;
}

// ---------------------------------------------------------------- ground truth
namespace {
bool read_numbers_lines(const std::string& path, std::vector<std::vector<double>>& rows,
                        std::vector<int>& line_numbers, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  std::string line;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ss(line);
    std::vector<double> v;
    std::string tok;
    while (ss >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0' || !std::isfinite(d)) {
        error = path + ":" + std::to_string(ln) + ": not a number: '" + tok + "'";
        return false;
      }
      v.push_back(d);
    }
    if (v.empty()) continue;
    rows.push_back(std::move(v));
    line_numbers.push_back(ln);
  }
  return true;
}
}  // namespace

bool read_tum(const std::string& path, std::vector<TimedPose>& out, std::string& error) {
  out.clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  if (!read_numbers_lines(path, rows, lines, error)) return false;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() != 8) {
      error = path + ":" + std::to_string(lines[i]) +
              ": expected 8 numbers (stamp tx ty tz qx qy qz qw), got " +
              std::to_string(rows[i].size());
      return false;
    }
    const auto& v = rows[i];
    const double qn = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
    if (std::fabs(qn - 1.0) > 0.01) {
      error = path + ":" + std::to_string(lines[i]) + ": quaternion is not unit (norm " +
              std::to_string(qn) + ")";
      return false;
    }
    TimedPose tp;
    tp.stamp = v[0];
    tp.pose = pose_from_list({v[1], v[2], v[3], v[4], v[5], v[6], v[7]});
    out.push_back(tp);
  }
  if (out.empty()) {
    error = path + ": no poses";
    return false;
  }
  return true;
}

bool read_motion(const std::string& path, std::vector<TimedPose>& out, std::string& error) {
  out.clear();
  std::vector<std::vector<double>> rows;
  std::vector<int> lines;
  if (!read_numbers_lines(path, rows, lines, error)) return false;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() != 16) {
      error = path + ":" + std::to_string(lines[i]) +
              ": expected 16 numbers (row-major 4x4), got " + std::to_string(rows[i].size());
      return false;
    }
    TimedPose tp;
    tp.stamp = static_cast<double>(i);
    if (!pose_from_matrix(rows[i].data(), tp.pose)) {
      error = path + ":" + std::to_string(lines[i]) + ": the 3x3 block is not a rotation";
      return false;
    }
    out.push_back(tp);
  }
  if (out.empty()) {
    error = path + ": no poses";
    return false;
  }
  return true;
}

bool write_tum(const std::string& path, const std::vector<TimedPose>& poses, std::string& error) {
  std::ofstream f(path);
  if (!f) {
    error = path + ": cannot write";
    return false;
  }
  f << "# stamp tx ty tz qx qy qz qw\n";
  char buf[256];
  for (const auto& p : poses) {
    std::snprintf(buf, sizeof buf, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.stamp,
                  p.pose.t[0], p.pose.t[1], p.pose.t[2], p.pose.q[0], p.pose.q[1], p.pose.q[2],
                  p.pose.q[3]);
    f << buf;
  }
  return static_cast<bool>(f);
}

bool read_cameras(const std::string& path, std::vector<CameraSpec>& out, std::string& error) {
  out.clear();
  try {
    YAML::Node root = YAML::LoadFile(path);
    YAML::Node list = root.IsMap() ? root["cameras"] : root;
    if (!list || !list.IsSequence() || list.size() == 0) {
      error = path + ": expected a list of cameras (or {cameras: [...]})";
      return false;
    }
    const fs::path dir = fs::path(path).parent_path();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const YAML::Node c = list[i];
      CameraSpec spec;
      spec.name = c["name"] ? c["name"].as<std::string>() : "camera" + std::to_string(i);
      if (c["pose"]) {
        auto v = c["pose"].as<std::vector<double>>();
        if (v.size() != 7 && v.size() != 3) {
          error = path + ": camera " + spec.name + ": pose needs [x y z qx qy qz qw]";
          return false;
        }
        spec.world_from_camera = pose_from_list(v);
      }
      if (c["path"]) {
        fs::path p = c["path"].as<std::string>();
        spec.path = (p.is_relative() ? dir / p : p).string();
      }
      out.push_back(spec);
    }
  } catch (const std::exception& e) {
    error = path + ": " + e.what();
    return false;
  }
  return true;
}

// ---------------------------------------------------------------- the sequence
namespace {
struct Listed {
  std::string file;
  std::optional<double> stamp;
};

bool list_frames(const std::string& path, const std::string& pattern, std::vector<Listed>& out,
                 bool& from_list, std::string& error) {
  out.clear();
  from_list = false;
  std::error_code ec;
  if (path.empty()) {
    error = "sequence: no path given (set source.path)";
    return false;
  }
  if (!fs::exists(path, ec)) {
    error = path + ": no such file or directory";
    return false;
  }
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec)) {
      if (!e.is_regular_file() && !e.is_symlink()) continue;
      if (!is_cloud_file(e.path())) continue;
      const std::string name = e.path().filename().string();
      if (!pattern.empty() && name.find(pattern) == std::string::npos) continue;
      out.push_back({e.path().string(), std::nullopt});
    }
    if (ec) {
      error = path + ": cannot list: " + ec.message();
      return false;
    }
    // Natural order: by the embedded time or index where the names carry one, else by name.
    std::sort(out.begin(), out.end(), [](const Listed& a, const Listed& b) {
      const std::string na = fs::path(a.file).filename().string();
      const std::string nb = fs::path(b.file).filename().string();
      auto sa = stamp_from_name(na), sb = stamp_from_name(nb);
      if (sa && sb && *sa != *sb) return *sa < *sb;
      auto ia = index_from_name(na), ib = index_from_name(nb);
      if (ia && ib && *ia != *ib) {
        // Only when the non-digit parts agree (cloud0001 vs cloud0002).
        std::string pa = na, pb = nb;
        pa.erase(std::remove_if(pa.begin(), pa.end(), ::isdigit), pa.end());
        pb.erase(std::remove_if(pb.begin(), pb.end(), ::isdigit), pb.end());
        if (pa == pb) return *ia < *ib;
      }
      return na < nb;
    });
    if (out.empty()) {
      error = path + ": empty directory: no .pcd or .ply frames" +
              (pattern.empty() ? std::string() : " matching '" + pattern + "'");
      return false;
    }
    return true;
  }
  // A list file: "[stamp] file" per line, '#' comments, paths relative to the list file.
  from_list = true;
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open list file";
    return false;
  }
  const fs::path dir = fs::path(path).parent_path();
  std::string line;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::vector<std::string> tok;
    std::string t;
    while (ss >> t) tok.push_back(t);
    if (tok.empty()) continue;
    Listed l;
    std::string file;
    if (tok.size() == 1) {
      file = tok[0];
    } else if (tok.size() == 2) {
      char* end = nullptr;
      const double s = std::strtod(tok[0].c_str(), &end);
      if (end == tok[0].c_str() || *end != '\0') {
        error = path + ":" + std::to_string(ln) + ": expected '[stamp] file', got '" + line + "'";
        return false;
      }
      l.stamp = s;
      file = tok[1];
    } else {
      error = path + ":" + std::to_string(ln) + ": expected '[stamp] file', got '" + line + "'";
      return false;
    }
    fs::path p = file;
    l.file = (p.is_relative() ? dir / p : p).string();
    if (!is_cloud_file(l.file)) {
      error = path + ":" + std::to_string(ln) + ": '" + file + "' is not a .pcd or .ply file";
      return false;
    }
    out.push_back(l);
  }
  if (out.empty()) {
    error = path + ": empty list file: no frames";
    return false;
  }
  return true;
}
}  // namespace

bool Sequence::open(const SequenceOptions& options, std::string& error) {
  opt_ = options;
  entries_.clear();
  gt_.clear();
  if (opt_.cameras.empty()) opt_.cameras.push_back(CameraSpec{});
  if (opt_.stride < 1) opt_.stride = 1;
  if (!(opt_.rate_hz > 0)) {
    error = "sequence: rate_hz must be > 0";
    return false;
  }
  std::vector<std::vector<Listed>> per_camera;
  bool from_list = false;
  for (const auto& cam : opt_.cameras) {
    std::vector<Listed> l;
    bool fl = false;
    if (!list_frames(cam.path.empty() ? opt_.path : cam.path, opt_.pattern, l, fl, error))
      return false;
    from_list = from_list || fl;
    per_camera.push_back(std::move(l));
  }
  std::size_t n = per_camera[0].size();
  for (const auto& l : per_camera) n = std::min(n, l.size());

  // Timestamps.
  const std::string mode = opt_.timestamps.empty() ? "auto" : opt_.timestamps;
  std::vector<double> stamps(n, 0.0);
  bool have = false;
  auto all_list = [&] {
    for (std::size_t i = 0; i < n; ++i)
      if (!per_camera[0][i].stamp) return false;
    return n > 0;
  };
  if ((mode == "auto" || mode == "list") && all_list()) {
    for (std::size_t i = 0; i < n; ++i) stamps[i] = *per_camera[0][i].stamp;
    stamp_source_ = "list";
    have = true;
  } else if (mode == "list") {
    error = opt_.path + ": timestamps: list requested, but the list file has no stamp column";
    return false;
  }
  if (!have && (mode == "auto" || mode == "names")) {
    bool ok = n > 0;
    for (std::size_t i = 0; i < n && ok; ++i) {
      auto s = stamp_from_name(fs::path(per_camera[0][i].file).filename().string());
      if (!s)
        ok = false;
      else
        stamps[i] = *s;
    }
    if (ok) {
      stamp_source_ = "names";
      have = true;
    } else if (mode == "names") {
      error = opt_.path + ": timestamps: names requested, but '" +
              fs::path(per_camera[0][0].file).filename().string() + "' carries no time";
      return false;
    }
  }
  if (!have) {
    // Rate: index in the name where every name has one (cloud0001 -> 1 / rate), else position.
    bool idx_ok = true;
    std::vector<long long> idx(n);
    for (std::size_t i = 0; i < n && idx_ok; ++i) {
      auto k = index_from_name(fs::path(per_camera[0][i].file).filename().string());
      if (!k)
        idx_ok = false;
      else
        idx[i] = *k;
    }
    for (std::size_t i = 1; i < n && idx_ok; ++i)
      if (idx[i] <= idx[i - 1]) idx_ok = false;
    for (std::size_t i = 0; i < n; ++i)
      stamps[i] =
          (idx_ok ? static_cast<double>(idx[i] - idx[0]) : static_cast<double>(i)) / opt_.rate_hz;
    stamp_source_ = idx_ok ? "name index / rate_hz" : "rate_hz";
  }

  std::vector<Entry> all(n);
  for (std::size_t i = 0; i < n; ++i) {
    all[i].stamp = stamps[i];
    for (const auto& l : per_camera) all[i].files.push_back(l[i].file);
  }
  for (std::size_t i = static_cast<std::size_t>(std::max(0, opt_.start)); i < n;
       i += static_cast<std::size_t>(opt_.stride)) {
    if (opt_.max_frames >= 0 && entries_.size() >= static_cast<std::size_t>(opt_.max_frames)) break;
    entries_.push_back(all[i]);
  }
  if (entries_.empty()) {
    error = opt_.path + ": no frames left after start/stride";
    return false;
  }

  // Ground truth.
  if (!opt_.groundtruth.empty()) {
    std::string fmt = opt_.groundtruth_format;
    if (fmt == "auto")
      fmt = lower(fs::path(opt_.groundtruth).extension().string()) == ".motion" ? "motion" : "tum";
    if (fmt == "motion") {
      if (!read_motion(opt_.groundtruth, gt_, error)) return false;
      gt_by_stamp_ = false;
    } else {
      if (!read_tum(opt_.groundtruth, gt_, error)) return false;
      // Match by stamp when the frames have real stamps; by line when the counts agree otherwise.
      gt_by_stamp_ = stamp_source_ == "list" || stamp_source_ == "names" || gt_.size() != n;
    }
    std::string frame = opt_.groundtruth_frame;
    if (frame == "auto") frame = fmt == "motion" ? "camera" : "world";
    gt_in_camera_ = frame == "camera";
    // Index-matched ground truth follows the unstrided list.
    if (!gt_by_stamp_) {
      std::vector<TimedPose> picked;
      for (std::size_t i = static_cast<std::size_t>(std::max(0, opt_.start)); i < gt_.size();
           i += static_cast<std::size_t>(opt_.stride))
        picked.push_back(gt_[i]);
      gt_ = picked;
    }
  }
  return true;
}

bool Sequence::groundtruth_for(std::size_t i, sdk::Pose& out) const {
  if (gt_.empty()) return false;
  if (!gt_by_stamp_) {
    if (i >= gt_.size()) return false;
    out = gt_[i].pose;
    return true;
  }
  const double s = entries_[i].stamp;
  auto it = std::lower_bound(gt_.begin(), gt_.end(), s,
                             [](const TimedPose& p, double v) { return p.stamp < v; });
  const TimedPose* best = nullptr;
  if (it != gt_.end()) best = &*it;
  if (it != gt_.begin() && (!best || std::fabs((it - 1)->stamp - s) < std::fabs(best->stamp - s)))
    best = &*(it - 1);
  // Tolerance: half the frame spacing, at least 1 ms.
  double spacing = 1.0 / opt_.rate_hz;
  if (entries_.size() > 1)
    spacing =
        (entries_.back().stamp - entries_.front().stamp) / static_cast<double>(entries_.size() - 1);
  if (!best || std::fabs(best->stamp - s) > std::max(1e-3, 0.5 * spacing)) return false;
  out = best->pose;
  return true;
}

bool Sequence::read(std::size_t i, SequenceFrame& out, std::string& error,
                    const ReadHints* hints) const {
  out = SequenceFrame{};
  if (i >= entries_.size()) {
    error = "sequence: frame " + std::to_string(i) + " out of range";
    return false;
  }
  const Entry& e = entries_[i];
  out.files = e.files;
  out.frame.index = static_cast<int>(i);
  out.frame.stamp = e.stamp;
  LoadOptions lo;
  lo.require_color = opt_.require_color;
  lo.keep_labels = false;
  lo.keep_pixels = false;
  lo.threads = opt_.threads;
  for (std::size_t c = 0; c < e.files.size(); ++c) {
    LoadedCloud loaded;
    const bool roi = hints && c < hints->roi.size() && hints->roi[c].enabled;
    lo.roi = roi ? hints->roi[c] : Roi{};
    if (!load_cloud(e.files[c], loaded, error, lo)) {
      lo.roi = Roi{};  // nothing in the region (or a bad file): read it whole
      if (!roi || !load_cloud(e.files[c], loaded, error, lo)) return false;
    }
    sdk::Camera cam;
    cam.name = opt_.cameras[c].name;
    cam.world_from_camera = opt_.cameras[c].world_from_camera;
    double residual = 0;
    if (hints && c < hints->intrinsics.size() && hints->intrinsics[c].width > 0) {
      cam.intrinsics = hints->intrinsics[c];
    } else if (loaded.intrinsics) {
      cam.intrinsics = *loaded.intrinsics;
      residual = loaded.intrinsics_residual;
    } else
      cam.intrinsics.width = cam.intrinsics.height = 0;  // unknown
    loaded.cloud.frame_id = cam.name;
    loaded.cloud.stamp = e.stamp;
    loaded.cloud.viewpoints = {{0.0f, 0.0f, 0.0f}};
    out.frame.cameras.push_back(cam);
    out.intrinsics_residual.push_back(residual);
    out.frame.views.push_back(std::move(loaded.cloud));
  }
  out.groundtruth.index = static_cast<int>(i);
  out.groundtruth.stamp = e.stamp;
  out.groundtruth.object = opt_.object;
  out.groundtruth.valid = groundtruth(i, out.groundtruth.world_from_object);
  return true;
}

bool Sequence::groundtruth(std::size_t i, sdk::Pose& world_from_object) const {
  sdk::Pose p;
  if (i >= entries_.size() || !groundtruth_for(i, p)) return false;
  world_from_object = gt_in_camera_ ? compose(opt_.cameras[0].world_from_camera, p) : p;
  return true;
}

}  // namespace tpsc::seq
