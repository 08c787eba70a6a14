// CPU/GPU parity: the same particles and frame give the same D (tolerance 1e-5, observed ~1e-7:
// the GPU rounds every float operation as the CPU does, only the order of the final sums
// differs), and the same sequence gives the same trajectory (tolerance 1 mm / 0.1 degree).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "fixture.h"
#include "tpsc/cuda_plugin/cuda_plugin.h"
#include "tpsc/filter/particle_filter.h"
#include "tpsc/likelihood/likelihood.h"

namespace {

using namespace tpsc;
using cuda_plugin::Variant;

struct Case {
  Variant variant;
  bool normals, colors;
  const char* name;
};

// structure: 0 exact grid, 1 field, 2 field on a scene too wide for it (both fall back to the
// exact grid). clutter 0 keeps the field's bounding box (the table) under the 64 MB cap.
void check_distances(int structure) {
  const sdk::ObjectModel model = test::box_model();
  const sdk::Pose pose = test::pose_rpy(0.05, 0.02, 0.1, 0.3, -0.2, 0.9);
  const Case cases[] = {{Variant::Point, true, true, "point"},
                        {Variant::Color, true, true, "color"},
                        {Variant::Fused, true, true, "fused"},
                        {Variant::Point, false, true, "point, scene without normals"},
                        {Variant::Fused, true, false, "fused, scene without colours"}};
  const char* tag = structure == 0 ? "exact" : (structure == 1 ? "field" : "field>cap");
  for (const Case& c : cases) {
    const int clutter = structure == 1 ? 0 : 20000;
    sdk::PointCloud scene = test::make_scene(pose, 60, 300, clutter, 4, c.normals, c.colors);
    if (structure == 1) {  // a non-finite point and an exact duplicate (a tie) as well
      scene.xyz[3 * 7 + 1] = std::nanf("");
      for (int k = 0; k < 3; ++k) scene.xyz[3 * 20 + k] = scene.xyz[3 * 21 + k];
    }
    // 5000 particles: one warp per particle; 3000: split over 2 warps (132 SMs); the filter
    // tests below (200-400 particles) split each particle over 16 warps.
    const std::size_t np = (&c == &cases[0]) ? 5000 : 3000;
    sdk::ParticleSet ps = test::particles_around(pose, np, 0.01, 0.08, 9);
    ps.t[0] = 50.0f;  // far away: nothing within r, D = 1
    cuda::LikelihoodParams gp;
    gp.alpha_c = 0.3;
    gp.field = structure != 0;
    cuda_plugin::CudaLikelihoodModel gpu(c.variant, gp);
    gpu.set_model(model);
    gpu.prepare(scene);
    sdk::LikelihoodModel::Result rg, rc;
    gpu.evaluate(ps, rg);
    lik::Likelihood cpu(cuda_plugin::to_cpu(c.variant), gpu.cpu_settings());
    cpu.set_model(model);
    cpu.prepare(scene);
    cpu.evaluate(ps, rc);
    EXPECT_EQ(gpu.field_active(), structure == 1) << c.name;
    EXPECT_EQ(cpu.active_structure() == lik::Structure::Field, structure == 1) << c.name;
    ASSERT_EQ(rg.distance.size(), ps.size());
    double max_d = 0, max_ll = 0, mean = 0;
    int above = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      const double d = std::fabs(double(rg.distance[i]) - rc.distance[i]);
      max_d = std::max(max_d, d);
      max_ll = std::max(max_ll, std::fabs(double(rg.log_likelihood[i]) - rc.log_likelihood[i]));
      mean += rc.distance[i] / ps.size();
      if (d >= 1e-5) ++above;
    }
    std::printf(
        "parity %-9s %-32s max |dD| = %.3g, max |dlogL| = %.3g, mean D = %.3f, evals %llu / "
        "%llu\n",
        tag, c.name, max_d, max_ll, mean, static_cast<unsigned long long>(rg.point_evaluations),
        static_cast<unsigned long long>(rc.point_evaluations));
    EXPECT_EQ(above, 0) << c.name;
    EXPECT_EQ(rg.point_evaluations, rc.point_evaluations) << c.name;
    EXPECT_EQ(rg.distance[0], 1.0f) << c.name;
    EXPECT_GT(mean, 0.05) << "particles must not all be perfect";
    EXPECT_LT(mean, 0.95) << "particles must not all miss";
  }
}

TEST(CudaParity, SameParticlesAndFrameGiveTheSameDistances) {
  TPSC_REQUIRE_GPU();
  check_distances(0);
}

TEST(CudaParity, FieldSameParticlesAndFrameGiveTheSameDistances) {
  TPSC_REQUIRE_GPU();
  check_distances(1);
}

TEST(CudaParity, FieldTooLargeFallsBackToTheExactGridLikeTheCpu) {
  TPSC_REQUIRE_GPU();
  check_distances(2);
}

// The GPU field holds, cell for cell, the CPU FieldGrid's candidate (as an original index),
// for several radii and cell sizes, with NaN points and duplicated points (ties).
TEST(CudaField, CellsAreTheCpuFieldCandidates) {
  TPSC_REQUIRE_GPU();
  const sdk::Pose pose = test::pose_rpy(-0.03, 0.04, 0.12, 0.5, 0.1, -0.7);
  sdk::PointCloud scene = test::make_scene(pose, 50, 200, 0, 17);
  for (int i = 0; i < 40; ++i) scene.xyz[3 * (13 * i + 5) + (i % 3)] = std::nanf("");
  for (int i = 0; i < 40; ++i)
    for (int k = 0; k < 3; ++k) scene.xyz[3 * (11 * i + 900) + k] = scene.xyz[3 * (11 * i + 1) + k];
  cuda::Stream stream;
  struct RH {
    float r, h;
  };
  for (const RH rh : {RH{0.01f, 0.005f}, RH{0.01f, 0.0025f}, RH{0.02f, 0.007f}}) {
    lik::FieldGrid cpu;
    ASSERT_TRUE(
        cpu.build(scene.xyz.data(), scene.size(), rh.r, rh.h, std::size_t{1} << 30, 2, false));
    cuda::SceneGrid gpu;
    ASSERT_TRUE(gpu.build_field(scene, rh.r, rh.h, std::size_t{1} << 30, 8, 8, stream.get()));
    std::vector<std::uint32_t> idx;
    int dims[3];
    gpu.field_cells(idx, dims, stream.get());
    ASSERT_EQ(dims[0], cpu.nx());
    ASSERT_EQ(dims[1], cpu.ny());
    ASSERT_EQ(dims[2], cpu.nz());
    std::vector<std::uint32_t> orig(cpu.slots());
    for (std::size_t i = 0; i < scene.size(); ++i)
      if (cpu.slot_of_point()[i] != lik::FieldGrid::kNone) orig[cpu.slot_of_point()[i]] = i;
    const std::size_t nc = static_cast<std::size_t>(dims[0]) * dims[1] * dims[2];
    ASSERT_EQ(idx.size(), nc);
    std::size_t differ = 0, occupied = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      const std::uint32_t k = cpu.cells()[c];
      const std::uint32_t want = k == lik::FieldGrid::kNone ? 0xFFFFFFFFu : orig[k];
      differ += idx[c] != want;
      occupied += k != lik::FieldGrid::kNone;
    }
    std::printf("field cells r = %g h = %g: %zu cells, %zu with a candidate, %zu differ\n", rh.r,
                rh.h, nc, occupied, differ);
    EXPECT_EQ(differ, 0u);
    EXPECT_GT(occupied, nc / 50);
  }
  // Only NaN points: an empty field (every query: nothing within r).
  sdk::PointCloud nan_cloud;
  nan_cloud.xyz.assign(9, std::nanf(""));
  cuda::SceneGrid g;
  EXPECT_TRUE(g.build_field(nan_cloud, 0.01f, 0.0f, 1u << 26, 8, 8, stream.get()));
  std::vector<std::uint32_t> idx;
  int dims[3];
  g.field_cells(idx, dims, stream.get());
  EXPECT_TRUE(idx.empty());
}

TEST(CudaParity, ColourWeightChangesTakeEffect) {
  TPSC_REQUIRE_GPU();
  const sdk::ObjectModel model = test::box_model();
  const sdk::Pose pose = test::pose_rpy(0.0, 0.0, 0.1, 0.0, 0.0, 0.4);
  const sdk::PointCloud scene = test::make_scene(pose, 40, 100, 1000, 6);
  const sdk::ParticleSet ps = test::particles_around(pose, 200, 0.01, 0.1, 3);
  cuda_plugin::CudaLikelihoodModel gpu(Variant::Fused);
  gpu.set_model(model);
  gpu.prepare(scene);
  for (double a : {0.0, 0.6, 1.0}) {
    gpu.set_color_weight(a);
    sdk::LikelihoodModel::Result rg, rc;
    gpu.evaluate(ps, rg);
    lik::Likelihood cpu(lik::Variant::Fused, gpu.cpu_settings());
    cpu.set_model(model);
    cpu.prepare(scene);
    cpu.evaluate(ps, rc);
    for (std::size_t i = 0; i < ps.size(); ++i)
      ASSERT_NEAR(rg.distance[i], rc.distance[i], 1e-5) << "alpha_c " << a << " particle " << i;
  }
}

// A box moving on the table (2 mm and 1 degree per frame), seen with clutter.
std::vector<sdk::Pose> trajectory(int frames) {
  std::vector<sdk::Pose> out;
  for (int f = 0; f < frames; ++f)
    out.push_back(test::pose_rpy(0.002 * f, 0.001 * f, 0.1, 0.0, 0.0, 0.3 + 0.0175 * f));
  return out;
}

// host_likelihood: the GPU filter gets the CPU likelihood (no device facet: weighed on the host).
void compare_trajectories(const filter::FilterOptions& o, Variant v, int frames, bool field = false,
                          bool host_likelihood = false) {
  const sdk::ObjectModel model = test::box_model();
  const auto gt = trajectory(frames);
  cuda::LikelihoodParams lp;
  lp.alpha_c = 0.3;  // fused: the pipelines' colour weight
  lp.field = field;
  auto glik = std::make_shared<cuda_plugin::CudaLikelihoodModel>(v, lp);
  std::shared_ptr<sdk::LikelihoodModel> gpu_lik = glik;
  if (host_likelihood)
    gpu_lik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(cuda_plugin::to_cpu(v),
                                                                  glik->cpu_settings());
  cuda_plugin::CudaParticleFilter gpu(o, gpu_lik);
  EXPECT_EQ(gpu.device_likelihood(), !host_likelihood);
  auto clik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(cuda_plugin::to_cpu(v),
                                                                  glik->cpu_settings());
  filter::ParticleFilter cpu(o, clik);
  gpu.set_model(model);
  cpu.set_model(model);
  gpu.initialize(gt[0]);
  cpu.initialize(gt[0]);
  double worst_t = 0, worst_r = 0, err_t = 0;
  for (int f = 0; f < frames; ++f) {
    // The field needs a bounding box under its cap: no room clutter then.
    const sdk::PointCloud scene = test::make_scene(gt[f], 50, 150, field ? 0 : 3000, 100 + f);
    const sdk::Estimate eg = gpu.step(f, 0.1 * f, &scene, nullptr);
    const sdk::Estimate ec = cpu.step(f, 0.1 * f, &scene, nullptr);
    double dt = 0, e = 0;
    for (int k = 0; k < 3; ++k) {
      dt += std::pow(eg.world_from_object.t[k] - ec.world_from_object.t[k], 2);
      e += std::pow(ec.world_from_object.t[k] - gt[f].t[k], 2);
    }
    const auto& a = eg.world_from_object.q;
    const auto& b = ec.world_from_object.q;
    const double dq = Eigen::Quaterniond(a[3], a[0], a[1], a[2])
                          .angularDistance(Eigen::Quaterniond(b[3], b[0], b[1], b[2]));
    worst_t = std::max(worst_t, std::sqrt(dt));
    worst_r = std::max(worst_r, dq);
    err_t = std::max(err_t, std::sqrt(e));
    EXPECT_EQ(eg.particles, ec.particles) << "frame " << f;
    EXPECT_EQ(eg.state, ec.state) << "frame " << f;
    // The field's candidate distance jumps at cell boundaries, so the one-ulp differences of the
    // two predictions (GPU vs CPU sin/cos/log, see PredictionUsesTheCpuDrawsAndProjection) can
    // move a model point into the next cell and change a particle's D by ~1e-3; resampling then
    // amplifies it: the filters agree closely for the first frames only (H100: to frame 11),
    // afterwards both track independently. Same particles still give bit-identical D (above).
    if (!field || f < 8) {
      EXPECT_NEAR(eg.best_likelihood, ec.best_likelihood, 1e-3 * ec.best_likelihood + 1e-12)
          << "frame " << f;
    }
  }
  if (field && !host_likelihood) {
    EXPECT_TRUE(glik->field_active());
  }
  std::printf(
      "trajectory parity (%s%s) over %d frames: max |dt| = %.3g mm, max angle = %.3g deg; "
      "CPU error vs truth <= %.2f mm\n",
      field ? "field" : "exact", host_likelihood ? ", GPU filter with the host likelihood" : "",
      frames, worst_t * 1e3, worst_r * 180.0 / M_PI, err_t * 1e3);
  // Exact grid: 1 mm / 0.1 deg (observed 0.0006 mm); field: 3 mm / 2 deg (observed 0.96 mm /
  // 0.87 deg over 25 frames on the H100), see above.
  EXPECT_LT(worst_t, field ? 3e-3 : 1e-3);
  EXPECT_LT(worst_r * 180.0 / M_PI, field ? 2.0 : 0.1);
  EXPECT_LT(err_t, 0.02) << "both filters must actually track";
}

TEST(CudaParity, SameSequenceGivesTheSameTrajectory) {
  TPSC_REQUIRE_GPU();
  filter::FilterOptions o;
  o.seed = 5;
  o.particles = 400;
  o.velocity = 0.8;  // the constant-velocity drift as well
  compare_trajectories(o, Variant::Fused, 25);
}

TEST(CudaParity, GpuFilterWithTheHostLikelihoodGivesTheCpuTrajectory) {
  TPSC_REQUIRE_GPU();
  filter::FilterOptions o;
  o.seed = 8;
  o.particles = 400;
  o.velocity = 0.8;
  compare_trajectories(o, Variant::Fused, 15, false, true);
}

TEST(CudaParity, SameTrajectoryWithKldSampling) {
  TPSC_REQUIRE_GPU();
  filter::FilterOptions o;
  o.seed = 6;
  o.kld = true;
  o.min_particles = 150;
  o.max_particles = 600;
  compare_trajectories(o, Variant::Point, 15);
}

}  // namespace

namespace {
TEST(CudaParity, FieldSameSequenceGivesTheSameTrajectory) {
  TPSC_REQUIRE_GPU();
  filter::FilterOptions o;
  o.seed = 7;
  o.particles = 400;
  o.velocity = 0.8;
  compare_trajectories(o, Variant::Fused, 25, true);
}
}  // namespace
