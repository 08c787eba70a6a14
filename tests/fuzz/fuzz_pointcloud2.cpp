// Fuzz target: the PointCloud2 decoding of the live source, tpsc::dds::check_cloud() and
// read_cloud() (plugins/dds/src/cloud.cpp): what tpsc.dds.source.pointcloud does with every message
// a camera driver publishes, before any point reaches the pipeline.
//
// Input: a little-endian header, then the message's data bytes:
//   u32 height, u32 width, u32 point_step, u32 row_step, u8 flags (1: big-endian, 2: dense),
//   u8 field count (at most 8), then per field: u8 name (index into kNames), u32 offset,
//   u8 datatype, u32 count; the rest is `data`.
// A message must either be refused with a one-line reason or give a consistent cloud.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_util.h"
#include "pointcloud2_checks.h"
#include "tpsc/dds/dds.h"

namespace {

const char* const kNames[] = {"x", "y", "z", "rgb", "rgba", "intensity", "_", ""};

struct Reader {
  const std::uint8_t* p;
  std::size_t left;
  template <class T>
  bool get(T& v) {
    if (left < sizeof(T)) return false;
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
    left -= sizeof(T);
    return true;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader r{data, size};
  tpsc::dds::CloudMessage m;
  std::uint8_t flags = 0, nfields = 0;
  if (!r.get(m.height) || !r.get(m.width) || !r.get(m.point_step) || !r.get(m.row_step) ||
      !r.get(flags) || !r.get(nfields))
    return -1;  // not a message: not added to the corpus
  m.is_bigendian = flags & 1;
  m.is_dense = flags & 2;
  for (int i = 0; i < std::min<int>(nfields, 8); ++i) {
    tpsc::dds::CloudMessage::Field f;
    std::uint8_t name = 0;
    if (!r.get(name) || !r.get(f.offset) || !r.get(f.datatype) || !r.get(f.count)) return -1;
    f.name = kNames[name & 7];
    m.fields.push_back(f);
  }
  m.data = r.left ? r.p : nullptr;
  m.data_size = r.left;
  m.frame_id = "cam0";
  m.stamp = 1.0;

  tpsc::sdk::PointCloud out;
  std::string why;
  const bool ok = tpsc::dds::read_cloud(m, out, why);
  TPSC_FUZZ_REQUIRE(ok == tpsc::dds::check_cloud(m).empty());
  if (!ok) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(why);
    return 0;
  }
  tpsc::fuzz::require_consistent_cloud(m, out);
  return 0;
}
