// Behaviour of the CPU likelihood models (method.md §6) and their neighbour structures.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "tpsc/likelihood/likelihood.h"
#include "tpsc/likelihood/neighbours.h"
#include "tpsc/testing/box_scene.h"

namespace {

using tpsc::lik::Likelihood;
using tpsc::lik::Settings;
using tpsc::lik::Structure;
using tpsc::lik::Variant;
namespace sdk = tpsc::sdk;

const Eigen::Vector3d kT(0.1, -0.05, 0.3);
const Eigen::Quaterniond kQ(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 0.3, 1).normalized()));

// The model surface moved by (q, t): a noise-free scene that matches the model exactly there.
sdk::PointCloud scene_from(const sdk::ObjectModel& m, const Eigen::Quaterniond& q,
                           const Eigen::Vector3d& t) {
  sdk::PointCloud s;
  const auto& c = m.surface;
  const Eigen::Matrix3d R = q.toRotationMatrix();
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d p =
        R * Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]) + t;
    const Eigen::Vector3d n =
        R * Eigen::Vector3d(c.normal[3 * i], c.normal[3 * i + 1], c.normal[3 * i + 2]);
    for (int k = 0; k < 3; ++k) {
      s.xyz.push_back(static_cast<float>(p[k]));
      s.normal.push_back(static_cast<float>(n[k]));
      s.rgb.push_back(c.rgb[3 * i + k]);
    }
  }
  // Cameras on several sides so that most faces are visible.
  s.viewpoints = {{1.5f, 0.f, 1.f}, {-1.f, 1.2f, 1.f}, {-1.f, -1.2f, 1.f}};
  return s;
}

sdk::ParticleSet one_particle(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  sdk::ParticleSet ps;
  ps.resize(1);
  for (int k = 0; k < 3; ++k) ps.t[k] = static_cast<float>(t[k]);
  ps.q = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
          static_cast<float>(q.w())};
  return ps;
}

tpsc::lik::ParticleDetail eval(const Likelihood& L, const Eigen::Quaterniond& q,
                               const Eigen::Vector3d& t) {
  const sdk::ParticleSet ps = one_particle(q, t);
  return L.evaluate_one(ps.t.data(), ps.q.data());
}

class EveryStructure : public ::testing::TestWithParam<Structure> {
 protected:
  Settings settings() const {
    Settings s;
    s.structure = GetParam();
    return s;
  }
};

TEST_P(EveryStructure, PointDistanceIsZeroForModelOnMatchingNoiseFreeScene) {
  if (GetParam() == Structure::Field) GTEST_SKIP() << "field is approximate (see FieldOnly tests)";
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  Likelihood L(Variant::Point, settings());
  L.set_model(model);
  L.prepare(scene_from(model, kQ, kT));
  const auto d = eval(L, kQ, kT);
  EXPECT_GT(d.visible, 100);
  EXPECT_NEAR(d.dp, 0.0, 1e-5);
  EXPECT_NEAR(d.df, 0.0, 1e-5);
}

TEST_P(EveryStructure, PointDistanceRanksPosesByTranslationAndRotationError) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  const auto dense = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.001);
  Likelihood L(Variant::Point, settings());
  L.set_model(model);
  L.prepare(scene_from(dense, kQ, kT));
  const Eigen::Vector3d dir = Eigen::Vector3d(1, -2, 1.5).normalized();
  double prev = -1;
  for (double mm : {0.0, 1.0, 2.0, 3.0, 5.0, 7.0, 9.0}) {
    const double dp = eval(L, kQ, kT + dir * mm * 1e-3).dp;
    EXPECT_GT(dp, prev) << "translation offset " << mm << " mm";
    prev = dp;
  }
  prev = -1;
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1, -0.5).normalized();
  for (double deg : {0.0, 1.0, 2.0, 4.0, 6.0, 9.0, 12.0}) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis)) * kQ;
    const double dp = eval(L, q, kT).dp;
    EXPECT_GT(dp, prev) << "rotation offset " << deg << " deg";
    prev = dp;
  }
  // Far away: nothing within r, e = 1 for every visible point.
  EXPECT_DOUBLE_EQ(eval(L, kQ, kT + Eigen::Vector3d(1, 0, 0)).dp, 1.0);
}

TEST_P(EveryStructure, EmptySceneGivesDistanceOneForEveryParticle) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.01);
  for (Variant v : {Variant::Point, Variant::Color, Variant::Fused}) {
    Likelihood L(v, settings());
    L.set_model(model);
    L.prepare(sdk::PointCloud{});
    sdk::ParticleSet ps = one_particle(kQ, kT);
    sdk::LikelihoodModel::Result r;
    L.evaluate(ps, r);
    ASSERT_EQ(r.distance.size(), 1u);
    EXPECT_FLOAT_EQ(r.distance[0], 1.0f);
    EXPECT_FLOAT_EQ(r.log_likelihood[0], -1.0f / L.settings().sigma);
    EXPECT_GT(r.point_evaluations, 0u);  // visible points still count (camera at the origin)
  }
}

TEST_P(EveryStructure, AllNaNSceneAndNaNParticleDoNotCrash) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.01);
  Likelihood L(Variant::Fused, settings());
  L.set_model(model);
  sdk::PointCloud s;
  s.xyz.assign(30, std::numeric_limits<float>::quiet_NaN());
  L.prepare(s);
  EXPECT_EQ(L.scene_points(), 0u);
  EXPECT_DOUBLE_EQ(eval(L, kQ, kT).df, 1.0);
  L.prepare(scene_from(model, kQ, kT));
  sdk::ParticleSet ps = one_particle(kQ, kT);
  ps.t[0] = std::numeric_limits<float>::quiet_NaN();
  sdk::LikelihoodModel::Result r;
  L.evaluate(ps, r);
  EXPECT_FLOAT_EQ(r.distance[0], 1.0f);
}

TEST_P(EveryStructure, VisibilityDropsBackFacingModelPoints) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.01);
  std::size_t top = 0;
  for (std::size_t i = 0; i < model.surface.size(); ++i)
    top += model.surface.normal[3 * i + 2] > 0.5f;
  Likelihood L(Variant::Point, settings());
  L.set_model(model);
  sdk::PointCloud scene =
      scene_from(model, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero());
  scene.viewpoints = {{0.f, 0.f, 2.f}};  // straight above: only the top face faces it
  L.prepare(scene);
  const auto d = eval(L, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero());
  EXPECT_EQ(static_cast<std::size_t>(d.visible), top);
  // Turned upside down, the top face looks away and the bottom face is seen instead.
  const auto flipped =
      eval(L, Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
           Eigen::Vector3d::Zero());
  EXPECT_EQ(static_cast<std::size_t>(flipped.visible), top);
  EXPECT_NEAR(flipped.dp, 0.0, 1e-5);  // the box is symmetric under this flip
}

TEST_P(EveryStructure, ColorDistanceIsZeroForIdenticalColoursAndLargerWhenRecoloured) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  Likelihood L(Variant::Color, settings());
  L.set_model(model);
  sdk::PointCloud scene = scene_from(model, kQ, kT);
  L.prepare(scene);
  const auto same = eval(L, kQ, kT);
  EXPECT_GT(same.matched, 100);
  // field: near the box's edges a candidate may lie on the neighbouring face (another colour).
  EXPECT_NEAR(same.dc, 0.0, GetParam() == Structure::Field ? 0.1 : 1e-6);
  // Recolour half of the scene points to grey, then all of them.
  sdk::PointCloud half = scene, grey = scene;
  for (std::size_t i = 0; i < scene.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      grey.rgb[3 * i + k] = 128;
      if (i % 2 == 0) half.rgb[3 * i + k] = 128;
    }
  L.prepare(half);
  const double dc_half = eval(L, kQ, kT).dc;
  L.prepare(grey);
  const double dc_grey = eval(L, kQ, kT).dc;
  EXPECT_GT(dc_half, 0.2);
  EXPECT_GT(dc_grey, dc_half);
  EXPECT_LE(dc_grey, 1.0);
}

TEST_P(EveryStructure, FusedInterpolatesBetweenPointAndColourTerms) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  sdk::PointCloud scene = scene_from(model, kQ, kT);
  for (std::size_t i = 0; i < scene.size(); i += 3) scene.rgb[3 * i] = 0;  // some colour error
  const Eigen::Vector3d off = kT + Eigen::Vector3d(0.003, 0.002, 0.0);
  Likelihood P(Variant::Point, settings()), C(Variant::Color, settings());
  P.set_model(model);
  C.set_model(model);
  P.prepare(scene);
  C.prepare(scene);
  const double dp = eval(P, kQ, off).dp, dc = eval(C, kQ, off).dc;
  EXPECT_GT(dp, 0.01);
  EXPECT_GT(dc, 0.01);
  for (double a : {0.0, 0.25, 0.7, 1.0}) {
    Settings s = settings();
    s.alpha_c = a;
    Likelihood F(Variant::Fused, s);
    F.set_model(model);
    F.prepare(scene);
    EXPECT_NEAR(eval(F, kQ, off).df, (1 - a) * dp + a * dc, 1e-6) << "alpha_c " << a;
    F.set_alpha_c(0.5);
    EXPECT_NEAR(eval(F, kQ, off).df, 0.5 * dp + 0.5 * dc, 1e-6);
  }
}

TEST_P(EveryStructure, EvaluateIsDeterministicWhateverTheThreadCount) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  const sdk::PointCloud scene = scene_from(model, kQ, kT);
  sdk::ParticleSet ps;
  ps.resize(300);
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0.f, 1.f);
  for (int i = 0; i < 300; ++i) {
    for (int k = 0; k < 3; ++k) ps.t[3 * i + k] = static_cast<float>(kT[k]) + 0.01f * g(rng);
    ps.q[4 * i] = static_cast<float>(kQ.x()) + 0.03f * g(rng);
    ps.q[4 * i + 1] = static_cast<float>(kQ.y()) + 0.03f * g(rng);
    ps.q[4 * i + 2] = static_cast<float>(kQ.z()) + 0.03f * g(rng);
    ps.q[4 * i + 3] = static_cast<float>(kQ.w());
  }
  std::vector<sdk::LikelihoodModel::Result> res(3);
  for (int th = 1; th <= 3; ++th) {
    Settings s = settings();
    s.threads = th;
    Likelihood L(Variant::Fused, s);
    L.set_model(model);
    L.prepare(scene);
    L.evaluate(ps, res[th - 1]);
  }
  for (int th = 1; th < 3; ++th) {
    EXPECT_EQ(res[th].distance, res[0].distance);
    EXPECT_EQ(res[th].log_likelihood, res[0].log_likelihood);
    EXPECT_EQ(res[th].point_evaluations, res[0].point_evaluations);
  }
}

TEST_P(EveryStructure, NearestNeighbourMatchesBruteForceOnRandomClouds) {
  if (GetParam() == Structure::Field) GTEST_SKIP() << "field is approximate (see FieldOnly tests)";
  std::mt19937 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    const float r = trial < 2 ? 0.01f : 0.05f;
    std::uniform_real_distribution<float> u(-0.2f, 0.3f);
    std::vector<float> xyz;
    const int n = 2000 + 3000 * trial;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k)
        xyz.push_back(trial % 2 ? std::round(u(rng) * 200) / 200 : u(rng));
    xyz[3 * 5] = std::numeric_limits<float>::quiet_NaN();         // ignored
    for (int k = 0; k < 3; ++k) xyz[3 * 9 + k] = xyz[3 * 8 + k];  // a duplicate: tie
    tpsc::lik::DenseGrid dg;
    tpsc::lik::HashGrid hg;
    const tpsc::lik::SortedCells* grid;
    if (GetParam() == Structure::Dense) {
      dg.build(xyz.data(), static_cast<std::size_t>(n), r);
      grid = &dg;
    } else {
      hg.build(xyz.data(), static_cast<std::size_t>(n), r);
      grid = &hg;
    }
    std::uniform_real_distribution<float> uq(-0.3f, 0.4f);  // some queries outside the bbox
    int found = 0;
    for (int i = 0; i < 4000; ++i) {
      float q[3] = {uq(rng), uq(rng), uq(rng)};
      if (i < 100)
        for (int k = 0; k < 3; ++k) q[k] = xyz[3 * (8 + i % 2) + k] + (i % 4 == 0 ? 0.f : 0.001f);
      float d_ref, d_got;
      const int ref = tpsc::lik::brute_force_nearest(xyz.data(), static_cast<std::size_t>(n), r,
                                                     q[0], q[1], q[2], d_ref);
      const int slot = GetParam() == Structure::Dense ? dg.nearest(q[0], q[1], q[2], d_got)
                                                      : hg.nearest(q[0], q[1], q[2], d_got);
      const int got = slot < 0 ? -1 : static_cast<int>(grid->points()[slot].index);
      ASSERT_EQ(got, ref) << "trial " << trial << " query " << i;
      if (ref >= 0) {
        EXPECT_EQ(d_got, d_ref);
        ++found;
      }
    }
    EXPECT_GT(found, 150);
  }
}

INSTANTIATE_TEST_SUITE_P(Structures, EveryStructure,
                         ::testing::Values(Structure::Dense, Structure::Hash, Structure::Field),
                         [](const auto& info) {
                           return std::string(tpsc::lik::to_string(info.param));
                         });

// Random clouds as in NearestNeighbourMatchesBruteForceOnRandomClouds (trial % 2: on a 5 mm
// lattice, many ties), the field's candidate against the brute-force nearest.
std::vector<float> random_cloud(std::mt19937& rng, int n, bool lattice) {
  std::uniform_real_distribution<float> u(-0.2f, 0.3f);
  std::vector<float> xyz;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xyz.push_back(lattice ? std::round(u(rng) * 200) / 200 : u(rng));
  xyz[3 * 5] = std::numeric_limits<float>::quiet_NaN();         // ignored
  for (int k = 0; k < 3; ++k) xyz[3 * 9 + k] = xyz[3 * 8 + k];  // a duplicate: tie
  return xyz;
}

TEST(FieldOnly, CandidateIsWithinCellDiagonalOfTheBruteForceNearest) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 6; ++trial) {
    const float r = trial < 3 ? 0.01f : 0.05f;
    const float h = trial % 3 == 0 ? r / 4 : (trial % 3 == 1 ? r / 2 : r);
    const int n = 2000 + 2000 * trial;
    const std::vector<float> xyz = random_cloud(rng, n, trial % 2 == 1);
    tpsc::lik::FieldGrid f;
    // trial 5: a small memory cap forces a larger cell (the bound then uses the actual one).
    f.build(xyz.data(), static_cast<std::size_t>(n), r, h,
            trial == 5 ? std::size_t{1} << 12 : std::size_t{64} << 20, 2);
    if (trial == 5) {
      EXPECT_TRUE(f.grown());
    }
    EXPECT_LE(f.memory_bytes(), trial == 5 ? std::size_t{1} << 12 : std::size_t{64} << 20);
    EXPECT_EQ(f.slots(), static_cast<std::size_t>(n - 1));
    // Slot -> point: finite points in input order.
    std::vector<int> point_of_slot(f.slots());
    for (int i = 0; i < n; ++i)
      if (f.slot_of_point()[i] != tpsc::lik::FieldGrid::kNone)
        point_of_slot[f.slot_of_point()[i]] = i;
    const float cell = f.cell_size(), diag = cell * std::sqrt(3.0f);
    const float reach = r + diag / 2;  // R: the points a cell's centre chooses from
    std::uniform_real_distribution<float> uq(-0.3f, 0.4f);  // some queries outside the bbox
    int found = 0, chosen = 0;
    for (int i = 0; i < 4000; ++i) {
      float q[3] = {uq(rng), uq(rng), uq(rng)};
      if (i < 100)
        for (int k = 0; k < 3; ++k) q[k] = xyz[3 * (8 + i % 2) + k] + (i % 4 == 0 ? 0.f : 0.001f);
      float d_ref;
      const int ref = tpsc::lik::brute_force_nearest(xyz.data(), static_cast<std::size_t>(n), r,
                                                     q[0], q[1], q[2], d_ref);
      const std::uint32_t c = f.candidate(q[0], q[1], q[2]);
      if (c != tpsc::lik::FieldGrid::kNone) {
        // The definition: the candidate is the point nearest to the query's cell centre.
        ASSERT_LT(c, f.slots());
        const float o[3] = {f.ox(), f.oy(), f.oz()};
        float centre[3];
        for (int k = 0; k < 3; ++k)
          centre[k] = o[k] + (std::floor((q[k] - o[k]) * f.inv_h()) + 0.5f) * cell;
        float d2_centre;
        ASSERT_GE(
            tpsc::lik::brute_force_nearest(xyz.data(), static_cast<std::size_t>(n), reach * 1.0001f,
                                           centre[0], centre[1], centre[2], d2_centre),
            0);
        const float* p = &xyz[3 * point_of_slot[c]];
        float d2_c = 0;
        for (int k = 0; k < 3; ++k) d2_c += (p[k] - centre[k]) * (p[k] - centre[k]);
        EXPECT_NEAR(std::sqrt(d2_c), std::sqrt(d2_centre), 1e-5f)
            << "trial " << trial << " query " << i;
        ++chosen;
      }
      if (ref < 0) continue;
      ++found;
      ASSERT_NE(c, tpsc::lik::FieldGrid::kNone) << "trial " << trial << " query " << i;
      const float* p = &xyz[3 * point_of_slot[c]];
      const float d = std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                                (p[2] - q[2]) * (p[2] - q[2]));
      EXPECT_LE(d, std::sqrt(d_ref) + diag + 1e-6f) << "trial " << trial << " query " << i;
    }
    EXPECT_GT(found, 150) << "trial " << trial;
    EXPECT_GE(chosen, found) << "trial " << trial;
  }
  // Queries that are NaN or far outside: no candidate.
  std::vector<float> one = {0.f, 0.f, 0.f};
  tpsc::lik::FieldGrid f;
  f.build(one.data(), 1, 0.01f, 0.005f, std::size_t{64} << 20, 1);
  EXPECT_EQ(f.candidate(0.f, 0.f, 0.f), 0u);
  EXPECT_EQ(f.candidate(std::nanf(""), 0.f, 0.f), tpsc::lik::FieldGrid::kNone);
  EXPECT_EQ(f.candidate(1.f, 0.f, 0.f), tpsc::lik::FieldGrid::kNone);
  EXPECT_EQ(f.candidate(-1e30f, 0.f, 0.f), tpsc::lik::FieldGrid::kNone);
}

TEST(FieldOnly, BuildIsIdenticalForAnyThreadCount) {
  std::mt19937 rng(5);
  const std::vector<float> xyz = random_cloud(rng, 6000, true);  // lattice: many ties
  tpsc::lik::FieldGrid ref;
  ref.build(xyz.data(), 6000, 0.01f, 0.005f, std::size_t{64} << 20, 1);
  const std::size_t cells = static_cast<std::size_t>(ref.nx()) * ref.ny() * ref.nz();
  ASSERT_GT(cells, 1000u);
  for (int th : {2, 3, 7}) {
    tpsc::lik::FieldGrid f;
    f.build(xyz.data(), 6000, 0.01f, 0.005f, std::size_t{64} << 20, th);
    ASSERT_EQ(f.nx(), ref.nx());
    ASSERT_EQ(f.nz(), ref.nz());
    EXPECT_TRUE(std::equal(f.cells(), f.cells() + cells, ref.cells())) << th << " threads";
  }
}

TEST(FieldOnly, PointDistanceRanksPosesLikeTheExactGrid) {
  // A voxel-grid-like scene (5 mm samples, as after tpsc.preprocessor.voxel_grid) and 60 poses
  // around the true one: field's D_p must order them (almost) as dense does and pick the same best
  // pose.
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  const auto scene_model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  Eigen::Quaterniond qs(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX()));
  const sdk::PointCloud scene =
      scene_from(scene_model, kQ * qs, kT + Eigen::Vector3d(0.0013, 0, 0));
  Settings sd, sf;
  sf.structure = Structure::Field;
  Likelihood D(Variant::Point, sd), F(Variant::Point, sf);
  D.set_model(model);
  F.set_model(model);
  D.prepare(scene);
  F.prepare(scene);
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> dd, df;
  for (int i = 0; i < 60; ++i) {
    const double s = 0.25 * (i % 8);  // spreads 0 .. 1.75 (x 4 mm, x 3 deg)
    const Eigen::Vector3d t = kT + s * 0.004 * Eigen::Vector3d(g(rng), g(rng), g(rng));
    const Eigen::Vector3d ax(g(rng), g(rng), g(rng));
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(s * 3.0 * M_PI / 180 * g(rng), ax.normalized())) * kQ;
    dd.push_back(eval(D, q, t).dp);
    df.push_back(eval(F, q, t).dp);
  }
  // Spearman rank correlation.
  auto ranks = [](const std::vector<double>& v) {
    std::vector<int> idx(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) idx[i] = static_cast<int>(i);
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return v[a] < v[b]; });
    std::vector<double> r(v.size());
    for (std::size_t k = 0; k < idx.size(); ++k) r[idx[k]] = static_cast<double>(k);
    return r;
  };
  const auto ra = ranks(dd), rb = ranks(df);
  double s2 = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) s2 += (ra[i] - rb[i]) * (ra[i] - rb[i]);
  const double n = static_cast<double>(ra.size());
  const double rho = 1.0 - 6.0 * s2 / (n * (n * n - 1.0));
  EXPECT_GT(rho, 0.95);
  const auto best = [](const std::vector<double>& v) {
    return std::min_element(v.begin(), v.end()) - v.begin();
  };
  // The field's best pose is among dense's best three.
  EXPECT_LE(ra[static_cast<std::size_t>(best(df))], 2.0);
  // And far away the field also says "no match".
  EXPECT_DOUBLE_EQ(eval(F, kQ, kT + Eigen::Vector3d(1, 0, 0)).dp, 1.0);
}

TEST(FieldOnly, FallsBackToTheExactGridForAFrameWhoseFieldWouldBeTooLarge) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  sdk::PointCloud scene = scene_from(model, kQ, kT);
  Settings sd, sf;
  sf.structure = Structure::Field;
  sf.field_max_bytes = 1u << 16;  // the box scene needs more
  Likelihood D(Variant::Fused, sd), F(Variant::Fused, sf);
  D.set_model(model);
  F.set_model(model);
  D.prepare(scene);
  F.prepare(scene);
  EXPECT_EQ(F.active_structure(), Structure::Dense);
  EXPECT_EQ(F.field_fallbacks(), 1u);
  const Eigen::Vector3d t = kT + Eigen::Vector3d(0.002, -0.001, 0.003);
  EXPECT_EQ(eval(F, kQ, t).df, eval(D, kQ, t).df);
  sf.field_max_bytes = std::size_t{64} << 20;
  Likelihood F2(Variant::Fused, sf);
  F2.set_model(model);
  F2.prepare(scene);
  EXPECT_EQ(F2.active_structure(), Structure::Field);
}

TEST(LikelihoodSettings, RejectBadValuesWithAClearMessage) {
  Settings s;
  s.radius = 0;
  EXPECT_THROW(Likelihood(Variant::Point, s), std::invalid_argument);
  EXPECT_THROW(tpsc::lik::parse_structure("octree"), std::invalid_argument);
}

}  // namespace
