// Loading real point cloud files (PCD, PLY) into sdk::PointCloud, robustly: every failure is a
// one-line message naming the file, never a crash. Used by the sequence source, `tpsc model fit`
// and the sequence builder.
#pragma once

#include <climits>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::seq {

struct LoadedCloud {
  sdk::PointCloud cloud;  // finite points only (NaN / inf skipped)
  // For organized inputs: the pixel (row * width + col) each kept point came from; else empty.
  std::vector<std::uint32_t> pixel;
  // Values of an integer field named `label` per kept point, when the file has one; else empty.
  std::vector<std::uint32_t> label;
  std::uint32_t width = 0, height = 0;  // as in the file (height > 1: organized)
  std::size_t total_points = 0;         // points in the file, NaN included
  std::vector<std::string> fields;      // field names in the file
  // Pinhole intrinsics that best explain an organized cloud read whole (least squares of
  // u = fx x/z + cx and v = fy y/z + cy over the finite points of a pixel lattice, ~5000 of
  // them); none when the cloud is not organized, or only a region of it was read.
  std::optional<sdk::CameraIntrinsics> intrinsics;
  // With intrinsics: the largest distance, in pixels along u or v, between a fitted sample's
  // pixel and its point's projection (a margin for roi_for_sphere).
  double intrinsics_residual = 0;
  bool organized() const { return height > 1; }
};

// A region of interest: only the points within `radius` of `center` (the file's frame) are kept;
// of an organized file only the pixel rectangle [u0, u1] x [v0, v1] is looked at (binary PCD: only
// those rows are read), and of row v only the columns [span[2 (v - v0)], span[2 (v - v0) + 1]]
// when `span` holds a pair per row of the rectangle (a pair with first > second: none).
struct Roi {
  bool enabled = false;
  float center[3] = {0, 0, 0};
  float radius = 0;
  std::uint32_t u0 = 0, v0 = 0, u1 = UINT32_MAX, v1 = UINT32_MAX;
  std::vector<std::uint32_t> span;
};

// The pixels that can see a point of the sphere (center, radius), camera frame (x right, y down,
// z forward), for pinhole intrinsics K: each row's exact span of the sphere's silhouette, widened
// to every pixel within `margin` pixels (along u and v) of it, plus one pixel; `margin` bounds
// how far a point's pixel may lie from its projection (LoadedCloud::intrinsics_residual). The
// whole image when the sphere reaches behind z = 0.05 m or K is unknown (width 0): the sphere
// test alone.
Roi roi_for_sphere(const float center[3], float radius, const sdk::CameraIntrinsics& K,
                   double margin = 1.0);

// Keeps, in place and in order, the points of `cloud` within `radius` of `center` by the ROI
// read's own sphere test, so that trimming a read of a larger sphere that holds this one gives
// the points a read of this one gives. Returns how many are kept.
std::size_t keep_in_sphere(sdk::PointCloud& cloud, const float center[3], float radius);

struct LoadOptions {
  bool require_color = false;  // a file without rgb/rgba (or red/green/blue) is an error
  bool keep_normals = true;    // read normal_x/y/z when present
  bool keep_labels = true;     // read `label` when present
  bool keep_pixels = true;     // fill LoadedCloud::pixel (organized files)
  Roi roi;                     // off by default
  int threads = 1;             // conversion threads (0: OpenMP's default)
};

// Loads a .pcd or .ply file. Returns false and sets `error` to "<file>: <reason>" on failure
// (missing, unreadable, truncated, malformed, no x/y/z fields, no finite point).
bool load_cloud(const std::string& path, LoadedCloud& out, std::string& error,
                const LoadOptions& options = {});

// Writes an unorganized (or organized, when width*height == size) binary PCD with fields
// x y z rgb [normal_x normal_y normal_z curvature]; NaN entries are written as given.
bool save_pcd(const std::string& path, const sdk::PointCloud& cloud, std::string& error,
              std::uint32_t width = 0, std::uint32_t height = 0);

}  // namespace tpsc::seq
