// tpsc model fit CLOUD_OR_MESH --out MODEL.yaml
// Primitive decomposition of a model cloud or mesh (planes and cylinders by PCL sample consensus,
// the paper's Fig. 2) written as a model file (docs/models.md) with its surface sample.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "common.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/fit.h"

namespace {
namespace fs = std::filesystem;

struct FitArgs {
  std::string input, out, name;
  double distance = 0.006, min_radius = 0.01, max_radius = 0.15, leaf = 0.003;
  double surface_leaf = 0.005, mesh_spacing = 0.002;
  int max_primitives = 8;
  bool no_planes = false, no_cylinders = false;
  std::vector<double> viewpoint;
  long long label = -1;
};

tpsc::cli::CommandRegistrar reg("model", [](CLI::App& app, int& rc) {
  auto* model = app.add_subcommand("model", "Object model tools");
  model->require_subcommand(1);
  auto a = std::make_shared<FitArgs>();
  auto* fit = model->add_subcommand("fit",
                                    "Fit planes and cylinders to a model cloud (PCD/PLY) or mesh "
                                    "(PLY/OBJ/STL) and write a model file");
  fit->add_option("input", a->input, "Model cloud (.pcd/.ply) or mesh (.ply/.obj/.stl)")
      ->required();
  fit->add_option("--out,-o", a->out, "Model file to write (YAML); the surface goes beside it")
      ->required();
  fit->add_option("--name", a->name, "Model name (default: the output file's stem)");
  fit->add_option("--label", a->label,
                  "Use only the points of this `label` value (labelled scans)");
  fit->add_option("--distance", a->distance, "Inlier distance [m] (default 0.006)")
      ->check(CLI::PositiveNumber);
  fit->add_option("--min-radius", a->min_radius, "Smallest cylinder radius [m] (default 0.01)");
  fit->add_option("--max-radius", a->max_radius, "Largest cylinder radius [m] (default 0.15)");
  fit->add_option("--leaf", a->leaf, "Voxel size before fitting [m] (default 0.003; 0 = none)");
  fit->add_option("--surface-leaf", a->surface_leaf,
                  "Voxel size of the written surface sample [m] (default 0.005)");
  fit->add_option("--mesh-spacing", a->mesh_spacing,
                  "Point spacing when sampling a mesh [m] (default 0.002)");
  fit->add_option("--max-primitives", a->max_primitives,
                  "At most this many primitives (default 8)");
  fit->add_flag("--no-planes", a->no_planes, "Fit cylinders only");
  fit->add_flag("--no-cylinders", a->no_cylinders, "Fit planes only");
  fit->add_option(
         "--viewpoint", a->viewpoint,
         "Sensor position x y z: normals point to it (a single-view scan); default: outward "
         "from the centroid (a full model)")
      ->expected(3);
  fit->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&] {
      namespace seq = tpsc::seq;
      std::string err;
      tpsc::sdk::PointCloud cloud;
      if (a->label >= 0) {
        seq::LoadedCloud lc;
        if (!seq::load_cloud(a->input, lc, err)) throw std::runtime_error(err);
        if (lc.label.empty())
          throw std::runtime_error(a->input + ": --label given but the file has no 'label' field");
        for (std::size_t i = 0; i < lc.cloud.size(); ++i) {
          if (lc.label[i] != static_cast<std::uint32_t>(a->label)) continue;
          cloud.xyz.insert(cloud.xyz.end(), &lc.cloud.xyz[3 * i], &lc.cloud.xyz[3 * i + 3]);
          if (lc.cloud.has_colors())
            cloud.rgb.insert(cloud.rgb.end(), &lc.cloud.rgb[3 * i], &lc.cloud.rgb[3 * i + 3]);
        }
        if (cloud.empty())
          throw std::runtime_error(a->input + ": no point has label " + std::to_string(a->label));
      } else if (!seq::load_cloud_or_mesh(a->input, a->mesh_spacing, cloud, err)) {
        throw std::runtime_error(err);
      }
      seq::FitOptions o;
      o.planes = !a->no_planes;
      o.cylinders = !a->no_cylinders;
      o.distance = a->distance;
      o.min_radius = a->min_radius;
      o.max_radius = a->max_radius;
      o.leaf = a->leaf;
      o.max_primitives = a->max_primitives;
      if (a->viewpoint.size() == 3)
        o.viewpoint = std::array<float, 3>{static_cast<float>(a->viewpoint[0]),
                                           static_cast<float>(a->viewpoint[1]),
                                           static_cast<float>(a->viewpoint[2])};
      seq::FitResult r;
      if (!seq::fit_primitives(cloud, o, r, err)) throw std::runtime_error(a->input + ": " + err);
      // Surface sample: the fitted points (normals oriented as above), thinned.
      const tpsc::sdk::PointCloud surface = seq::downsample(r.cloud, a->surface_leaf);
      const std::string name = a->name.empty() ? fs::path(a->out).stem().string() : a->name;
      if (!seq::write_model_yaml(a->out, name, a->input, r, surface, err))
        throw std::runtime_error(err);
      std::printf("%s: %zu points -> %zu primitives\n", a->input.c_str(), r.cloud.size(),
                  r.primitives.size());
      for (const auto& p : r.primitives) {
        if (p.kind == tpsc::sdk::PrimitiveKind::Plane)
          std::printf(
              "  %-10s plane     n=(%+.3f %+.3f %+.3f)  %.1f x %.1f mm  %5d inliers  rms %.2f mm\n",
              p.name.c_str(), p.direction[0], p.direction[1], p.direction[2], 2e3 * p.half_u,
              2e3 * p.half_v, p.inliers, 1e3 * p.fit_rms);
        else
          std::printf(
              "  %-10s cylinder  a=(%+.3f %+.3f %+.3f)  r=%.1f mm h=%.1f mm  %5d inliers  rms %.2f "
              "mm\n",
              p.name.c_str(), p.direction[0], p.direction[1], p.direction[2], 1e3 * p.radius,
              1e3 * (p.h_max - p.h_min), p.inliers, 1e3 * p.fit_rms);
      }
      std::printf("wrote %s (surface: %zu points)\n", a->out.c_str(), surface.size());
      return static_cast<int>(tpsc::cli::kOk);
    });
  });
});

}  // namespace
