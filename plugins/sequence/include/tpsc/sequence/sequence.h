// A recorded sequence of point cloud frames (PCD / PLY) with timestamps, optional camera poses and
// optional ground truth: the core of the `tpsc.source.sequence` source node.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"
#include "tpsc/sequence/cloud_io.h"

namespace tpsc::seq {

// Timestamp from a frame's file name, or nullopt:
//   frame_20121214T142255.814212.pcd (PCL grabber, UTC)  -> seconds since the epoch
//   1305031102.175304.pcd (TUM style, a decimal number)   -> that number
// Names that only carry an index (cloud0001.pcd) give no time; see index_from_name.
std::optional<double> stamp_from_name(const std::string& file_name);
// The last run of digits in the name's stem (cloud0001.pcd -> 1), or nullopt.
std::optional<long long> index_from_name(const std::string& file_name);

struct TimedPose {
  double stamp = 0.0;  // TUM: the file's stamp; .motion: the line index
  sdk::Pose pose;
};

// Ground-truth files. TUM: "stamp tx ty tz qx qy qz qw" per line, '#' comments. Choi &
// Christensen .motion: 16 numbers per line, a row-major 4x4 transform (object to camera); a
// rotation that is not orthonormal (|R^T R - I| > 1e-3) is an error. Errors name file and line.
bool read_tum(const std::string& path, std::vector<TimedPose>& out, std::string& error);
bool read_motion(const std::string& path, std::vector<TimedPose>& out, std::string& error);
bool write_tum(const std::string& path, const std::vector<TimedPose>& poses, std::string& error);

struct CameraSpec {
  std::string name = "camera";
  sdk::Pose world_from_camera;
  std::string path;  // this camera's frames (directory or list file); empty: SequenceOptions::path
};

// Cameras file (YAML): a list, or {cameras: [...]}, of {name, pose: [x y z qx qy qz qw], path}.
// Relative paths are relative to the cameras file.
bool read_cameras(const std::string& path, std::vector<CameraSpec>& out, std::string& error);

struct SequenceOptions {
  std::string path;         // directory of frames, or a list file ("[stamp] file" per line)
  std::string pattern;      // optional: only file names containing this substring
  std::string timestamps;   // "auto" (list file, then names, then rate_hz), "names", "rate", "list"
  double rate_hz = 30.0;    // used when no stamps come from a list file or the names
  int threads = 1;          // threads converting a frame (0: OpenMP's default)
  std::string groundtruth;  // TUM (.txt/.tum) or Choi & Christensen .motion; empty: none
  std::string groundtruth_format = "auto";  // auto | tum | motion
  std::string groundtruth_frame = "auto";   // auto (tum: world, motion: camera) | world | camera
  std::string object = "object";            // name put into GroundTruth::object
  std::vector<CameraSpec> cameras;          // empty: one camera "camera" at the identity
  bool require_color = false;
  int start = 0;        // first frame (index into the sorted list)
  int max_frames = -1;  // -1: all
  int stride = 1;
};

struct SequenceFrame {
  sdk::RgbdFrame frame;
  sdk::GroundTruth groundtruth;  // valid == false when there is none for this frame
  std::vector<std::string> files;
  // Per camera whose intrinsics were fitted to this frame: the fit's largest residual in pixels
  // (LoadedCloud::intrinsics_residual); 0 otherwise.
  std::vector<double> intrinsics_residual;
};

class Sequence {
 public:
  // Lists the frames and reads ground truth and cameras. Returns false with a one-line error
  // naming the path when nothing can be read (missing path, empty directory, bad list file,
  // bad ground truth file).
  bool open(const SequenceOptions& options, std::string& error);

  std::size_t size() const { return entries_.size(); }
  double stamp(std::size_t i) const { return entries_[i].stamp; }
  const std::vector<std::string>& files(std::size_t i) const { return entries_[i].files; }
  const std::string& timestamp_source() const { return stamp_source_; }
  std::size_t groundtruth_size() const { return gt_.size(); }
  // Frame i's ground-truth world_from_object; false when the ground truth has none for it.
  bool groundtruth(std::size_t i, sdk::Pose& world_from_object) const;

  // Reads frame i (all cameras). Returns false and sets `error` ("<file>: <reason>") when one of
  // its files cannot be used; the frame is then to be skipped or the run stopped.
  // With `hints`: camera c reads only hints->roi[c] (when enabled; a frame whose ROI holds no
  // point is read whole) and takes hints->intrinsics[c] (when width > 0) instead of fitting them
  // to the cloud (a camera's intrinsics are width 0 when neither gives them: not organized).
  struct ReadHints {
    std::vector<Roi> roi;
    std::vector<sdk::CameraIntrinsics> intrinsics;
  };
  bool read(std::size_t i, SequenceFrame& out, std::string& error,
            const ReadHints* hints = nullptr) const;

 private:
  struct Entry {
    double stamp = 0.0;
    std::vector<std::string> files;  // one per camera
  };
  bool groundtruth_for(std::size_t i, sdk::Pose& out) const;
  SequenceOptions opt_;
  std::vector<Entry> entries_;
  std::vector<TimedPose> gt_;
  bool gt_in_camera_ = false;
  bool gt_by_stamp_ = false;
  std::string stamp_source_;
};

// Pose helpers (double precision).
sdk::Pose compose(const sdk::Pose& a, const sdk::Pose& b);  // a * b
sdk::Pose inverse(const sdk::Pose& a);
sdk::Pose pose_from_list(const std::vector<double>& v);     // [x y z qx qy qz qw] or [x y z]
void pose_to_matrix(const sdk::Pose& p, double m[16]);      // row-major 4x4
bool pose_from_matrix(const double m[16], sdk::Pose& out);  // false if R is not a rotation

}  // namespace tpsc::seq
