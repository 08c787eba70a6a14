// The real-data sequence builder: cut one labelled object (its real points, colours and sensor
// noise) out of a labelled RGB-D scene (mOSD: field `label`), and move it along a known
// trajectory inside the rest of the real scene. Segment 1: free 6-DoF motion that ends resting
// on the table; segment 2: sliding on the table plane (x, y, yaw). Every frame is re-rendered
// through a z-buffer with the camera's intrinsics (fitted to the organized scene), so the moved
// object hides what is behind it. Ground truth is exact by construction.
//
// Frames: the world frame is the table's: origin where the camera's optical axis meets the table,
// z up (the table normal, towards the camera side), x along the camera's x projected onto the
// table. The object frame, at rest, has the world's axes and its origin at the centre of the
// object's bounding box (half its height above the table); at rest world_from_object is a pure
// translation (x, y, h/2), and the declared bottom face lies at z = -h/2.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"
#include "tpsc/sequence/sequence.h"

namespace tpsc::seq {

struct BuildOptions {
  std::string scene;                  // labelled organized PCD (label x y z rgba)
  std::uint32_t label = 20;           // the object to move
  std::uint32_t table_label_max = 9;  // labels 1..this are the table (mOSD)
  std::string out_dir;                // gets frames/, groundtruth.txt, cameras.yaml, model.pcd
  int frames_free = 60;               // segment 1 (6-DoF)
  int frames_slide = 60;              // segment 2 (on the table)
  double rate_hz = 30.0;
  double lift = 0.05;       // start height above the rest pose [m]
  double tilt_deg = 20.0;   // start roll / pitch magnitude
  double yaw_deg = 40.0;    // yaw turned over each segment
  double travel = 0.06;     // distance moved in x/y over each segment [m]
  double wobble_deg = 8.0;  // roll/pitch oscillation amplitude in segment 1
  // Frame encoding: "binary" (default; read by a direct parse, ~1 ms per 640x480 frame) or
  // "binary_compressed" (LZF, ~3x smaller files, slower to decode).
  std::string format = "binary";
};

struct BuildResult {
  std::vector<TimedPose> groundtruth;  // world_from_object per frame
  sdk::Pose world_from_camera;
  sdk::PointCloud model;            // object frame, real colours, normals (outward = to sensor)
  std::vector<std::string> frames;  // written files
  sdk::Primitive table;             // in the world frame
  double table_rms = 0.0;           // RMS of the table's inliers [m]
  std::vector<sdk::Primitive> model_primitives;  // fitted + the unseen bottom face, object frame
};

// Builds the sequence in memory and writes it to options.out_dir (when not empty), including
// model.yaml: the primitives fitted to the object's points, plus the face the scan never saw (the
// contact face `bottom`, z = -h/2 in the object frame) and the environment constraint
// {model: bottom, scene: support, type: coincident}.
bool build_sequence(const BuildOptions& options, BuildResult& out, std::string& error);

}  // namespace tpsc::seq
