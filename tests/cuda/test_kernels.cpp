// Kernel unit tests: GPU grid nearest neighbour vs brute force, systematic resampling counts and
// indices vs the CPU filter, quaternion average vs the CPU filter, prediction draw for draw.
// Skip (GTEST_SKIP) without a CUDA device; they compile everywhere nvcc exists.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "fixture.h"
#include "tpsc/cuda/gpu.h"
#include "tpsc/filter/particle_filter.h"
#include "tpsc/likelihood/neighbours.h"
#include "tpsc/sdk/random.h"

namespace {

using namespace tpsc;

TEST(CudaGrid, NearestWithinRadiusMatchesBruteForceIncludingTiesAndNaN) {
  TPSC_REQUIRE_GPU();
  const sdk::Pose pose = test::pose_rpy(0.1, -0.05, 0.12, 0.2, -0.1, 0.7);
  sdk::PointCloud scene = test::make_scene(pose, 40, 100, 5000, 3);
  // Exact duplicates (ties go to the smaller index) and non-finite points (ignored).
  for (int i = 0; i < 200; ++i) {
    const std::size_t k = static_cast<std::size_t>(i) * 37 % scene.size();
    test::add_point(scene, &scene.xyz[3 * k], &scene.normal[3 * k], &scene.rgb[3 * k]);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float bad[3] = {nan, 0.1f, 0.1f}, n0[3] = {0, 0, 1};
  const std::uint8_t c0[3] = {0, 0, 0};
  for (int i = 0; i < 10; ++i) test::add_point(scene, bad, n0, c0);

  std::mt19937 g(5);
  std::normal_distribution<float> N(0.0f, 1.0f);
  std::vector<float> queries;
  for (int i = 0; i < 6000; ++i) {
    const std::size_t k = g() % (scene.size() - 10);
    const float s = (i % 3 == 0) ? 0.0f : (i % 3 == 1 ? 0.004f : 0.012f);
    for (int c = 0; c < 3; ++c) queries.push_back(scene.xyz[3 * k + c] + s * N(g));
  }
  cuda::Stream stream;
  for (float r : {0.003f, 0.01f, 0.025f}) {
    cuda::SceneGrid grid;
    grid.build(scene, r, 8, 8, stream.get());
    std::vector<int> idx;
    std::vector<float> dist;
    grid.nearest(queries, r, idx, dist, stream.get());
    int found = 0, mismatches = 0;
    for (std::size_t i = 0; i < queries.size() / 3; ++i) {
      float d2 = 0;
      const int ref = lik::brute_force_nearest(scene.xyz.data(), scene.size(), r, queries[3 * i],
                                               queries[3 * i + 1], queries[3 * i + 2], d2);
      if (ref != idx[i]) ++mismatches;
      if (ref >= 0) {
        ++found;
        EXPECT_EQ(dist[i], std::sqrt(d2)) << "query " << i;
      }
    }
    EXPECT_EQ(mismatches, 0) << "r = " << r;
    EXPECT_GT(found, 2000) << "the test needs queries with a neighbour";
    EXPECT_LT(found, 6000) << "the test needs queries without a neighbour";
  }
}

TEST(CudaGrid, EmptyCloudFindsNothing) {
  TPSC_REQUIRE_GPU();
  cuda::Stream stream;
  cuda::SceneGrid grid;
  grid.build(sdk::PointCloud{}, 0.01f, 8, 8, stream.get());
  std::vector<int> idx;
  std::vector<float> dist;
  grid.nearest({0.f, 0.f, 0.f}, 0.01f, idx, dist, stream.get());
  ASSERT_EQ(idx.size(), 1u);
  EXPECT_EQ(idx[0], -1);
}

// Uploads log-likelihoods directly and runs the filter's reduction and resampling.
struct FilterHarness {
  cuda::Stream stream;
  cuda::ParticleFilterGpu f;
  explicit FilterHarness(const sdk::ParticleSet& p) {
    f.set_stream(stream.get());
    f.set_particles(p);
  }
  void set_ll(const std::vector<float>& ll) {
    cuda::copy_to_device(f.d_log_likelihood(), ll.data(), ll.size() * sizeof(float), stream.get());
    std::vector<float> d(ll.size(), 0.5f);
    cuda::copy_to_device(f.d_distance(), d.data(), d.size() * sizeof(float), stream.get());
    stream.synchronize();
  }
};

TEST(CudaFilter, SystematicResamplingPicksTheCpuIndicesAndFloorOrCeilCounts) {
  TPSC_REQUIRE_GPU();
  for (std::size_t n : {7u, 500u, 10000u}) {
    sdk::ParticleSet p;
    p.resize(n);
    std::mt19937 g(11);
    std::uniform_real_distribution<float> u(-30.0f, 0.0f);
    std::vector<float> ll(n);
    std::vector<double> logw(n);
    for (std::size_t i = 0; i < n; ++i) {
      p.t[3 * i] = static_cast<float>(i);  // tag
      p.q[4 * i + 3] = 1.0f;
      ll[i] = (i % 17 == 3) ? -std::numeric_limits<float>::infinity() : u(g);
      logw[i] = std::isfinite(ll[i]) ? ll[i] : -std::numeric_limits<double>::infinity();
    }
    FilterHarness h(p);
    h.set_ll(ll);
    h.f.reduce(true);
    const cuda::EstimateStats st = h.f.estimate();
    EXPECT_TRUE(st.valid);
    std::vector<double> w_cpu, w_gpu;
    filter::normalize_log_weights(logw, w_cpu);
    h.f.get_weights(w_gpu);
    ASSERT_EQ(w_gpu.size(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_NEAR(w_gpu[i], w_cpu[i], 1e-12) << i;
    EXPECT_NEAR(st.ess, filter::effective_sample_size(w_cpu), 1e-9 * n);

    const std::size_t n_out = n + n / 3;
    const std::uint64_t seed = 42;
    const std::uint32_t frame = 9;
    h.f.resample(n_out, seed, frame);
    sdk::ParticleSet out;
    h.f.get_particles(out);
    std::vector<std::uint32_t> ref;
    filter::systematic_resample(w_cpu, sdk::rng::uniform(seed, frame, 0), n_out, ref);
    std::vector<int> count(n, 0);
    int differ = 0;
    for (std::size_t j = 0; j < n_out; ++j) {
      const int i = static_cast<int>(out.t[3 * j]);
      ASSERT_GE(i, 0);
      ASSERT_LT(static_cast<std::size_t>(i), n);
      ++count[i];
      if (static_cast<std::uint32_t>(i) != ref[j]) ++differ;
    }
    EXPECT_EQ(differ, 0) << "n = " << n;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = w_cpu[i] * n_out;
      EXPECT_GE(count[i], std::floor(e) - 1e-9) << i;
      EXPECT_LE(count[i], std::ceil(e) + 1e-9) << i;
    }
    // Afterwards the weights are uniform.
    std::vector<double> wu;
    h.f.get_weights(wu);
    for (double v : wu) ASSERT_DOUBLE_EQ(v, 1.0 / n_out);
  }
}

TEST(CudaFilter, QuaternionAverageIsSignInvariantAndMatchesCpu) {
  TPSC_REQUIRE_GPU();
  // Yaw near pi: a naive component mean breaks here (wrap-around), the eigenvector method not.
  const sdk::Pose pose = test::pose_rpy(0.3, 0.2, 0.1, 0.0, 0.0, 3.13);
  const std::size_t n = 4000;
  sdk::ParticleSet p = test::particles_around(pose, n, 0.01, 0.05, 21);
  std::mt19937 g(3);
  for (std::size_t i = 0; i < n; ++i)
    if (g() % 2)
      for (int k = 0; k < 4; ++k) p.q[4 * i + k] = -p.q[4 * i + k];
  std::vector<float> ll(n);
  std::vector<double> logw(n);
  std::uniform_real_distribution<float> u(-5.0f, 0.0f);
  for (std::size_t i = 0; i < n; ++i) logw[i] = ll[i] = u(g);
  FilterHarness h(p);
  h.set_ll(ll);
  h.f.reduce(true);
  const cuda::EstimateStats st = h.f.estimate();
  std::vector<double> w;
  filter::normalize_log_weights(logw, w);
  const Eigen::Quaterniond qc = filter::average_quaternions(p.q.data(), w);
  const Eigen::Quaterniond qg(st.q[3], st.q[0], st.q[1], st.q[2]);
  EXPECT_LT(qc.angularDistance(qg), 1e-6);
  const Eigen::Quaterniond qt(pose.q[3], pose.q[0], pose.q[1], pose.q[2]);
  EXPECT_LT(qt.angularDistance(qg), 0.01) << "the average lies near the true rotation";
  for (int k = 0; k < 3; ++k) {
    double ref = 0;
    for (std::size_t i = 0; i < n; ++i) ref += w[i] * p.t[3 * i + k];
    EXPECT_NEAR(st.t[k], ref, 1e-9);
  }
  // The best particle and its log-likelihood.
  std::size_t best = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (ll[i] > ll[best]) best = i;
  EXPECT_EQ(st.best, static_cast<int>(best));
  EXPECT_EQ(st.max_ll, static_cast<double>(ll[best]));
}

TEST(CudaFilter, UnweightedReductionGivesUniformWeights) {
  TPSC_REQUIRE_GPU();
  const sdk::Pose pose = test::pose_rpy(0.0, 0.0, 0.1, 0.1, 0.2, 0.3);
  sdk::ParticleSet p = test::particles_around(pose, 300, 0.005, 0.02, 2);
  FilterHarness h(p);
  h.f.reduce(false);
  const cuda::EstimateStats st = h.f.estimate();
  EXPECT_FALSE(st.valid);
  EXPECT_NEAR(st.ess, 300.0, 1e-9);
  double mean = 0;
  for (std::size_t i = 0; i < 300; ++i) mean += p.t[3 * i + 2] / 300.0;
  EXPECT_NEAR(st.t[2], mean, 1e-9);
}

TEST(CudaFilter, PredictionIsTheCpuMotionModelParticleForParticle) {
  TPSC_REQUIRE_GPU();
  sdk::Subspace free_sub;  // unconstrained
  sdk::Subspace on_table;  // bottom face on z = 0, upright: z and roll/pitch controlled
  on_table.num_direction_pairs = 1;
  on_table.num_rows = 1;
  on_table.row_n[0][2] = 1.0;
  on_table.row_c[0] = 0.0;
  on_table.row_m[0][2] = -0.1;
  on_table.pinv[2][0] = 1.0;
  on_table.free_translation = 2;
  on_table.free_rotation = 1;
  // free rotation about z first: columns (z, x, y)
  const double br[3][3] = {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) on_table.basis_r[r][c] = br[r][c];
  on_table.sigma_t = 0.001;
  on_table.sigma_r = 0.01;
  const sdk::Pose pose = test::pose_rpy(0.2, 0.1, 0.11, 0.1, -0.05, 1.0);
  const std::size_t n = 5000;
  // Every branch of the motion model: drift, and the stop / free / wide (anchored) shares.
  sdk::motion::Step motion;
  motion.noise_t = 0.004;
  motion.noise_r = 0.03;
  motion.drift_t[0] = 0.008;
  motion.drift_t[1] = -0.003;
  const double w[3] = {0.0, 0.0, 0.05};
  sdk::geom::quat_from_rotvec(w, motion.drift_q);
  motion.stop_share = 0.2f;
  motion.free_share = 0.15f;
  motion.wide_share = 0.3f;
  motion.wide_t = 0.03;
  motion.wide_r = 0.2;
  motion.anchored = 1;
  motion.anchor_t[0] = 0.25;
  for (const sdk::Subspace* sub : {&free_sub, &on_table}) {
    sdk::ParticleSet p = test::particles_around(pose, n, 0.01, 0.05, 8);
    FilterHarness h(p);
    motion.sub = *sub;
    h.f.predict(motion, 77, 5);
    sdk::ParticleSet out;
    h.f.get_particles(out);
    double max_dt = 0, max_dq = 0;
    for (std::size_t i = 0; i < n; ++i) {
      float T[3] = {p.t[3 * i], p.t[3 * i + 1], p.t[3 * i + 2]};
      float Q[4] = {p.q[4 * i], p.q[4 * i + 1], p.q[4 * i + 2], p.q[4 * i + 3]};
      sdk::motion::predict_particle(motion, 77, 5, static_cast<std::uint32_t>(i), T, Q);
      for (int k = 0; k < 3; ++k)
        max_dt = std::max(max_dt, double(std::fabs(T[k] - out.t[3 * i + k])));
      for (int k = 0; k < 4; ++k)
        max_dq = std::max(max_dq, double(std::fabs(Q[k] - out.q[4 * i + k])));
    }
    std::printf("predict parity (%s): max |dt| = %.3g m, max |dq| = %.3g\n",
                sub->unconstrained() ? "free" : "on table", max_dt, max_dq);
    EXPECT_LT(max_dt, 1e-6);
    EXPECT_LT(max_dq, 1e-6);
    if (sub == &on_table) {  // the constraint holds after projection, except for the free share
      int held = 0, constrained = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (sdk::motion::shares_of(motion, 77, 5, static_cast<std::uint32_t>(i)).free) continue;
        ++constrained;
        held += std::fabs(out.t[3 * i + 2] - 0.1) < 0.01;
      }
      EXPECT_EQ(held, constrained);
    }
  }
}

}  // namespace
