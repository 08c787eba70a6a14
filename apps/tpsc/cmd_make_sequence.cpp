// tpsc make-sequence SCENE.pcd --label L --out DIR
// Builds a real-data tracking sequence: one labelled object of a real RGB-D scene (mOSD) moved
// along a known trajectory (6-DoF, then sliding on the table) inside the rest of the scene.
#include <cstdio>
#include <memory>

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
  sub->callback([o, &rc] {
    tpsc::cli::guarded(rc, [&] {
      tpsc::seq::BuildResult r;
      std::string err;
      if (!tpsc::seq::build_sequence(*o, r, err)) throw std::runtime_error(err);
      std::printf("%s: label %u, %zu model points, table rms %.2f mm\n", o->scene.c_str(), o->label,
                  r.model.size(), 1e3 * r.table_rms);
      std::printf(
          "wrote %zu frames to %s/frames, %s/groundtruth.txt, cameras.yaml, model.pcd, "
          "model.yaml\n",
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
