#include "tpsc/sdk/plugin.h"

#include "basic.h"

TPSC_PLUGIN("tpsc_basic", "1.0.0", registry) {
  registry.add(tpsc::basic::TestCloud::info());
  registry.add(tpsc::basic::PassThrough::info());
  registry.add(tpsc::basic::CloudWriter::info());
}
