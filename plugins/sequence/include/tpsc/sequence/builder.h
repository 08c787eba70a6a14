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
//
// Path mode (BuildOptions::frames > 0) replaces the two segments by a long motion for the
// robustness corpus: straight runs between random waypoints on the table (deterministic from
// path_seed), each starting and ending at rest with a smooth speed profile, turning about z; with
// optional holds at stops, a lift-off in the middle, pose jumps, dropped frames and an occluding
// board. Every built sequence also gets frames.txt ("stamp file" per written frame) and
// events.yaml (what happens at which recorded frame, and the ground truth's speed).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"
#include "tpsc/sequence/sequence.h"

namespace tpsc::seq {

// The sequence builder's output version: bumped whenever the same BuildOptions give other frames
// or ground truth (corpus builds record it, so that a changed builder rebuilds their entries).
constexpr int kBuilderVersion = 3;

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

  // Path mode (frames > 0): `frames` recorded frames along waypoints instead of the two segments.
  struct Jump {
    int frame = 0;     // recorded frame at which the pose jumps
    double cm = 0.0;   // horizontal jump [cm], in a direction that keeps the object on the table
    double deg = 0.0;  // yaw jump [deg]
  };
  int frames = 0;
  double speed_mm = 10.0;  // mean translation per moving frame [mm]
  double speed_deg = 2.0;  // mean yaw turned per moving frame [deg]
  std::uint64_t path_seed = 1;
  int hold = 0;           // frames held still at every second stop
  double lift_off = 0.0;  // > 0: the run around the middle frame is lifted this high [m]
  std::vector<Jump> jumps;
  // Any mode: recorded frames that are not written (a frame drop: the stamps jump), and the
  // recorded frames [occluder_first, occluder_last] during which a board sweeps in front of the
  // object (occluder_first < 0: none).
  std::vector<int> drop;
  int occluder_first = -1, occluder_last = -1;
};

// What happens when in a built sequence, written as events.yaml (frame numbers are recorded
// frames: frame = round(stamp * rate_hz); dropped ones are never written). Speeds are over the
// recorded ground truth's consecutive frames, jump frames and held frames left out.
struct SequenceEvents {
  double rate_hz = 30;
  int frames = 0;  // recorded (written = frames - drops.size())
  struct Jump {
    int frame;
    double cm, deg;
  };
  std::vector<Jump> jumps;
  std::vector<int> drops;
  int lift_first = -1, lift_last = -1, occlusion_first = -1, occlusion_last = -1;
  double mean_mm = 0, max_mm = 0, mean_deg = 0, max_deg = 0;
  // Additions: frames whose pose equals the previous frame's, and the lift's height [m].
  struct Hold {
    int first, last;
  };
  std::vector<Hold> holds;
  double lift_height = 0;
};

// "FRAME:CM:DEG", "F1,F2,...", "FROM:TO" (the make-sequence options); false with a one-line error.
bool parse_jump(const std::string& text, BuildOptions::Jump& out, std::string& error);
bool parse_frame_list(const std::string& text, std::vector<int>& out, std::string& error);
bool parse_frame_range(const std::string& text, int& first, int& last, std::string& error);

struct BuildResult {
  std::vector<TimedPose> groundtruth;  // world_from_object per frame
  sdk::Pose world_from_camera;
  sdk::PointCloud model;            // object frame, real colours, normals (outward = to sensor)
  std::vector<std::string> frames;  // written files
  sdk::Primitive table;             // in the world frame
  double table_rms = 0.0;           // RMS of the table's inliers [m]
  std::vector<sdk::Primitive> model_primitives;  // fitted + the unseen bottom face, object frame
  // Additions.
  std::vector<int> recorded;       // recorded frame index of each ground-truth pose / written frame
  std::vector<int> object_pixels;  // per written frame: pixels that show the object
  SequenceEvents events;
  std::string note;  // one line about a fallback taken (e.g. default intrinsics), or empty
};

// Builds the sequence in memory and writes it to options.out_dir (when not empty), including
// model.yaml: the primitives fitted to the object's points, plus the face the scan never saw (the
// contact face `bottom`, z = -h/2 in the object frame) and the environment constraint
// {model: bottom, scene: support, type: coincident}.
bool build_sequence(const BuildOptions& options, BuildResult& out, std::string& error);

}  // namespace tpsc::seq
