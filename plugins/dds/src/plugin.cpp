#include "tpsc/sdk/plugin.h"

#include "tpsc/dds/plugins.h"

TPSC_PLUGIN("tpsc_dds", "0.1.0", registry) {
  registry.add(tpsc::dds::cloud_source_info());
  registry.add(tpsc::dds::pose_sink_info());
}
