// Scoring math on known inputs (method.md §9).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tpsc/evaluation/score.h"

using namespace tpsc;

namespace {
constexpr double kDeg = M_PI / 180;

sdk::Pose make_pose(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  sdk::Pose p;
  p.t = {t.x(), t.y(), t.z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}
Eigen::Quaterniond ax(double deg, const Eigen::Vector3d& a) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * kDeg, a.normalized()));
}
std::string tmp_path(const std::string& name) {
  return ::testing::TempDir() + "/tpsc_score_" + name;
}
}  // namespace

TEST(Score, RotationErrorIsTheRotationVectorOfRgtTransposeRestInTheObjectFrame) {
  // The true pose is yawed 90 deg; the estimate is off by 2 deg about the OBJECT's x axis.
  // In the world frame that axis is world y, so a world-frame error would show up as pitch.
  const Eigen::Quaterniond qg = ax(90, Eigen::Vector3d::UnitZ());
  const Eigen::Quaterniond qe = qg * ax(2, Eigen::Vector3d::UnitX());
  const auto fe =
      eval::frame_error(make_pose({0.1, 0.2, 0.3}, qg), make_pose({0.101, 0.198, 0.303}, qe));
  EXPECT_NEAR(fe.r[0] / kDeg, 2.0, 1e-9);
  EXPECT_NEAR(fe.r[1] / kDeg, 0.0, 1e-9);
  EXPECT_NEAR(fe.r[2] / kDeg, 0.0, 1e-9);
  EXPECT_NEAR(fe.t[0], 0.001, 1e-12);
  EXPECT_NEAR(fe.t[1], -0.002, 1e-12);
  EXPECT_NEAR(fe.t[2], 0.003, 1e-12);
  EXPECT_TRUE(fe.tracked);
  // A combined error: components of the rotation vector, not Euler angles.
  const Eigen::Vector3d w(0.02, -0.03, 0.05);
  const Eigen::Quaterniond qe2 =
      qg * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()));
  const auto fe2 = eval::frame_error(make_pose({0, 0, 0}, qg), make_pose({0, 0, 0}, qe2));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(fe2.r[k], w[k], 1e-9);
}

TEST(Score, SymmetryAxisRotationIsRemovedAndReportedSeparately) {
  const Eigen::Quaterniond qg = ax(40, Eigen::Vector3d(1, 1, 0));
  eval::Symmetry sym;
  sym.rotation_axes = {{0, 0, 1}};  // a can about its axis
  // R_est = R_gt Rx(1) Rz(30): the 30 deg about the symmetry axis are not an error.
  const Eigen::Quaterniond qe =
      qg * ax(1, Eigen::Vector3d::UnitX()) * ax(30, Eigen::Vector3d::UnitZ());
  const auto fe = eval::frame_error(make_pose({0, 0, 0}, qg), make_pose({0, 0, 0}, qe), sym);
  EXPECT_NEAR(fe.r[0] / kDeg, 1.0, 1e-9);
  EXPECT_NEAR(fe.r[1] / kDeg, 0.0, 1e-9);
  EXPECT_NEAR(fe.r[2] / kDeg, 0.0, 1e-9);
  EXPECT_NEAR(fe.sym_r / kDeg, 30.0, 1e-9);
  // Without the symmetry the same estimate is off by more than 10 deg: not tracked.
  const auto raw = eval::frame_error(make_pose({0, 0, 0}, qg), make_pose({0, 0, 0}, qe));
  EXPECT_GT(raw.r_angle / kDeg, 29.0);
  EXPECT_FALSE(raw.tracked);
  EXPECT_TRUE(fe.tracked);
  // Two independent axes (a sphere): no rotation error at all.
  sym.rotation_axes = {{0, 0, 1}, {1, 0, 0}};
  const auto sph = eval::frame_error(make_pose({0, 0, 0}, qg), make_pose({0, 0, 0}, qe), sym);
  EXPECT_NEAR(sph.r_angle, 0.0, 1e-12);
  EXPECT_NEAR(sph.sym_r, raw.r_angle, 1e-9);
}

TEST(Score, TranslationSymmetryIsRemovedAlongTheTrueAxis) {
  const Eigen::Quaterniond qg = ax(90, Eigen::Vector3d::UnitZ());  // object x = world y
  eval::Symmetry sym;
  sym.translation_axes = {{1, 0, 0}};
  const auto fe = eval::frame_error(make_pose({0, 0, 0}, qg), make_pose({0.004, 0.05, 0}, qg), sym);
  EXPECT_NEAR(fe.t[0], 0.004, 1e-12);
  EXPECT_NEAR(fe.t[1], 0.0, 1e-12);
  EXPECT_NEAR(fe.sym_t, 0.05, 1e-12);
}

TEST(Score, TrackedNeedsUnder2cmAndUnder10Degrees) {
  const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  EXPECT_TRUE(eval::frame_error(make_pose({0, 0, 0}, q), make_pose({0.0199, 0, 0}, q)).tracked);
  EXPECT_FALSE(eval::frame_error(make_pose({0, 0, 0}, q), make_pose({0.0201, 0, 0}, q)).tracked);
  EXPECT_TRUE(eval::frame_error(make_pose({0, 0, 0}, q),
                                make_pose({0, 0, 0}, ax(9.9, Eigen::Vector3d::UnitY())))
                  .tracked);
  EXPECT_FALSE(eval::frame_error(make_pose({0, 0, 0}, q),
                                 make_pose({0, 0, 0}, ax(10.1, Eigen::Vector3d::UnitY())))
                   .tracked);
}

TEST(Score, KnownTumFilesGiveKnownRmsAndAssociateByTimestamp) {
  const std::string gt = tmp_path("gt.txt"), est = tmp_path("est.txt");
  {
    std::ofstream g(gt), e(est);
    g << "# ground truth\n";
    // 10 frames at 10 Hz; the estimate is 3 ms late, skips frame 4, and has alternating errors
    // of +-2 mm in x, 4 mm in z, and +-3 deg about the object's z axis (yaw).
    for (int i = 0; i < 10; ++i) {
      const Eigen::Quaterniond qg = ax(170 + 3 * i, Eigen::Vector3d::UnitZ());  // crosses 180
      const double sgn = (i % 2) ? 1 : -1;
      g << eval::tum_line(0.1 * i, make_pose({0.5, 0.1 * i, 0.8}, qg));
      if (i == 4) continue;
      const Eigen::Quaterniond qe = qg * ax(3 * sgn, Eigen::Vector3d::UnitZ());
      e << eval::tum_line(0.1 * i + 0.003, make_pose({0.5 + 0.002 * sgn, 0.1 * i, 0.804}, qe));
    }
    e << "100.0 0 0 0 0 0 0 1\n";  // no ground truth near: not associated
  }
  const auto G = eval::read_tum(gt), E = eval::read_tum(est);
  ASSERT_EQ(G.size(), 10u);
  ASSERT_EQ(E.size(), 10u);
  const auto r = eval::score(G, E, {}, 0.02);
  ASSERT_EQ(r.summary.frames, 9);
  EXPECT_NEAR(r.summary.rms_mm[0], 2.0, 1e-3);
  EXPECT_NEAR(r.summary.rms_mm[1], 0.0, 1e-3);
  EXPECT_NEAR(r.summary.rms_mm[2], 4.0, 1e-3);
  EXPECT_NEAR(r.summary.rms_deg[0], 0.0, 1e-4);
  EXPECT_NEAR(r.summary.rms_deg[1], 0.0, 1e-4);
  EXPECT_NEAR(r.summary.rms_deg[2], 3.0, 1e-4);
  EXPECT_DOUBLE_EQ(r.summary.tracked_fraction, 1.0);
  // With a window smaller than the 3 ms lag nothing associates.
  EXPECT_EQ(eval::score(G, E, {}, 0.001).summary.frames, 0);
}

TEST(Score, MalformedTumLineIsAnErrorNamingFileAndLine) {
  const std::string p = tmp_path("bad.txt");
  {
    std::ofstream f(p);
    f << "0 0 0 0 0 0 0 1\n0.1 0 0 zero 0 0 0 1\n";
  }
  try {
    eval::read_tum(p);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":2:"), std::string::npos) << e.what();
  }
  {
    std::ofstream f(p);
    f << "0 0 0 0 0 0 0 0\n";
  }
  EXPECT_THROW(eval::read_tum(p), std::runtime_error);
  EXPECT_THROW(eval::read_tum(tmp_path("does_not_exist.txt")), std::runtime_error);
}

// `tpsc score --json` prints this object: every field by its key, full precision, and null for a
// value that is not a number.
TEST(Score, SummaryJsonHoldsEveryFieldAndNullForANonFiniteValue) {
  eval::Summary s;
  s.frames = 12;
  s.rms_mm[0] = 1.25;
  s.rms_mm[1] = 0.1234567891;
  s.rms_mm[2] = 3;
  s.rms_deg[0] = 0.5;
  s.rms_deg[1] = std::nan("");
  s.rms_deg[2] = 2;
  s.rms_deg_symmetry = 7;
  s.mean_t_mm = 1;
  s.max_t_mm = 4;
  s.mean_r_deg = 0.25;
  s.max_r_deg = 1.5;
  s.tracked_fraction = 0.75;
  const auto j = nlohmann::json::parse(eval::summary_json(s));
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["rms_mm"], nlohmann::json::parse(R"({"x": 1.25, "y": 0.1234567891, "z": 3})"));
  EXPECT_EQ(j["rms_deg"]["roll"], 0.5);
  EXPECT_TRUE(j["rms_deg"]["pitch"].is_null());
  EXPECT_EQ(j["rms_deg"]["yaw"], 2);
  EXPECT_EQ(j["rms_deg_symmetry"], 7);
  EXPECT_EQ(j["rms_mm_symmetry"], 0);
  EXPECT_EQ(j["mean_mm"], 1);
  EXPECT_EQ(j["max_mm"], 4);
  EXPECT_EQ(j["mean_deg"], 0.25);
  EXPECT_EQ(j["max_deg"], 1.5);
  EXPECT_EQ(j["tracked_fraction"], 0.75);
  EXPECT_EQ(j.size(), 10u);
}
