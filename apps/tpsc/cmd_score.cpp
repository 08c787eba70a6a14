// tpsc score GT EST [--json] [--max-dt S] [--symmetry-axis x,y,z]...
// Scores any two TUM trajectory files (association by timestamp), method.md §9.
#include <cstdio>
#include <memory>
#include <sstream>

#include "common.h"
#include "tpsc/evaluation/score.h"

namespace {

struct ScoreArgs {
  std::string gt, est;
  bool json = false;
  double max_dt = 0.02;
  std::vector<std::string> sym_axes;
};

tpsc::sdk::Vec3 parse_axis(const std::string& s) {
  std::stringstream ss(s);
  tpsc::sdk::Vec3 v{};
  char c = 0;
  if (!(ss >> v[0] >> c >> v[1] >> c >> v[2]) || c != ',')
    throw std::invalid_argument("--symmetry-axis '" + s + "': expected x,y,z");
  return v;
}

tpsc::cli::CommandRegistrar reg("score", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<ScoreArgs>();
  auto* sub = app.add_subcommand("score", "Score an estimated TUM trajectory against ground truth");
  sub->add_option("gt", a->gt, "Ground-truth TUM file (t tx ty tz qx qy qz qw)")->required();
  sub->add_option("est", a->est, "Estimated TUM file")->required();
  sub->add_flag("--json", a->json, "Print the metrics as JSON");
  sub->add_option("--max-dt", a->max_dt, "Association window [s] (default 0.02)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--symmetry-axis", a->sym_axes,
                  "Object-frame rotational symmetry axis x,y,z (repeatable); rotation about it "
                  "is reported apart, not as error");
  sub->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&] {
      namespace ev = tpsc::eval;
      ev::Symmetry sym;
      for (const auto& s : a->sym_axes) sym.rotation_axes.push_back(parse_axis(s));
      const auto gt = ev::read_tum(a->gt);
      const auto est = ev::read_tum(a->est);
      const ev::ScoreResult r = ev::score(gt, est, sym, a->max_dt);
      if (a->json) {
        std::string j = ev::summary_json(r.summary);
        j.pop_back();
        j += ",\"gt_poses\":" + std::to_string(r.gt_poses) +
             ",\"est_poses\":" + std::to_string(r.est_poses) + "}";
        std::printf("%s\n", j.c_str());
      } else {
        std::printf("ground truth      %s (%zu poses)\nestimate          %s (%zu poses)\n",
                    a->gt.c_str(), r.gt_poses, a->est.c_str(), r.est_poses);
        std::printf("associated        %d (max dt %.3f s)\n", r.summary.frames, a->max_dt);
        std::fputs(ev::summary_text(r.summary).c_str(), stdout);
      }
      if (r.summary.frames == 0) {
        tpsc::cli::print_error("no pose of " + a->est + " has a ground-truth stamp within " +
                               std::to_string(a->max_dt) + " s");
        return static_cast<int>(tpsc::cli::kRuntimeError);
      }
      return static_cast<int>(tpsc::cli::kOk);
    });
  });
});

}  // namespace
