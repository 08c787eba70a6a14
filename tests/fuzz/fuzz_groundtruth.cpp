// Fuzz target: the ground-truth readers of the sequence plugin, read_tum() and read_motion()
// (plugins/sequence/src/sequence.cpp). Every input is read as both formats; a reader must either
// accept it (then every pose is finite, with a unit quaternion) or give a one-line error.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "tpsc/sequence/sequence.h"

namespace {

void check(bool ok, const std::vector<tpsc::seq::TimedPose>& poses, const std::string& error) {
  if (!ok) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(error);
    return;
  }
  TPSC_FUZZ_REQUIRE(!poses.empty());
  for (const auto& p : poses) {
    const auto& q = p.pose.q;
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    TPSC_FUZZ_REQUIRE(std::isfinite(p.stamp) && std::fabs(n - 1.0) <= 1e-3);
    for (double t : p.pose.t) TPSC_FUZZ_REQUIRE(std::isfinite(t));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = tpsc::fuzz::write_temp("gt.txt", data, size);
  std::vector<tpsc::seq::TimedPose> poses;
  std::string error;
  check(tpsc::seq::read_tum(path, poses, error), poses, error);
  error.clear();
  check(tpsc::seq::read_motion(path, poses, error), poses, error);
  return 0;
}
