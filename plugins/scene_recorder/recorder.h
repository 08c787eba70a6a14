// The scene recorder: what `tpsc report` needs to draw a run in 3-D, kept small. Per frame a
// decimated world cloud (fine near the object, coarse elsewhere), the estimated and true poses and
// the tracking state; once, the model's surface points. Files under <out>/<node>/ (docs/report.md):
//   scene.bin    the frames' points, one after the other, kPointBytes each (encode_point)
//   model.bin    the model's points in the object frame, same encoding
//   frames.json  per frame: index, stamp, first point, point count, estimate, ground truth
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/component.h"

namespace tpsc::scene_recorder {

// A point on disk: x y z as little-endian int16 millimetres (±32.767 m, what a tabletop scene
// needs at a resolution finer than the decimation), then r g b.
constexpr std::size_t kPointBytes = 9;
void encode_point(const float xyz[3], const std::uint8_t rgb[3], std::uint8_t out[kPointBytes]);

struct Decimation {
  double leaf = 0.04;         // voxel edge away from the object [m]
  double object_leaf = 0.01;  // voxel edge near the object [m]
  double object_radius = 0;   // "near": within this distance of `center` (0: nowhere)
  double range = 0;           // farther than this from `center` dropped (0: none dropped)
  std::array<double, 3> center{0, 0, 0};
  std::size_t max_points = 1500;  // at most this many points (every k-th kept above it)
};

// The first point of each occupied voxel (in the cloud's order, so the same cloud gives the same
// points), then thinned evenly to max_points. Points outside the int16 range are dropped. Points
// without colour get grey. Returns the encoded points.
std::vector<std::uint8_t> decimate(const sdk::PointCloud& cloud, const Decimation& d);

struct FrameRecord {
  int index = 0;
  double stamp = 0;
  std::size_t first = 0, count = 0;  // points in scene.bin
  std::optional<sdk::Estimate> estimate;
  std::optional<sdk::Pose> groundtruth;
};

// frames.json's text.
std::string frames_json(const std::vector<FrameRecord>& frames, const std::string& model_name,
                        std::size_t model_points, double model_radius);

class SceneRecorder : public sdk::Node {
 public:
  static sdk::ComponentInfo info();
  void configure(const sdk::Config& config) override;
  bool process(sdk::FrameIO& io) override;
  void finish(sdk::Report& report) override;

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const {
      if (f) std::fclose(f);
    }
  };
  std::string dir_;
  Decimation dec_;
  double margin_ = 0.05, range_ = 1.0;
  std::size_t model_points_ = 800;
  std::unique_ptr<std::FILE, FileCloser> scene_;
  const sdk::ObjectModel* model_seen_ = nullptr;
  std::string model_name_;
  std::size_t model_count_ = 0;
  double model_radius_ = 0;
  std::vector<FrameRecord> frames_;
  std::size_t points_ = 0;
  std::optional<sdk::Pose> last_pose_;
};

}  // namespace tpsc::scene_recorder
