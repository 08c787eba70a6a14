// The framework's basic components: enough to run a real pipeline end to end.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/sdk/component.h"

namespace tpsc::basic {

// A deterministic synthetic cloud: points on a sphere (with normals and colours) that moves on a
// circle, plus uniform clutter in a 2 m cube. Same seed and frame -> same cloud.
sdk::PointCloud make_test_cloud(std::uint64_t seed, int frame, int points, double radius,
                                double clutter);

class TestCloud : public sdk::Node {
 public:
  static sdk::ComponentInfo info();
  void configure(const sdk::Config& config) override;
  bool process(sdk::FrameIO& io) override;

 private:
  std::uint64_t seed_ = 0;
  int frames_ = 0, points_ = 0;
  double radius_ = 0, clutter_ = 0;
};

// Keeps the points inside an axis-aligned box [min, max] (inclusive); all channels follow.
sdk::PointCloud passthrough(const sdk::PointCloud& in, const std::vector<double>& lo,
                            const std::vector<double>& hi);

class PassThrough : public sdk::Node {
 public:
  static sdk::ComponentInfo info();
  void configure(const sdk::Config& config) override;
  bool process(sdk::FrameIO& io) override;

 private:
  std::vector<double> min_, max_;
};

// Writes every received cloud to <out>/<node>/cloud_%05d.pcd (PCL binary PCD), buffered; the
// buffer is flushed when full and in finish(), which runs on every exit path.
class CloudWriter : public sdk::Node {
 public:
  static sdk::ComponentInfo info();
  void configure(const sdk::Config& config) override;
  bool process(sdk::FrameIO& io) override;
  void finish(sdk::Report& report) override;

 private:
  void flush();
  std::string dir_;
  std::size_t buffer_ = 1;
  bool binary_ = true;
  std::vector<std::pair<int, std::shared_ptr<const sdk::PointCloud>>> pending_;
  int frames_ = 0, written_ = 0;
  std::uint64_t points_ = 0;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
};

}  // namespace tpsc::basic
