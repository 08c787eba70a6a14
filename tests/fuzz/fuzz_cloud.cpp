// Fuzz target: the PCD / PLY frame reader of the sequence plugin, tpsc::seq::load_cloud()
// (plugins/sequence/src/cloud_io.cpp: its own PCD header and body parsers, PCL's reader for
// padded binary_compressed PCD only, the model plugin's PLY parser), read whole and then
// region-limited as the `tpsc.source.sequence` source reads frames after the first: a Roi from roi_for_sphere() with the intrinsics fitted to the whole read
// (organized clouds), else a pixel rectangle with per-row spans chosen by the input's hash.
//
// Input: the file's bytes; it is written as .ply when it starts with "ply", else as .pcd.
// A read must either fail with a one-line error or return a consistent cloud.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_util.h"
#include "tpsc/sequence/cloud_io.h"

namespace {

// A successful read: sizes agree, points finite (and within the ROI sphere), pixels inside.
void check(bool ok, const tpsc::seq::LoadedCloud& c, const std::string& error,
           const tpsc::seq::LoadOptions& o) {
  if (!ok) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(error);
    return;
  }
  const std::size_t n = c.cloud.size();
  TPSC_FUZZ_REQUIRE(n > 0 && c.cloud.xyz.size() == 3 * n && n <= c.total_points);
  TPSC_FUZZ_REQUIRE(c.cloud.rgb.empty() || c.cloud.rgb.size() == 3 * n);
  TPSC_FUZZ_REQUIRE(c.cloud.normal.empty() || c.cloud.normal.size() == 3 * n);
  TPSC_FUZZ_REQUIRE(c.label.empty() || c.label.size() == n);
  TPSC_FUZZ_REQUIRE(c.pixel.empty() || c.pixel.size() == n);
  TPSC_FUZZ_REQUIRE(c.total_points == std::uint64_t{c.width} * c.height);
  const float r2 = o.roi.radius * o.roi.radius;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &c.cloud.xyz[3 * i];
    TPSC_FUZZ_REQUIRE(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
    if (o.roi.enabled) {
      const float dx = p[0] - o.roi.center[0], dy = p[1] - o.roi.center[1],
                  dz = p[2] - o.roi.center[2];
      TPSC_FUZZ_REQUIRE(dx * dx + dy * dy + dz * dz <= r2);
    }
    if (!c.pixel.empty()) TPSC_FUZZ_REQUIRE(c.pixel[i] < c.total_points);
  }
  if (c.intrinsics) TPSC_FUZZ_REQUIRE(c.intrinsics->width == static_cast<int>(c.width));
}

std::uint64_t fnv1a(const std::uint8_t* data, std::size_t size) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ull;
  return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bool ply = size >= 3 && data[0] == 'p' && data[1] == 'l' && data[2] == 'y';
  const std::string path = tpsc::fuzz::write_temp(ply ? "frame.ply" : "frame.pcd", data, size);

  tpsc::seq::LoadOptions whole;
  tpsc::seq::LoadedCloud c;
  std::string error;
  const bool ok = tpsc::seq::load_cloud(path, c, error, whole);
  check(ok, c, error, whole);

  // The region-limited read.
  std::uint64_t h = fnv1a(data, size);
  auto bits = [&h](int n) {
    const auto v = static_cast<std::uint32_t>(h & ((1u << n) - 1));
    h = (h >> n) | (h << (64 - n));
    return v;
  };
  tpsc::seq::LoadOptions part;
  part.keep_normals = bits(1);
  part.keep_labels = bits(1);
  part.keep_pixels = bits(1);
  float centre[3] = {0, 0, 1};
  if (ok) {  // around one of the points read
    const std::size_t i = bits(16) % c.cloud.size();
    for (int k = 0; k < 3; ++k) centre[k] = c.cloud.xyz[3 * i + k];
  }
  const float radius = 0.01f * static_cast<float>(1 + bits(8));
  if (ok && c.intrinsics) {
    part.roi = tpsc::seq::roi_for_sphere(centre, radius, *c.intrinsics, c.intrinsics_residual);
  } else {
    tpsc::seq::Roi& r = part.roi;
    r.enabled = true;
    for (int k = 0; k < 3; ++k) r.center[k] = centre[k];
    r.radius = radius;
    const std::uint32_t w = ok ? c.width : 8, hgt = ok ? c.height : 8;
    r.u0 = bits(8) % (w + 2);
    r.u1 = bits(1) ? UINT32_MAX : r.u0 + bits(8) % (w + 2);
    r.v0 = bits(8) % (hgt + 2);
    r.v1 = bits(1) ? UINT32_MAX : r.v0 + bits(8) % (hgt + 2);
    if (r.v1 != UINT32_MAX && bits(1)) {
      for (std::uint32_t v = r.v0; v <= r.v1; ++v) {
        r.span.push_back(bits(8) % (w + 2));
        r.span.push_back(bits(8) % (w + 2));
      }
    }
  }
  tpsc::seq::LoadedCloud c2;
  error.clear();
  const bool ok2 = tpsc::seq::load_cloud(path, c2, error, part);
  check(ok2, c2, error, part);
  if (ok2) TPSC_FUZZ_REQUIRE(ok && c2.cloud.size() <= c.cloud.size());
  return 0;
}
