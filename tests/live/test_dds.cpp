// The DDS plugins with real Cyclone DDS participants and the real tpsc_dds.so: clouds through the
// source, malformed PointCloud2 skipped and counted, a topic of another type refused (exit 2).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "tpsc/dds/dds.h"
#include "tpsc/framework/host.h"

namespace {
using namespace tpsc;

// Loopback only, a domain of this process's own: other runs on the machine cannot interfere.
class Dds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    domain_ = 120 + static_cast<int>(getpid() % 100);
    setenv("ROS_DOMAIN_ID", std::to_string(domain_).c_str(), 1);
    setenv("CYCLONEDDS_URI",
           "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface "
           "name=\"lo\"/></Interfaces></General></Domain></CycloneDDS>",
           1);
    registry_ = new fw::PluginRegistry();
    registry_->load_directories({TPSC_BUILD_PLUGIN_DIR});
  }
  static std::shared_ptr<sdk::Node> source(const std::string& params) {
    return std::dynamic_pointer_cast<sdk::Node>(
        fw::create_component(*registry_, "tpsc.dds.source.pointcloud", params));
  }
  // process() until the source delivers a frame (it returns empty-handed while idle).
  static bool next(sdk::Node& src, sdk::FrameIO& io, double timeout_s = 5.0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
      io.outputs().clear();
      src.process(io);
      if (!io.outputs().empty()) return true;
    }
    return false;
  }
  static void wait_matched(const dds::CloudPublisher& pub) {
    for (int i = 0; i < 250 && pub.matched_readers() == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_GT(pub.matched_readers(), 0) << pub.topic() << ": the source's reader never matched";
  }
  static sdk::PointCloud cloud(std::size_t n) {
    sdk::PointCloud c;
    for (std::size_t i = 0; i < n; ++i) {
      c.xyz.insert(c.xyz.end(), {0.001f * i, -0.002f * i, 1.0f + 0.0001f * i});
      c.rgb.insert(c.rgb.end(), {static_cast<std::uint8_t>(i), 7, 200});
    }
    return c;
  }
  static int domain_;
  static fw::PluginRegistry* registry_;
};
int Dds::domain_ = 0;
fw::PluginRegistry* Dds::registry_ = nullptr;

TEST(DdsNames, TopicsGetTheRos2Prefix) {
  EXPECT_EQ(dds::ros_topic("/camera/depth/points"), "rt/camera/depth/points");
  EXPECT_EQ(dds::ros_topic("cam0/points"), "rt/cam0/points");
  EXPECT_EQ(dds::ros_topic("rt/cam0/points"), "rt/cam0/points");
}

TEST(DdsNames, PointCloud2ChecksNameTheProblem) {
  std::vector<std::uint8_t> data(12 * 4);
  dds::CloudMessage m;
  m.width = 4;
  m.point_step = 12;
  m.row_step = 48;
  m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}};
  m.data = data.data();
  m.data_size = data.size();
  EXPECT_EQ(dds::check_cloud(m), "");
  auto bad = m;
  bad.fields.pop_back();
  EXPECT_EQ(dds::check_cloud(bad), "no field 'z'");
  bad = m;
  bad.point_step = 8;
  bad.row_step = 32;
  bad.data_size = 32;
  EXPECT_NE(dds::check_cloud(bad).find("past point_step 8"), std::string::npos);
  bad = m;
  bad.data_size = 40;
  EXPECT_EQ(dds::check_cloud(bad), "data holds 40 bytes, row_step * height = 48");
  bad = m;
  bad.fields[1].datatype = 8;
  EXPECT_NE(dds::check_cloud(bad).find("not FLOAT32"), std::string::npos);
}

TEST_F(Dds, CloudsArriveWithTheirStampsPointsAndColours) {
  auto src = source("{topics: /tpsc_test/rt_cloud, type_check: 0, poses: [1, 2, 3, 0, 0, 0, 1]}");
  ASSERT_TRUE(src);
  dds::CloudPublisher pub(domain_, "/tpsc_test/rt_cloud");
  EXPECT_EQ(pub.topic(), "rt/tpsc_test/rt_cloud");
  wait_matched(pub);
  const auto c = cloud(1000);
  pub.publish(c, 12.25, "cam");
  sdk::FrameIO io;
  ASSERT_TRUE(next(*src, io));
  EXPECT_DOUBLE_EQ(io.stamp, 12.25);
  auto f = io.input<sdk::RgbdFrame>("frame");
  ASSERT_FALSE(f);  // outputs, not inputs: read them as the host does
  const auto& pkt = io.outputs().at("frame");
  const auto* frame = static_cast<const sdk::RgbdFrame*>(pkt.data.get());
  ASSERT_EQ(frame->views.size(), 1u);
  EXPECT_EQ(frame->views[0].xyz, c.xyz);
  EXPECT_EQ(frame->views[0].rgb, c.rgb);
  EXPECT_DOUBLE_EQ(frame->cameras[0].world_from_camera.t[2], 3.0);
  sdk::Report r;
  src->finish(r);
}

TEST_F(Dds, MalformedCloudsAreSkippedWithOneWarningAndCounted) {
  auto src = source("{topics: /tpsc_test/bad_cloud, type_check: 0}");
  dds::CloudPublisher pub(domain_, "/tpsc_test/bad_cloud");
  wait_matched(pub);
  std::vector<std::uint8_t> data(16 * 10, 0);
  dds::CloudMessage good;
  good.stamp = 1.0;
  good.width = 10;
  good.point_step = 16;
  good.row_step = 160;
  good.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"rgb", 12, 7, 1}};
  good.data = data.data();
  good.data_size = data.size();
  auto no_z = good, step = good, size = good;
  no_z.fields.erase(no_z.fields.begin() + 2);
  step.point_step = 10;  // rgb ends past it
  step.row_step = 100;
  step.data_size = 100;
  size.data_size = 150;  // != row_step * height
  // The log goes where spdlog's default logger writes: stderr in `tpsc`, stdout in a test.
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  for (const auto* m : {&no_z, &step, &size}) {
    pub.publish_raw(*m);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  good.stamp = 2.0;
  pub.publish_raw(good);
  sdk::FrameIO io;
  const bool got = next(*src, io);
  sdk::Report r;
  src->finish(r);
  const std::string err =
      testing::internal::GetCapturedStderr() + testing::internal::GetCapturedStdout();
  ASSERT_TRUE(got) << err;
  EXPECT_DOUBLE_EQ(io.stamp, 2.0);
  std::size_t lines = 0;
  std::istringstream in(err);
  for (std::string l; std::getline(in, l);)
    if (l.find("malformed PointCloud2") != std::string::npos) {
      ++lines;
      EXPECT_NE(l.find("rt/tpsc_test/bad_cloud"), std::string::npos) << l;
      EXPECT_NE(l.find("no field 'z'"), std::string::npos) << l;
    }
  EXPECT_EQ(lines, 1u) << err;
  bool counted = false;
  for (const auto& [k, v] : r.entries())
    if (k == "malformed") counted = v == "3";
  EXPECT_TRUE(counted) << "report: malformed != 3";
}

TEST_F(Dds, ATopicOfAnotherTypeExits2AtConfigure) {
  dds::PoseStampedPublisher pose(domain_, "/tpsc_test/not_a_cloud");
  sdk::Pose p;
  pose.publish(p, 1.0, "world");
  const std::string err = std::string(TPSC_TEST_TMP) + "/wrong_type.err";
  const std::string cmd = std::string(TPSC_EXE) + " run " + TPSC_SOURCE_DIR +
                          "/pipelines/live.yaml --set source.topics=/tpsc_test/not_a_cloud "
                          "--set source.type_check=5 --frames 1 2> " +
                          err;
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream in(err);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("topic rt/tpsc_test/not_a_cloud carries "
                      "geometry_msgs::msg::dds_::PoseStamped_, not sensor_msgs/msg/PointCloud2"),
            std::string::npos)
      << text;
}

}  // namespace
