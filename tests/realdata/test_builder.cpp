// The real-data sequence builder: a real object moved through its real scene, read back through
// the sequence source's core, agrees with its ground truth exactly.
#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "realdata_common.h"
#include "tpsc/sequence/builder.h"
#include "tpsc/sequence/sequence.h"

namespace fs = std::filesystem;
using namespace tpsc;

using realdata::iso;

TEST(RealBuilder, MovedMosdBoxMatchesItsGroundTruthInEveryFrame) {
  const std::string scene = realdata::dir() + "/mosd/test0.pcd";
  if (!fs::exists(scene)) GTEST_SKIP() << "real data not found at " << scene;
  realdata::TempDir tmp("builder");
  seq::BuildOptions o;
  o.scene = scene;
  o.label = 20;
  o.out_dir = tmp.path.string();
  o.frames_free = 8;
  o.frames_slide = 6;
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  ASSERT_EQ(r.groundtruth.size(), 14u);
  EXPECT_LT(r.table_rms, 0.005);
  EXPECT_NEAR(r.table.direction[2], 1.0, 1e-6);  // the world's z is the table normal
  EXPECT_NEAR(r.table.point[2], 0.0, 1e-6);
  EXPECT_GT(r.model.size(), 5000u);
  EXPECT_TRUE(r.model.has_colors());
  EXPECT_TRUE(r.model.has_normals());
  // Segment 1 starts lifted; segment 2 lies on the table with roll = pitch = 0.
  const double rest_z = r.groundtruth.back().pose.t[2];  // half the box's height
  EXPECT_GT(rest_z, 0.03);
  EXPECT_LT(rest_z, 0.2);
  EXPECT_NEAR(r.groundtruth[0].pose.t[2], rest_z + o.lift, 1e-9);
  for (std::size_t i = 8; i < 14; ++i) {
    EXPECT_NEAR(r.groundtruth[i].pose.t[2], rest_z, 1e-9);
    const Eigen::Matrix3d R = iso(r.groundtruth[i].pose).linear();
    EXPECT_NEAR(R(2, 2), 1.0, 1e-9) << "frame " << i;
  }

  // Read it back the way the pipeline does.
  seq::SequenceOptions so;
  ASSERT_TRUE(seq::read_cameras((tmp.path / "cameras.yaml").string(), so.cameras, err)) << err;
  so.groundtruth = (tmp.path / "groundtruth.txt").string();
  so.rate_hz = o.rate_hz;
  seq::Sequence s;
  ASSERT_TRUE(s.open(so, err)) << err;
  ASSERT_EQ(s.size(), 14u);
  for (std::size_t f : {std::size_t{0}, std::size_t{5}, std::size_t{13}}) {
    seq::SequenceFrame fr;
    ASSERT_TRUE(s.read(f, fr, err)) << err;
    ASSERT_TRUE(fr.groundtruth.valid) << "frame " << f;
    EXPECT_NEAR(fr.frame.stamp, static_cast<double>(f) / o.rate_hz, 1e-9);
    const auto& view = fr.frame.views[0];
    EXPECT_GT(view.size(), 150000u);  // the real scene is there
    pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
    for (std::size_t i = 0; i < view.size(); ++i)
      pts->push_back(pcl::PointXYZ(view.xyz[3 * i], view.xyz[3 * i + 1], view.xyz[3 * i + 2]));
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(pts);
    const Eigen::Isometry3d cam_from_obj = iso(fr.frame.cameras[0].world_from_camera).inverse() *
                                           iso(fr.groundtruth.world_from_object);
    std::size_t hit = 0, facing = 0;
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (std::size_t i = 0; i < r.model.size(); i += 5) {
      const Eigen::Vector3d p =
          cam_from_obj *
          Eigen::Vector3d(r.model.xyz[3 * i], r.model.xyz[3 * i + 1], r.model.xyz[3 * i + 2]);
      const Eigen::Vector3d n =
          cam_from_obj.linear() * Eigen::Vector3d(r.model.normal[3 * i], r.model.normal[3 * i + 1],
                                                  r.model.normal[3 * i + 2]);
      if (n.dot(-p) <= 0) continue;  // faces away from the camera: may be hidden
      ++facing;
      tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, idx, d2);
      if (d2[0] < 1e-4f * 1e-4f * 4) ++hit;  // within 0.2 mm: the very point, moved
    }
    ASSERT_GT(facing, 200u);
    EXPECT_GT(static_cast<double>(hit), 0.6 * static_cast<double>(facing)) << "frame " << f;
  }
}
