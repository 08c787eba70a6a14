// Preprocessing algorithms (method.md §8, docs/preprocessing.md). The plugin tpsc_preprocess
// wraps them as nodes; tests link this library (tpsc_preprocess_core) directly.
// All functions accept empty clouds and non-finite points; none of them throws on bad data.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::pre {

// Every camera's cloud into the world frame, one cloud: per-point `sensor` = camera index,
// `viewpoints` = camera centres (world). Non-finite points are dropped; normals, if a view has
// them, are rotated along. A view without colours gets white.
void fuse(const sdk::RgbdFrame& frame, sdk::PointCloud& out);

// Keeps finite points within `radius` of `center` (all finite points when center is null).
// `out` may be `in`, or a cloud reused from an earlier call (its vectors keep their capacity).
void crop_sphere(const sdk::PointCloud& in, const float* center, float radius,
                 sdk::PointCloud& out);
// The same with a scratch buffer for the kept indices, kept between calls (no allocation); it
// grows to in.size() entries and never shrinks.
void crop_sphere(const sdk::PointCloud& in, const float* center, float radius, sdk::PointCloud& out,
                 std::vector<std::uint32_t>& keep);
// Its two halves: the increasing indices of the points crop_sphere keeps, into `keep` (grown to
// in.size(), never shrunk), returning their count (in.size(): every point is kept, and a caller
// may pass `in` on as it is); and the copy of points keep[0..m) into `out` (may be `in`), every
// channel.
std::size_t crop_indices(const sdk::PointCloud& in, const float* center, float radius,
                         std::vector<std::uint32_t>& keep);
void gather_points(const sdk::PointCloud& in, const std::uint32_t* keep, std::size_t m,
                   sdk::PointCloud& out);
// crop_indices over a union of spheres: the increasing indices of the points inside at least one
// (one sphere: exactly crop_indices). No sphere keeps nothing.
struct CropSphere {
  float centre[3];
  float radius;
};
std::size_t crop_indices_any(const sdk::PointCloud& in, const std::vector<CropSphere>& spheres,
                             std::vector<std::uint32_t>& keep);

// Voxel grid with leaf size `leaf`: one point per occupied voxel, the mean of its points
// (position, colour; normals summed and renormalised), sensor of its first point. Output order =
// order of each voxel's first point, so the result is deterministic. Voxel (i, j, k) =
// floor((p - min) / leaf) per axis, min = the finite points' minimum.
void voxel_grid(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out);

// Scratch memory of voxel_grid() kept between calls (e.g. a node's member), so that a frame
// costs no allocation, zero filling or page faults once it has grown. One per caller (not
// shared between threads).
struct VoxelWorkspace {
  struct Acc {
    float x, y, z, nx, ny, nz;
    std::uint32_t r, g, b, count;
  };
  // Dense grid over the finite points' bounding box: cell -> voxel id + `stamp`; an entry below
  // `stamp` was written by an earlier call and means "empty", so no clearing between calls.
  std::vector<std::uint32_t> cells;
  std::uint32_t stamp = 1;
  std::vector<Acc> acc;
  std::vector<std::uint8_t> sensor;
};
// The same result as voxel_grid(in, leaf, out), bit for bit: a dense grid when the bounding
// box has at most kVoxelDenseMaxCells cells (and not many more than points), else the hashed
// grid of voxel_grid_hash().
void voxel_grid(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out, VoxelWorkspace& ws);
inline constexpr std::size_t kVoxelDenseMaxCells = std::size_t{1} << 22;
// The hashed grid alone (open addressing on the 3 x 21-bit voxel key), the fallback for large
// boxes; tests compare it with the dense path.
void voxel_grid_hash(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out);
// The same through pcl::VoxelGrid (centroid per voxel), for comparison.
void voxel_grid_pcl(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out);

struct NormalOptions {
  float radius = 0.015f;   // neighbourhood radius [m]
  int k = 0;               // > 0: the k nearest within radius instead of all within radius
  int min_neighbours = 3;  // fewer (the point itself included): the point is dropped
  int threads = 0;         // 0: all OpenMP threads
  bool avx2 = true;        // scan 8 candidates at a time where the CPU has AVX2 (same normals)
};
// Normals by PCA of the neighbourhood (own uniform grid, cell size = radius), oriented towards
// the viewpoint of the sensor that saw each point. Points without a normal are dropped.
void normals_grid(sdk::PointCloud& cloud, const NormalOptions& opt);
// The same through pcl::NormalEstimationOMP (kd-tree), then oriented per sensor.
void normals_pcl(sdk::PointCloud& cloud, const NormalOptions& opt);
// Flips every normal so that n · (viewpoint[sensor] − p) >= 0.
void orient_normals(sdk::PointCloud& cloud);

// pcl::MovingLeastSquares smoothing (polynomial `order`, search `radius`), with normals,
// oriented per sensor afterwards.
void mls(const sdk::PointCloud& in, float radius, int order, sdk::PointCloud& out);

// Mutual occlusion of several tracked objects (docs/multi-object.md): another object as the box
// around its model's surface (object frame), grown by `margin` on every side.
struct OccluderBox {
  double centre[3] = {0, 0, 0};
  double half[3] = {0, 0, 0};
};
OccluderBox occluder_box(const sdk::ObjectModel& model, double margin);
// Marks (hidden[i] = 1) the surface points of `model` at `pose` (world) that some viewpoint faces
// (n · (c − p) > 0; every viewpoint when the surface has no normals) but that every viewpoint
// facing them sees through one of the `occluders` (box, world pose): points a camera could see
// but for another object. No viewpoints: the camera at the origin. Returns the count.
std::size_t hidden_points(const sdk::ObjectModel& model, const sdk::Pose& pose,
                          const std::vector<std::array<float, 3>>& viewpoints,
                          const std::vector<std::pair<OccluderBox, sdk::Pose>>& occluders,
                          std::vector<std::uint8_t>& hidden);

// The viewpoint of point i: viewpoints[sensor[i]], else viewpoints[0], else the origin.
void viewpoint_of(const sdk::PointCloud& c, std::size_t i, float out[3]);

}  // namespace tpsc::pre
