// The DDS plugins with real Cyclone DDS participants and the real tpsc_dds.so: clouds through the
// source, malformed PointCloud2 skipped and counted, a topic of another type refused (exit 2), the
// sink's pose with covariance read back by a plain Cyclone reader.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>

#include "ros2_msgs.h"  // the generated C types: the test's own reader, not the plugin's code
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

// Both conversion paths: the usual packed x y z at 0 4 8, and fields elsewhere (here after 4
// bytes of padding, rows padded past width * point_step, rgba as UINT32); non-finite points are
// dropped and the others keep their order and colours.
TEST(DdsNames, ReadCloudDropsNonFinitePointsInAnyLayout) {
  for (const std::uint32_t ox : {0u, 4u}) {
    dds::CloudMessage m;
    m.height = 2;
    m.width = 3;
    m.point_step = 20;
    m.row_step = 64;  // 60 used, 4 bytes of row padding
    m.fields = {{"x", ox, 7, 1}, {"y", ox + 4, 7, 1}, {"z", ox + 8, 7, 1}, {"rgba", 16, 6, 1}};
    std::vector<std::uint8_t> data(m.row_step * m.height, 0xee);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    const float pts[6][3] = {{1, 2, 3},   {nan, 0, 0}, {4, 5, 6},
                             {0, inf, 0}, {7, 8, 9},   {0, 0, nan}};
    for (int i = 0; i < 6; ++i) {
      std::uint8_t* p = data.data() + (i / 3) * m.row_step + (i % 3) * m.point_step;
      std::memcpy(p + ox, pts[i], 12);
      const std::uint32_t rgb = 0x00102030u + static_cast<std::uint32_t>(i);
      std::memcpy(p + 16, &rgb, 4);
    }
    m.data = data.data();
    m.data_size = data.size();
    sdk::PointCloud out;
    out.xyz.assign(99, 5.f);  // a reused cloud: nothing of it may remain
    std::string why;
    ASSERT_TRUE(dds::read_cloud(m, out, why)) << why;
    EXPECT_EQ(out.xyz, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9})) << "x at " << ox;
    EXPECT_EQ(out.rgb,
              (std::vector<std::uint8_t>{0x10, 0x20, 0x30, 0x10, 0x20, 0x32, 0x10, 0x20, 0x34}));
  }
}

TEST_F(Dds, CloudsArriveWithTheirStampsPointsAndColours) {
  auto src = source("{topics: [/tpsc_test/rt_cloud], type_check: 0, poses: [1, 2, 3, 0, 0, 0, 1]}");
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
  auto src = source("{topics: [/tpsc_test/bad_cloud], type_check: 0}");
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
                          "/pipelines/live.yaml --set source.topics=[/tpsc_test/not_a_cloud] "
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

// A reliable (the sink's writers use ROS 2's default QoS) or best-effort reader on `dds_topic`,
// created with the plain Cyclone C API in its own participant.
struct RawReader {
  dds_entity_t participant = 0, reader = 0;
  RawReader(int domain, const char* dds_topic, const dds_topic_descriptor_t* desc,
            bool reliable = true) {
    participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
    const dds_entity_t topic = dds_create_topic(participant, desc, dds_topic, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         DDS_SECS(1));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
    reader = dds_create_reader(participant, topic, q, nullptr);
    dds_delete_qos(q);
  }
  ~RawReader() { dds_delete(participant); }
  bool matched() const {
    dds_subscription_matched_status_t st{};
    return dds_get_subscription_matched_status(reader, &st) == DDS_RETCODE_OK &&
           st.current_count > 0;
  }
  // Takes one sample into `out` (the caller's type), waiting up to `timeout_s`.
  template <class T>
  bool take(T& out, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
      void* samples[1] = {nullptr};
      dds_sample_info_t info;
      if (dds_take(reader, samples, &info, 1, 1) > 0) {
        const bool valid = info.valid_data;
        if (valid) out = *static_cast<const T*>(samples[0]);  // plain fields only (no strings)
        dds_return_loan(reader, samples, 1);
        if (valid) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
};

// The sink's PoseWithCovarianceStamped and TrackStatus, read by plain Cyclone readers: the
// estimate's pose and all 36 covariance entries as given; the status's deviations are the square
// roots of the largest eigenvalues of the xyz and rotation blocks.
TEST_F(Dds, TheSinkPublishesThePoseWithItsCovarianceAndTheStatusItsDeviations) {
  RawReader cov(domain_, "rt/tpsc_test/pose_cov",
                &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc);
  RawReader status(domain_, "rt/tpsc_test/status", &tpsc_msgs_msg_dds__TrackStatus__desc);
  auto sink = std::dynamic_pointer_cast<sdk::Node>(fw::create_component(
      *registry_, "tpsc.dds.sink.pose",
      "{covariance_topic: /tpsc_test/pose_cov, status_topic: /tpsc_test/status, topic: '', "
      "tf_topic: '', status_line: false, trajectory: false}"));
  ASSERT_TRUE(sink);
  for (int i = 0; i < 250 && !(cov.matched() && status.matched()); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(cov.matched() && status.matched()) << "the sink's writers never matched";
  auto est = std::make_shared<sdk::Estimate>();
  est->stamp = 42.5;
  est->world_from_object.t = {0.1, -0.2, 0.3};
  est->world_from_object.q = {0, 0, std::sin(0.25), std::cos(0.25)};
  // Diagonal blocks diag(4, 1, 9) mm^2 and diag(0.01, 0.04, 0.0025) rad^2; the coupling blocks
  // (which the deviations ignore) distinct values, so every entry is checked.
  auto& c = est->covariance;
  const double diag[6] = {4e-6, 1e-6, 9e-6, 0.01, 0.04, 0.0025};
  for (int r = 0; r < 6; ++r) c[static_cast<std::size_t>(7 * r)] = diag[r];
  for (int r = 0; r < 3; ++r)
    for (int k = 3; k < 6; ++k)
      c[static_cast<std::size_t>(6 * r + k)] = c[static_cast<std::size_t>(6 * k + r)] =
          1e-5 * (r + k);
  sdk::FrameIO io;
  io.inputs()["estimate"] = {sdk::PortType<sdk::Estimate>::name, est};
  ASSERT_TRUE(sink->process(io));
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ got{};
  ASSERT_TRUE(cov.take(got, 5.0)) << "no PoseWithCovarianceStamped on rt/tpsc_test/pose_cov";
  EXPECT_EQ(got.header.stamp.sec, 42);
  EXPECT_EQ(got.header.stamp.nanosec, 500000000u);
  EXPECT_DOUBLE_EQ(got.pose.pose.position.y, -0.2);
  EXPECT_DOUBLE_EQ(got.pose.pose.orientation.z, std::sin(0.25));
  for (std::size_t k = 0; k < 36; ++k)
    EXPECT_DOUBLE_EQ(got.pose.covariance[k], c[k]) << "covariance[" << k << "]";
  tpsc_msgs_msg_dds__TrackStatus_ st{};
  ASSERT_TRUE(status.take(st, 5.0)) << "no TrackStatus";
  EXPECT_NEAR(st.position_std, 3e-3, 1e-12);
  EXPECT_NEAR(st.rotation_std, 0.2, 1e-12);
  sdk::Report r;
  sink->finish(r);
}

sdk::Pose pose_of(Eigen::Vector3d t, const Eigen::Quaterniond& q) {
  sdk::Pose p;
  p.t = {t[0], t[1], t[2]};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}
Eigen::Quaterniond yaw(double deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
}
void expect_pose(const sdk::Pose& got, Eigen::Vector3d t, const Eigen::Quaterniond& q,
                 const std::string& what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got.t[k], t[k], 1e-9) << what << " t" << k;
  const Eigen::Quaterniond g(got.q[3], got.q[0], got.q[1], got.q[2]);
  EXPECT_LT(g.angularDistance(q), 1e-9) << what;
}

TEST(DdsTf, ChainsTransformsUpToTheWorldFrame) {
  dds::TfTree tf;
  // world -> base: 1 m along x, yawed 90 deg; base -> cam: 2 m along base y, yawed 30 deg more.
  ASSERT_TRUE(tf.set("world", "base", pose_of({1, 0, 0}, yaw(90))));
  ASSERT_TRUE(tf.set("/base", "cam", pose_of({0, 2, 0}, yaw(30))));
  auto p = tf.lookup("world", "cam");
  ASSERT_TRUE(p);
  expect_pose(*p, {-1, 0, 0}, yaw(120), "world_from_cam");
  expect_pose(*tf.lookup("/world", "base"), {1, 0, 0}, yaw(90), "world_from_base");
  expect_pose(*tf.lookup("world", "world"), {0, 0, 0}, Eigen::Quaterniond::Identity(), "identity");
  EXPECT_FALSE(tf.lookup("world", "other"));  // no link
  EXPECT_FALSE(tf.lookup("map", "cam"));      // the chain ends at world, not map
  ASSERT_TRUE(tf.set("world", "base", pose_of({0, 0, 1}, Eigen::Quaterniond::Identity())));
  expect_pose(*tf.lookup("world", "cam"), {0, 2, 1}, yaw(30), "after base moved");  // replaced
  EXPECT_FALSE(tf.set("a", "a", sdk::Pose{}));
  EXPECT_FALSE(tf.set("", "a", sdk::Pose{}));
  sdk::Pose zero;
  zero.q = {0, 0, 0, 0};
  EXPECT_FALSE(tf.set("a", "b", zero));
  ASSERT_TRUE(tf.set("cam", "loop1", sdk::Pose{}));
  ASSERT_TRUE(tf.set("loop1", "loop2", sdk::Pose{}));
  ASSERT_TRUE(tf.set("loop2", "loop1", sdk::Pose{}));  // loop1 -> loop2 -> loop1 ...
  EXPECT_FALSE(tf.lookup("world", "loop1"));
}

// What ROS 2's static_transform_publisher is on the wire: a TFMessage writer on rt/tf_static,
// reliable, transient local, keep last 1, that republishes its whole set on each change.
struct StaticTfWriter {
  dds_entity_t participant = 0, writer = 0;
  StaticTfWriter(int domain, const char* dds_topic) {
    participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
    const dds_entity_t topic = dds_create_topic(participant, &tf2_msgs_msg_dds__TFMessage__desc,
                                                dds_topic, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
    writer = dds_create_writer(participant, topic, q, nullptr);
    dds_delete_qos(q);
  }
  ~StaticTfWriter() { dds_delete(participant); }
  struct Tf {
    std::string parent, child;
    sdk::Pose pose;
  };
  void publish(std::vector<Tf> set) {
    std::vector<geometry_msgs_msg_dds__TransformStamped_> ts(set.size());
    for (std::size_t i = 0; i < set.size(); ++i) {
      auto& t = ts[i];
      t.header.frame_id = set[i].parent.data();
      t.child_frame_id = set[i].child.data();
      const auto& p = set[i].pose;
      t.transform.translation = {p.t[0], p.t[1], p.t[2]};
      t.transform.rotation = {p.q[0], p.q[1], p.q[2], p.q[3]};
    }
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms._buffer = ts.data();
    m.transforms._length = m.transforms._maximum = static_cast<std::uint32_t>(ts.size());
    m.transforms._release = false;
    ASSERT_EQ(dds_write(writer, &m), DDS_RETCODE_OK);
  }
};

const sdk::RgbdFrame& frame_of(sdk::FrameIO& io) {
  return *static_cast<const sdk::RgbdFrame*>(io.outputs().at("frame").data.get());
}

// extrinsics: tf. The static transforms were published before the source started (transient
// local); camera 0's frame chains world -> rig -> cam_a; camera 1's frame cam_b has no transform:
// its clouds are left out, with one warning naming the frame, until the broadcaster republishes
// its set with cam_b, then it is fused with that pose.
TEST_F(Dds, ExtrinsicsFromStaticTransformsChainedAndACameraWaitsForItsTransform) {
  StaticTfWriter tf(domain_, "rt/tpsc_test/tf_static");
  const StaticTfWriter::Tf rig{"world", "rig", pose_of({0.5, 0, 1}, yaw(90))};
  const StaticTfWriter::Tf cam_a{"rig", "cam_a", pose_of({0, 1, 0}, yaw(-90))};
  const StaticTfWriter::Tf cam_b{"rig", "cam_b", pose_of({0, -1, 0}, yaw(180))};
  tf.publish({rig, cam_a});
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  auto src = source(
      "{topics: [/tpsc_test/tf_cam0, /tpsc_test/tf_cam1], extrinsics: tf, "
      "tf_topic: /tpsc_test/tf_static, type_check: 0, sync_wait: 0.5}");
  dds::CloudPublisher pub0(domain_, "/tpsc_test/tf_cam0"), pub1(domain_, "/tpsc_test/tf_cam1");
  wait_matched(pub0);
  wait_matched(pub1);
  const auto c = cloud(10);
  std::vector<std::size_t> views;
  std::vector<sdk::RgbdFrame> frames;
  for (int i = 0; i < 3; ++i) {
    if (i == 2) {
      tf.publish({rig, cam_a, cam_b});
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    const double stamp = 1.0 + i;
    pub0.publish(c, stamp, "cam_a");
    pub1.publish(c, stamp, "/cam_b");
    sdk::FrameIO io;
    if (!next(*src, io)) break;
    frames.push_back(frame_of(io));
  }
  sdk::Report r;
  src->finish(r);
  const std::string log =
      testing::internal::GetCapturedStderr() + testing::internal::GetCapturedStdout();
  ASSERT_EQ(frames.size(), 3u) << log;
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(frames[i].cameras.size(), 1u) << "frame " << i << "\n" << log;
    EXPECT_EQ(frames[i].cameras[0].name, "cam0");
  }
  ASSERT_EQ(frames[2].cameras.size(), 2u) << log;
  // world_from_cam_a = (0.5,0,1) + Rz90 (0,1,0) = (-0.5, 0, 1), yaw 0;
  // world_from_cam_b = (0.5,0,1) + Rz90 (0,-1,0) = (1.5, 0, 1), yaw 270.
  for (const auto& f : frames)
    expect_pose(f.cameras[0].world_from_camera, {-0.5, 0, 1}, Eigen::Quaterniond::Identity(),
                "cam0");
  expect_pose(frames[2].cameras[1].world_from_camera, {1.5, 0, 1}, yaw(270), "cam1");
  std::size_t warned = 0, arrived = 0;
  std::istringstream in(log);
  for (std::string l; std::getline(in, l);) {
    if (l.find("no transform from 'world' to its frame '/cam_b'") != std::string::npos) {
      ++warned;
      EXPECT_NE(l.find("rt/tpsc_test/tf_cam1"), std::string::npos) << l;
    }
    if (l.find("the transform to '/cam_b' arrived") != std::string::npos) ++arrived;
  }
  EXPECT_EQ(warned, 1u) << log;
  EXPECT_EQ(arrived, 1u) << log;
  std::string untransformed;
  for (const auto& [k, v] : r.entries())
    if (k == "cameras.cam1.untransformed") untransformed = v;
  EXPECT_EQ(untransformed, "2");
}

TEST_F(Dds, PosesWithExtrinsicsFromTfAreRefused) {
  try {
    source("{topics: [/tpsc_test/x], extrinsics: tf, poses: [0, 0, 0, 0, 0, 0, 1]}");
    FAIL() << "accepted";
  } catch (const fw::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("parameter 'poses': poses are not used with extrinsics: tf"),
              std::string::npos)
        << m;
  }
}

// The in-place reader on the CDR a real Cyclone writer produced: the same message as Cyclone's
// own deserialization; every truncation of it, and another encapsulation, refused with a reason
// (never read past the end).
TEST_F(Dds, CdrReadInPlaceIsCyclonesOwnDeserializationAndRefusesTruncations) {
  RawReader rd(domain_, "rt/tpsc_test/cdr", &sensor_msgs_msg_dds__PointCloud2__desc,
               false);  // the publisher's sensor-data QoS is best effort
  dds::CloudPublisher pub(domain_, "/tpsc_test/cdr");
  wait_matched(pub);
  pub.publish(cloud(5), 7.125, "cam_cdr");
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t info;
  for (int i = 0; i < 250 && dds_takecdr(rd.reader, &sd, 1, &info, DDS_ANY_STATE) <= 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(sd, nullptr) << "no sample";
  std::vector<std::uint8_t> cdr(ddsi_serdata_size(sd));
  ddsi_serdata_to_ser(sd, 0, cdr.size(), cdr.data());
  sensor_msgs_msg_dds__PointCloud2_ msg{};
  ASSERT_TRUE(ddsi_serdata_to_sample(sd, &msg, nullptr, nullptr));
  ddsi_serdata_unref(sd);
  dds::CloudMessage m;
  std::string why;
  ASSERT_TRUE(dds::cloud_from_cdr(cdr.data(), cdr.size(), m, why)) << why;
  EXPECT_DOUBLE_EQ(m.stamp, 7.125);
  EXPECT_EQ(m.frame_id, "cam_cdr");
  EXPECT_EQ(m.width, msg.width);
  EXPECT_EQ(m.height, msg.height);
  EXPECT_EQ(m.point_step, msg.point_step);
  EXPECT_EQ(m.row_step, msg.row_step);
  EXPECT_EQ(m.is_dense, msg.is_dense);
  ASSERT_EQ(m.fields.size(), msg.fields._length);
  for (std::size_t f = 0; f < m.fields.size(); ++f) {
    EXPECT_EQ(m.fields[f].name, msg.fields._buffer[f].name);
    EXPECT_EQ(m.fields[f].offset, msg.fields._buffer[f].offset);
    EXPECT_EQ(m.fields[f].datatype, msg.fields._buffer[f].datatype);
    EXPECT_EQ(m.fields[f].count, msg.fields._buffer[f].count);
  }
  ASSERT_EQ(m.data_size, msg.data._length);
  EXPECT_EQ(std::memcmp(m.data, msg.data._buffer, m.data_size), 0);
  dds_sample_free(&msg, &sensor_msgs_msg_dds__PointCloud2__desc, DDS_FREE_CONTENTS);
  // The message ends with is_dense, then the padding to 4 bytes that the encapsulation options
  // count (their low two bits): every shorter buffer lacks a field.
  const std::size_t end = cdr.size() - (cdr[3] & 3u);
  EXPECT_EQ(end % 4, 1u);  // is_dense, one byte after the 4-aligned data
  for (std::size_t n = 0; n < cdr.size(); ++n) {
    dds::CloudMessage t;
    EXPECT_EQ(dds::cloud_from_cdr(cdr.data(), n, t, why), n >= end) << n << " bytes";
    EXPECT_EQ(why.find('\n'), std::string::npos);
  }
  auto be = cdr;
  be[1] = 0x00;  // CDR big endian
  EXPECT_FALSE(dds::cloud_from_cdr(be.data(), be.size(), m, why));
  EXPECT_EQ(why, "not little-endian XCDR1");
}

// The fuzz seeds of the in-place reader (tests/fuzz/seeds/pointcloud2_cdr) are messages it
// accepts, so that fuzzing starts past the header checks.
TEST(DdsNames, CdrFuzzSeedsAreReadableMessages) {
  const std::string dir = std::string(TPSC_SOURCE_DIR) + "/tests/fuzz/seeds/pointcloud2_cdr/";
  const std::pair<const char*, std::size_t> seeds[] = {{"xyz_rgb_nan.bin", 2},
                                                       {"organised_padded_rgba.bin", 4}};
  for (const auto& [name, points] : seeds) {
    std::ifstream in(dir + name, std::ios::binary);
    const std::vector<std::uint8_t> cdr{std::istreambuf_iterator<char>(in),
                                        std::istreambuf_iterator<char>()};
    dds::CloudMessage m;
    std::string why;
    ASSERT_TRUE(dds::cloud_from_cdr(cdr.data(), cdr.size(), m, why)) << name << ": " << why;
    sdk::PointCloud out;
    ASSERT_TRUE(dds::read_cloud(m, out, why)) << name << ": " << why;
    EXPECT_EQ(out.size(), points) << name;
    EXPECT_EQ(out.rgb.size(), 3 * points) << name;
  }
}

}  // namespace
