// Fuzz target: the live source's in-place PointCloud2 reader, tpsc::dds::cloud_from_cdr(), then
// read_cloud() (plugins/dds/src/cloud.cpp): the bytes are a serialized sample exactly as Cyclone
// hands it over (4-byte encapsulation header, XCDR1), i.e. what any writer on a camera topic can
// send. A buffer must either be refused with a one-line reason or give a message whose data lies
// inside it, and then a consistent cloud.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "pointcloud2_checks.h"
#include "tpsc/dds/dds.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tpsc::dds::CloudMessage m;
  std::string why;
  if (!tpsc::dds::cloud_from_cdr(data, size, m, why)) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(why);
    return 0;
  }
  TPSC_FUZZ_REQUIRE(m.data_size <= size);
  TPSC_FUZZ_REQUIRE(m.data_size == 0 || (m.data >= data && m.data + m.data_size <= data + size));
  tpsc::sdk::PointCloud out;
  if (!tpsc::dds::read_cloud(m, out, why)) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(why);
    return 0;
  }
  tpsc::fuzz::require_consistent_cloud(m, out);
  return 0;
}
