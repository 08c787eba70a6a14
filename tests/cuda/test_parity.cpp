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

TEST(CudaParity, SameParticlesAndFrameGiveTheSameDistances) {
  TPSC_REQUIRE_GPU();
  const sdk::ObjectModel model = test::box_model();
  const sdk::Pose pose = test::pose_rpy(0.05, 0.02, 0.1, 0.3, -0.2, 0.9);
  const Case cases[] = {{Variant::Point, true, true, "point"},
                        {Variant::Color, true, true, "color"},
                        {Variant::Fused, true, true, "fused"},
                        {Variant::Point, false, true, "point, scene without normals"},
                        {Variant::Fused, true, false, "fused, scene without colours"}};
  for (const Case& c : cases) {
    const sdk::PointCloud scene = test::make_scene(pose, 60, 300, 20000, 4, c.normals, c.colors);
    // 5000 particles: one warp per particle; 3000: split over 2 warps (132 SMs); the filter
    // tests below (200-400 particles) split each particle over 16 warps.
    const std::size_t np = (&c == &cases[0]) ? 5000 : 3000;
    sdk::ParticleSet ps = test::particles_around(pose, np, 0.01, 0.08, 9);
    ps.t[0] = 50.0f;  // far away: nothing within r, D = 1
    cuda::LikelihoodParams gp;
    gp.alpha_c = 0.3;
    cuda_plugin::CudaLikelihoodModel gpu(c.variant, gp);
    gpu.set_model(model);
    gpu.prepare(scene);
    sdk::LikelihoodModel::Result rg, rc;
    gpu.evaluate(ps, rg);
    lik::Likelihood cpu(cuda_plugin::to_cpu(c.variant), gpu.cpu_settings());
    cpu.set_model(model);
    cpu.prepare(scene);
    cpu.evaluate(ps, rc);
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
        "parity %-32s max |dD| = %.3g, max |dlogL| = %.3g, mean D = %.3f, evals %llu / "
        "%llu\n",
        c.name, max_d, max_ll, mean, static_cast<unsigned long long>(rg.point_evaluations),
        static_cast<unsigned long long>(rc.point_evaluations));
    EXPECT_EQ(above, 0) << c.name;
    EXPECT_EQ(rg.point_evaluations, rc.point_evaluations) << c.name;
    EXPECT_EQ(rg.distance[0], 1.0f) << c.name;
    EXPECT_GT(mean, 0.05) << "particles must not all be perfect";
    EXPECT_LT(mean, 0.95) << "particles must not all miss";
  }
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

void compare_trajectories(const filter::FilterOptions& o, Variant v, int frames) {
  const sdk::ObjectModel model = test::box_model();
  const auto gt = trajectory(frames);
  cuda::LikelihoodParams lp;
  lp.alpha_c = 0.3;  // fused: the pipelines' colour weight
  auto glik = std::make_shared<cuda_plugin::CudaLikelihoodModel>(v, lp);
  cuda_plugin::CudaParticleFilter gpu(o, glik);
  auto clik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(cuda_plugin::to_cpu(v),
                                                                  glik->cpu_settings());
  filter::ParticleFilter cpu(o, clik);
  gpu.set_model(model);
  cpu.set_model(model);
  gpu.initialize(gt[0]);
  cpu.initialize(gt[0]);
  double worst_t = 0, worst_r = 0, err_t = 0;
  for (int f = 0; f < frames; ++f) {
    const sdk::PointCloud scene = test::make_scene(gt[f], 50, 150, 3000, 100 + f);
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
    EXPECT_NEAR(eg.best_likelihood, ec.best_likelihood, 1e-3 * ec.best_likelihood + 1e-12)
        << "frame " << f;
  }
  std::printf(
      "trajectory parity over %d frames: max |dt| = %.3g mm, max angle = %.3g deg; "
      "CPU error vs truth <= %.2f mm\n",
      frames, worst_t * 1e3, worst_r * 180.0 / M_PI, err_t * 1e3);
  EXPECT_LT(worst_t, 1e-3);
  EXPECT_LT(worst_r * 180.0 / M_PI, 0.1);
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
