// Cyclone DDS plumbing shared by the source, the sink and the publishers (internal).
#pragma once

#include <dds/dds.h>

#include <string>

#include "ros2_msgs.h"
#include "tpsc/dds/dds.h"

namespace tpsc::dds {

// A participant on `domain`; the domain is created once per process with tpsc's defaults,
// then $CYCLONEDDS_URI, then `config` (later ones win). Throws std::runtime_error.
dds_entity_t make_participant(int domain, const std::string& config);

// ROS 2's QoS profiles (rmw_qos_profile_sensor_data / rmw_qos_profile_default).
dds_qos_t* sensor_qos();   // best effort, keep last 5, volatile
dds_qos_t* default_qos();  // reliable, keep last 10, volatile
// tf2's static listener: reliable, transient local (the static broadcaster's latched transforms
// reach a reader that starts later), keep last 100.
dds_qos_t* static_tf_qos();

// Owns a DDS entity (participant, reader, writer...): deleted with its children.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  ~Entity() { reset(); }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& o) noexcept : e_(o.e_) { o.e_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      e_ = o.e_;
      o.e_ = 0;
    }
    return *this;
  }
  void reset() {
    if (e_ > 0) dds_delete(e_);
    e_ = 0;
  }
  dds_entity_t get() const { return e_; }

 private:
  dds_entity_t e_ = 0;
};

// Throws "<what>: <DDS error text>" when rc is an error; returns rc otherwise.
dds_entity_t check(dds_entity_t rc, const std::string& what);

builtin_interfaces_msg_dds__Time_ to_time(double stamp);
double from_time(const builtin_interfaces_msg_dds__Time_& t);

// The type name of the writers already on `topic` that differ from `type_name` (waits up to
// `wait_s` for them to be discovered), "" when none does.
std::string foreign_type_on(dds_entity_t participant, const std::string& topic,
                            const std::string& type_name, double wait_s);

}  // namespace tpsc::dds
