// A small analytic RGB-D scene for tests: a table top (z = 0, 1.6 m x 1.2 m)
// with a coloured box on it, seen by N cameras (Kinect-v2-like 512x424) placed around the table.
// Not the project's synthetic sensor (plugins/synthetic); this one exists so that preprocessing
// and likelihood can be tested and measured on their own.
#pragma once

#include <array>
#include <cstdint>

#include "tpsc/sdk/types.h"

namespace tpsc::test_scene {

struct BoxScene {
  int cameras = 3;
  int width = 512, height = 424;
  std::array<double, 3> box_size{0.2, 0.1, 0.07};  // full sizes [m]
  sdk::Pose world_from_box{{0.0, 0.0, 0.035}, {0.0, 0.0, 0.0, 1.0}};
  double camera_distance = 1.2;  // horizontal, from the table centre
  double camera_height = 0.9;
  double noise = 0.0;  // axial noise sigma at 1 m [m], grows with z^2
  std::uint64_t seed = 1;
};

// Per-camera clouds in camera frames; pixels that hit nothing are NaN (as a real sensor's
// organised cloud), so a view holds width*height points.
sdk::RgbdFrame render(const BoxScene& scene, int index = 0);

// The box's surface sampled on a grid of `spacing`, in the box frame, with outward normals and
// the same face colours as render().
sdk::ObjectModel box_model(const std::array<double, 3>& size, double spacing);

// Face colours (+x, -x, +y, -y, +z, -z) and the table's colour.
std::array<std::uint8_t, 3> face_color(int face);
std::array<std::uint8_t, 3> table_color();

}  // namespace tpsc::test_scene
