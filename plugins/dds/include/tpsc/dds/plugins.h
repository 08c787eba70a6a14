// The component types of tpsc_dds.so (docs/live.md).
#pragma once

#include <string>

#include "tpsc/sdk/component.h"

namespace tpsc::dds {

sdk::ComponentInfo cloud_source_info();  // tpsc.dds.source.pointcloud
sdk::ComponentInfo pose_sink_info();     // tpsc.dds.sink.pose

// The topic `tpsc publish` and the source use for a camera without one: rt/tpsc/<name>/points.
std::string default_camera_topic(const std::string& camera);

}  // namespace tpsc::dds
