// ROS 2-compatible DDS streams (docs/live.md): what `tpsc publish`, the tpsc.dds.* plugins and
// the tests share. Plain types only: Cyclone DDS stays inside plugins/dds/src.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::dds {

// The DDS topic of a ROS 2 topic name, as rmw_cyclonedds names it: "/camera/points" and
// "camera/points" -> "rt/camera/points"; a name already starting with "rt/" is kept.
std::string ros_topic(const std::string& name);

// The domain id: `domain` when >= 0, else $ROS_DOMAIN_ID, else 0 (ROS 2's rule).
int resolve_domain(std::int64_t domain);

// Wall clock (system_clock) seconds: the clock ROS 2 stamps with.
double wall_now();

// Why a PointCloud2 cannot be read as a cloud, or "" when it can (missing x/y/z FLOAT32 fields,
// a field past point_step, row_step < width * point_step, data size != row_step * height, ...).
struct CloudMessage {  // the PointCloud2 fields that matter, without DDS types
  struct Field {
    std::string name;
    std::uint32_t offset = 0;
    std::uint8_t datatype = 0;
    std::uint32_t count = 1;
  };
  double stamp = 0;
  std::string frame_id;
  std::uint32_t height = 1, width = 0, point_step = 0, row_step = 0;
  bool is_bigendian = false, is_dense = true;
  std::vector<Field> fields;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};
std::string check_cloud(const CloudMessage& m);
// The PointCloud2 of a serialized sample as Cyclone keeps it (4-byte encapsulation header, then
// XCDR1 little-endian, as rosidl's final types are written), read in place: `m.data` points into
// `cdr`, which must outlive `m`. False (with `why`) for another encoding (the caller deserializes
// those the ordinary way) or a buffer that ends early or has impossible lengths.
bool cloud_from_cdr(const std::uint8_t* cdr, std::size_t size, CloudMessage& m, std::string& why);
// Points with finite x, y, z (and their rgb/rgba when the message has one) into `out`, in the
// message's frame; false (with `why`) when check_cloud() refuses it.
bool read_cloud(const CloudMessage& m, sdk::PointCloud& out, std::string& why);

// The transforms of tf2_msgs/TFMessage (/tf_static) as a tree: each child frame has one parent
// (a later transform of the same child replaces it, as tf2 does); lookups chain them.
class TfTree {
 public:
  // parent_from_child (TransformStamped: header.frame_id = parent, child_frame_id = child).
  // False, and nothing stored, for an empty or self-referencing name or a non-finite or zero
  // rotation.
  bool set(const std::string& parent, const std::string& child, const sdk::Pose& parent_from_child);
  // world_from_frame through the chain frame -> parent -> ... -> world; none while a link is
  // missing (or the chain loops). lookup(w, w) is the identity.
  std::optional<sdk::Pose> lookup(const std::string& world, const std::string& frame) const;
  std::size_t size() const { return edges_.size(); }

 private:
  struct Edge {
    std::string parent;
    sdk::Pose parent_from_child;
  };
  std::map<std::string, Edge> edges_;  // by child frame
};

// Publishes one camera's clouds as sensor_msgs/PointCloud2 (x y z rgb FLOAT32, point_step 16,
// height 1) with ROS 2's sensor-data QoS. Throws std::runtime_error naming the topic.
class CloudPublisher {
 public:
  // `config`: Cyclone DDS XML (or file:// URIs), applied after tpsc's defaults and
  // $CYCLONEDDS_URI (docs/live.md).
  CloudPublisher(int domain, const std::string& topic, const std::string& config = "");
  ~CloudPublisher();
  CloudPublisher(const CloudPublisher&) = delete;
  CloudPublisher& operator=(const CloudPublisher&) = delete;
  void publish(const sdk::PointCloud& cloud, double stamp, const std::string& frame_id);
  // A raw message (the tests' malformed clouds): `data` as is, fields as given.
  void publish_raw(const CloudMessage& m);
  int matched_readers() const;
  const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A writer of some other type on `topic` (the tests' wrong-type topic): a PoseStamped.
class PoseStampedPublisher {
 public:
  PoseStampedPublisher(int domain, const std::string& topic, const std::string& config = "");
  ~PoseStampedPublisher();
  void publish(const sdk::Pose& pose, double stamp, const std::string& frame_id);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tpsc::dds
