// What the live source tells the pose sink of the same process (both live in tpsc_dds.so): the
// wall-clock time each frame's cameras saw it (the latency's start), the frames dropped, the
// cameras missing. A plugin-wide board, because the SDK's ports carry only the tracking data.
#pragma once

#include <cstddef>
#include <deque>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace tpsc::dds {

class LiveBoard {
 public:
  static LiveBoard& get() {
    static LiveBoard b;
    return b;
  }
  void frame(int index, double camera_time, std::vector<std::string> missing) {
    std::lock_guard<std::mutex> lock(mu_);
    frames_.push_back({index, camera_time, std::move(missing)});
    while (frames_.size() > 256) frames_.pop_front();
  }
  // The camera time of frame `index` (<= 0 when unknown) and the cameras it lacked.
  double camera_time(int index, std::vector<std::string>* missing = nullptr) const {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = frames_.rbegin(); it != frames_.rend(); ++it)
      if (it->index == index) {
        if (missing) *missing = it->missing;
        return it->camera_time;
      }
    return 0.0;
  }
  void add_dropped(std::size_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    dropped_ += n;
  }
  std::size_t dropped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }
  void set_cameras(std::size_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    cameras_ = n;
  }
  std::size_t cameras() const {
    std::lock_guard<std::mutex> lock(mu_);
    return cameras_;
  }

 private:
  struct Frame {
    int index;
    double camera_time;
    std::vector<std::string> missing;
  };
  mutable std::mutex mu_;
  std::deque<Frame> frames_;
  std::size_t dropped_ = 0, cameras_ = 0;
};

}  // namespace tpsc::dds
