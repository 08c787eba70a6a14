// tpsc make-sequence SCENE.pcd --label L --out DIR
// Builds a real-data tracking sequence: one labelled object of a real RGB-D scene (mOSD) moved
// along a known trajectory (6-DoF, then sliding on the table) inside the rest of the scene.
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.h"
#include "tpsc/sequence/builder.h"

namespace {

tpsc::cli::CommandRegistrar reg("make-sequence", [](CLI::App& app, int& rc) {
  auto o = std::make_shared<tpsc::seq::BuildOptions>();
  auto* sub = app.add_subcommand("make-sequence",
                                 "Move a labelled real object through its real scene along a known "
                                 "trajectory: PCD frames + TUM ground truth");
  sub->add_option("scene", o->scene,
                  "Labelled organized scene (.pcd with a `label` field, e.g. mOSD)")
      ->required();
  sub->add_option("--label", o->label, "Label of the object to move (default 20)");
  sub->add_option(
         "--out,-o", o->out_dir,
         "Output directory (frames/, groundtruth.txt, cameras.yaml, model.pcd, model.yaml)")
      ->required();
  sub->add_option("--frames-free", o->frames_free, "Frames of segment 1, free 6-DoF (default 60)");
  sub->add_option("--frames-slide", o->frames_slide,
                  "Frames of segment 2, sliding on the table (default 60)");
  sub->add_option("--rate", o->rate_hz, "Frame rate [Hz] (default 30)")->check(CLI::PositiveNumber);
  sub->add_option("--lift", o->lift, "Start height above the table [m] (default 0.05)");
  sub->add_option("--tilt", o->tilt_deg, "Start roll/pitch [deg] (default 20)");
  sub->add_option("--yaw", o->yaw_deg, "Yaw turned per segment [deg] (default 40)");
  sub->add_option("--travel", o->travel, "Distance moved per segment [m] (default 0.06)");
  sub->add_option("--wobble", o->wobble_deg,
                  "Roll/pitch oscillation in segment 1 [deg] (default 8)");
  sub->add_option("--format", o->format,
                  "Frame encoding: binary (default, fastest to read) or binary_compressed")
      ->check(CLI::IsMember({"binary", "binary_compressed"}));
  sub->add_option("--frames", o->frames,
                  "Path mode: this many frames along random waypoints over the table instead of "
                  "the two segments");
  sub->add_option("--speed-mm", o->speed_mm,
                  "Path mode: mean translation per moving frame [mm] (default 10)");
  sub->add_option("--speed-deg", o->speed_deg,
                  "Path mode: mean yaw per moving frame [deg] (default 2)");
  sub->add_option("--path-seed", o->path_seed, "Path mode: waypoint seed (default 1)");
  sub->add_option("--hold", o->hold, "Path mode: hold still N frames at every second stop");
  sub->add_option("--lift-off", o->lift_off,
                  "Path mode: lift the run around the middle frame H m off the table (e.g. 0.06)");
  auto jumps = std::make_shared<std::vector<std::string>>();
  auto drops = std::make_shared<std::string>();
  auto occluder = std::make_shared<std::string>();
  sub->add_option("--jump", *jumps,
                  "Path mode, repeatable: FRAME:CM:DEG, the pose jumps CM cm sideways and DEG deg "
                  "about z at FRAME");
  sub->add_option("--drop", *drops, "F1,F2,...: frames recorded but not written (stamps jump)");
  sub->add_option("--occluder", *occluder,
                  "FROM:TO: a board sweeps in front of the object over these frames");
  sub->callback([o, jumps, drops, occluder, &rc] {
    tpsc::cli::guarded(rc, [&] {
      std::string perr;
      for (const auto& j : *jumps) {
        tpsc::seq::BuildOptions::Jump jump;
        if (!tpsc::seq::parse_jump(j, jump, perr)) throw std::invalid_argument("--jump: " + perr);
        o->jumps.push_back(jump);
      }
      if (!drops->empty() && !tpsc::seq::parse_frame_list(*drops, o->drop, perr))
        throw std::invalid_argument("--drop: " + perr);
      if (!occluder->empty() &&
          !tpsc::seq::parse_frame_range(*occluder, o->occluder_first, o->occluder_last, perr))
        throw std::invalid_argument("--occluder: " + perr);
      tpsc::seq::BuildResult r;
      std::string err;
      if (!tpsc::seq::build_sequence(*o, r, err)) {
        // The options' own checks ("make-sequence: ...") are usage errors (exit 2).
        if (err.rfind("make-sequence:", 0) == 0) throw std::invalid_argument(err);
        throw std::runtime_error(err);
      }
      if (!r.note.empty()) std::fprintf(stderr, "tpsc: note: %s\n", r.note.c_str());
      std::printf("%s: label %u, %zu model points, table rms %.2f mm\n", o->scene.c_str(), o->label,
                  r.model.size(), 1e3 * r.table_rms);
      std::printf(
          "wrote %zu frames to %s/frames, %s/groundtruth.txt, cameras.yaml, model.pcd, "
          "model.yaml, events.yaml\n",
          r.frames.size(), o->out_dir.c_str(), o->out_dir.c_str());
      std::printf(
          "run: tpsc run pipelines/pcd_sequence.yaml --set source.cameras=%s/cameras.yaml "
          "--set source.groundtruth=%s/groundtruth.txt --set model.file=%s/model.yaml\n",
          o->out_dir.c_str(), o->out_dir.c_str(), o->out_dir.c_str());
      return static_cast<int>(tpsc::cli::kOk);
    });
  });
});

}  // namespace
