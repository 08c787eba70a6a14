// The sequence source's core on real recordings and on every kind of broken input.
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "realdata_common.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/sequence.h"

namespace fs = std::filesystem;
using namespace tpsc;

TEST(RealSequence, GrabberSequenceReadsThreeFramesStampedFromNames) {
  const std::string dir = realdata::dir() + "/pcl/grabber_sequence";
  if (!fs::exists(dir)) GTEST_SKIP() << "real data not found at " << dir;
  seq::Sequence s;
  seq::SequenceOptions o;
  o.path = dir;
  o.require_color = true;
  std::string err;
  ASSERT_TRUE(s.open(o, err)) << err;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.timestamp_source(), "names");
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double dt = s.stamp(i) - s.stamp(i - 1);
    EXPECT_GT(dt, 0.2) << "frame " << i;
    EXPECT_LT(dt, 0.3) << "frame " << i;
  }
  // 2012-12-14 14:22:55.814212 UTC
  EXPECT_NEAR(s.stamp(0), 1355494975.814212, 1e-5);
  for (std::size_t i = 0; i < s.size(); ++i) {
    seq::SequenceFrame f;
    ASSERT_TRUE(s.read(i, f, err)) << err;
    ASSERT_EQ(f.frame.views.size(), 1u);
    const auto& v = f.frame.views[0];
    EXPECT_GT(v.size(), 100000u);
    EXPECT_LT(v.size(), 640u * 480u);  // NaN (no depth) points were skipped
    EXPECT_TRUE(v.has_colors());
    for (float x : v.xyz) ASSERT_TRUE(std::isfinite(x));
    EXPECT_EQ(f.frame.cameras[0].intrinsics.width, 640);
    EXPECT_NEAR(f.frame.cameras[0].intrinsics.fx, 525.0, 60.0);
    EXPECT_NEAR(f.frame.cameras[0].intrinsics.cx, 320.0, 20.0);
    EXPECT_FALSE(f.groundtruth.valid);
  }
}

TEST(RealSequence, LabelledMosdSceneLoadsWithLabelsAndColours) {
  const std::string file = realdata::dir() + "/mosd/test0.pcd";
  if (!fs::exists(file)) GTEST_SKIP() << "real data not found at " << file;
  seq::LoadedCloud c;
  std::string err;
  ASSERT_TRUE(seq::load_cloud(file, c, err)) << err;
  EXPECT_TRUE(c.organized());
  EXPECT_EQ(c.label.size(), c.cloud.size());
  EXPECT_EQ(c.pixel.size(), c.cloud.size());
  EXPECT_TRUE(c.cloud.has_colors());
  std::size_t table = 0;
  for (auto l : c.label) table += (l >= 1 && l <= 9);
  EXPECT_GT(table, 10000u);
}

TEST(RealSequence, FileNamesGiveTimesOrIndices) {
  EXPECT_NEAR(*seq::stamp_from_name("frame_20121214T142256.068683.pcd"), 1355494976.068683, 1e-5);
  EXPECT_NEAR(*seq::stamp_from_name("1305031102.175304.pcd"), 1305031102.175304, 1e-6);
  EXPECT_FALSE(seq::stamp_from_name("cloud0001.pcd").has_value());
  EXPECT_EQ(*seq::index_from_name("cloud0017.pcd"), 17);
  EXPECT_FALSE(seq::index_from_name("cloud.pcd").has_value());
}

TEST(RealSequence, IndexedNamesUseRateAndMotionGroundTruthIsCameraFrame) {
  realdata::TempDir tmp("seq_motion");
  // Three small ASCII frames named like the Choi & Christensen dataset.
  for (int i = 1; i <= 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "cloud%04d.pcd", i);
    realdata::write_ascii_pcd(tmp.path / name, "x y z rgb", {{0.1f * i, 0, 1, 0}, {0, 0.1f, 1, 0}});
  }
  // Object-to-camera poses: translation (0, 0, 1 + 0.01 i), 90 deg about z for the last one.
  std::ofstream m(tmp.path / "gt.motion");
  m << "1 0 0 0  0 1 0 0  0 0 1 1.01  0 0 0 1\n";
  m << "1 0 0 0  0 1 0 0  0 0 1 1.02  0 0 0 1\n";
  m << "0 -1 0 0  1 0 0 0  0 0 1 1.03  0 0 0 1\n";
  m.close();
  seq::SequenceOptions o;
  o.path = tmp.path.string();
  o.rate_hz = 10.0;
  o.groundtruth = (tmp.path / "gt.motion").string();
  seq::CameraSpec cam;
  cam.world_from_camera = seq::pose_from_list({0.5, 0, 0, 0, 0, 0, 1});  // camera 0.5 m along x
  o.cameras = {cam};
  seq::Sequence s;
  std::string err;
  ASSERT_TRUE(s.open(o, err)) << err;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.timestamp_source(), "name index / rate_hz");
  EXPECT_NEAR(s.stamp(2) - s.stamp(0), 0.2, 1e-9);
  seq::SequenceFrame f;
  ASSERT_TRUE(s.read(2, f, err)) << err;
  ASSERT_TRUE(f.groundtruth.valid);
  EXPECT_NEAR(f.groundtruth.world_from_object.t[0], 0.5, 1e-9);  // camera pose applied
  EXPECT_NEAR(f.groundtruth.world_from_object.t[2], 1.03, 1e-9);
  EXPECT_NEAR(f.groundtruth.world_from_object.q[2], std::sqrt(0.5), 1e-6);
  EXPECT_NEAR(f.frame.cameras[0].world_from_camera.t[0], 0.5, 1e-12);
}

TEST(RealSequence, TumGroundTruthMatchesFramesByListStamps) {
  realdata::TempDir tmp("seq_tum");
  realdata::write_ascii_pcd(tmp.path / "a.pcd", "x y z", {{0, 0, 1}});
  realdata::write_ascii_pcd(tmp.path / "b.pcd", "x y z", {{0, 0, 1}});
  std::ofstream(tmp.path / "list.txt") << "# stamp file\n100.0 a.pcd\n100.5 b.pcd\n";
  std::ofstream(tmp.path / "gt.txt") << "100.0 1 2 3 0 0 0 1\n100.49 4 5 6 0 0 0 1\n";
  seq::SequenceOptions o;
  o.path = (tmp.path / "list.txt").string();
  o.groundtruth = (tmp.path / "gt.txt").string();
  seq::Sequence s;
  std::string err;
  ASSERT_TRUE(s.open(o, err)) << err;
  EXPECT_EQ(s.timestamp_source(), "list");
  seq::SequenceFrame f;
  ASSERT_TRUE(s.read(1, f, err)) << err;
  ASSERT_TRUE(f.groundtruth.valid);
  EXPECT_DOUBLE_EQ(f.groundtruth.world_from_object.t[0], 4.0);
}

// ---- malformed input: one clear line naming the file, never a crash

TEST(RealSequenceErrors, EmptyDirectoryIsReportedByPath) {
  realdata::TempDir tmp("seq_empty");
  std::ofstream(tmp.path / "notes.txt") << "not a frame\n";
  seq::Sequence s;
  seq::SequenceOptions o;
  o.path = tmp.path.string();
  std::string err;
  EXPECT_FALSE(s.open(o, err));
  EXPECT_NE(err.find(tmp.path.string()), std::string::npos) << err;
  EXPECT_NE(err.find("empty directory"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
}

TEST(RealSequenceErrors, MissingDirectoryIsReportedByPath) {
  seq::Sequence s;
  seq::SequenceOptions o;
  o.path = "/nonexistent/frames";
  std::string err;
  EXPECT_FALSE(s.open(o, err));
  EXPECT_NE(err.find("/nonexistent/frames: no such file"), std::string::npos) << err;
}

TEST(RealSequenceErrors, MissingFrameFromListIsReportedByFileName) {
  realdata::TempDir tmp("seq_missing");
  realdata::write_ascii_pcd(tmp.path / "a.pcd", "x y z", {{0, 0, 1}});
  std::ofstream(tmp.path / "list.txt") << "a.pcd\ngone.pcd\n";
  seq::Sequence s;
  seq::SequenceOptions o;
  o.path = (tmp.path / "list.txt").string();
  std::string err;
  ASSERT_TRUE(s.open(o, err)) << err;
  seq::SequenceFrame f;
  EXPECT_TRUE(s.read(0, f, err)) << err;
  EXPECT_FALSE(s.read(1, f, err));
  EXPECT_NE(err.find("gone.pcd: no such file"), std::string::npos) << err;
}

TEST(RealSequenceErrors, TruncatedCompressedRealFrameIsReportedByFileName) {
  const std::string src =
      realdata::dir() + "/pcl/grabber_sequence/frame_20121214T142255.814212.pcd";
  if (!fs::exists(src)) GTEST_SKIP() << "real data not found at " << src;
  realdata::TempDir tmp("seq_trunc");
  const fs::path dst = tmp.path / "frame_20121214T142255.814212.pcd";
  realdata::copy_prefix(src, dst, 600000);
  seq::LoadedCloud c;
  std::string err;
  EXPECT_FALSE(seq::load_cloud(dst.string(), c, err));
  EXPECT_NE(err.find(dst.string() + ": truncated"), std::string::npos) << err;
}

TEST(RealSequenceErrors, TruncatedBinaryAndAsciiPcdAreReported) {
  realdata::TempDir tmp("seq_trunc2");
  sdk::PointCloud pc;
  for (int i = 0; i < 100; ++i) pc.xyz.insert(pc.xyz.end(), {0.01f * i, 0.f, 1.f});
  std::string err;
  ASSERT_TRUE(seq::save_pcd((tmp.path / "full.pcd").string(), pc, err)) << err;
  realdata::copy_prefix(tmp.path / "full.pcd", tmp.path / "cut.pcd",
                        fs::file_size(tmp.path / "full.pcd") - 40);
  seq::LoadedCloud c;
  EXPECT_TRUE(seq::load_cloud((tmp.path / "full.pcd").string(), c, err)) << err;
  EXPECT_EQ(c.cloud.size(), 100u);
  EXPECT_FALSE(seq::load_cloud((tmp.path / "cut.pcd").string(), c, err));
  EXPECT_NE(err.find("cut.pcd: truncated"), std::string::npos) << err;

  std::ofstream(tmp.path / "short.pcd")
      << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT 1\n"
         "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 5\nDATA ascii\n0 0 1\n0 0 1\n";
  EXPECT_FALSE(seq::load_cloud((tmp.path / "short.pcd").string(), c, err));
  EXPECT_NE(err.find("short.pcd: truncated"), std::string::npos) << err;
}

// An ascii body is parsed here, value by value against the header: a word, a value out of its
// type's range, or a line with too few or too many values names the data line.
TEST(RealSequenceErrors, MalformedAsciiValuesNameTheirDataLine) {
  realdata::TempDir tmp("seq_ascii");
  const std::string head =
      "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n";
  const std::pair<const char*, const char*> cases[] = {
      {"0 0 1 3\nCOUNT 0 1 2\n", "data line 2: 'COUNT' is not a value of field 'x'"},
      {"0 0 1 3\n0 0 1 256\n", "data line 2: '256' is not a value of field 'label'"},
      {"0 0 1 3\n\n0 0 1\n", "data line 3 has 3 values, the header declares 4"},
      {"0 0 1 3 4\n0 0 1 3\n", "data line 1 has more than the 4 values"},
  };
  seq::LoadedCloud c;
  std::string err;
  for (const auto& [body, why] : cases) {
    std::ofstream(tmp.path / "bad.pcd") << head << body;
    EXPECT_FALSE(seq::load_cloud((tmp.path / "bad.pcd").string(), c, err)) << body;
    EXPECT_NE(err.find(std::string("bad.pcd: malformed: ") + why), std::string::npos) << err;
  }
  std::ofstream(tmp.path / "good.pcd") << head << "  0.5 -0.25\t1e0 255\n\n0 nan 1 0\n";
  ASSERT_TRUE(seq::load_cloud((tmp.path / "good.pcd").string(), c, err)) << err;
  ASSERT_EQ(c.cloud.size(), 1u);  // the NaN point is dropped
  EXPECT_FLOAT_EQ(c.cloud.xyz[0], 0.5f);
  EXPECT_FLOAT_EQ(c.cloud.xyz[1], -0.25f);
  EXPECT_FLOAT_EQ(c.cloud.xyz[2], 1.0f);
}

TEST(RealSequenceErrors, WrongFieldsAreReportedWithTheFieldsFound) {
  realdata::TempDir tmp("seq_fields");
  realdata::write_ascii_pcd(tmp.path / "uvw.pcd", "u v w", {{0, 0, 1}});
  seq::LoadedCloud c;
  std::string err;
  EXPECT_FALSE(seq::load_cloud((tmp.path / "uvw.pcd").string(), c, err));
  EXPECT_NE(err.find("uvw.pcd: wrong fields: need x y z, has u v w"), std::string::npos) << err;
  // Colour required but absent.
  realdata::write_ascii_pcd(tmp.path / "xyz.pcd", "x y z", {{0, 0, 1}});
  seq::LoadOptions lo;
  lo.require_color = true;
  EXPECT_FALSE(seq::load_cloud((tmp.path / "xyz.pcd").string(), c, err, lo));
  EXPECT_NE(err.find("xyz.pcd: wrong fields: no colour"), std::string::npos) << err;
}

TEST(RealSequenceErrors, AllNanFrameIsReportedByFileName) {
  realdata::TempDir tmp("seq_nan");
  const float n = std::nanf("");
  realdata::write_ascii_pcd(tmp.path / "nan.pcd", "x y z rgb",
                            {{n, n, n, 0}, {n, n, n, 0}, {n, n, n, 0}});
  seq::LoadedCloud c;
  std::string err;
  EXPECT_FALSE(seq::load_cloud((tmp.path / "nan.pcd").string(), c, err));
  EXPECT_NE(err.find("nan.pcd: no finite point (all 3 points are NaN"), std::string::npos) << err;
}

// The direct binary / binary_compressed parse and PCL's ascii path give the same cloud: finite
// points only, in order, with their pixels, colours, normals and labels; extra fields ignored.
TEST(RealSequence, AsciiBinaryAndCompressedPcdReadIdentically) {
  realdata::TempDir tmp("seq_formats");
  pcl::PointCloud<pcl::PointXYZRGBNormal> xyzrgbn;
  pcl::PointCloud<pcl::PointXYZRGBL> labelled;
  const std::uint32_t W = 7, H = 5;
  for (auto* c : {&xyzrgbn}) {
    c->width = W;
    c->height = H;
    c->is_dense = false;
    c->resize(W * H);
  }
  labelled.width = W;
  labelled.height = H;
  labelled.is_dense = false;
  labelled.resize(W * H);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::uint32_t i = 0; i < W * H; ++i) {
    auto& p = xyzrgbn[i];
    const bool hole = i % 4 == 1;
    p.x = hole ? nan : 0.01f * i;
    p.y = -0.02f * i;
    p.z = 1.0f + 0.001f * i;
    p.r = static_cast<std::uint8_t>(3 * i);
    p.g = static_cast<std::uint8_t>(200 - i);
    p.b = 7;
    p.normal_x = 0;
    p.normal_y = 0;
    p.normal_z = 2;      // unnormalised in the file: unit when read
    p.curvature = 0.5f;  // an extra field
    auto& q = labelled[i];
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.r = p.r;
    q.g = p.g;
    q.b = p.b;
    q.label = i % 3 + 10;
  }
  pcl::PCDWriter w;
  ASSERT_EQ(w.writeASCII((tmp.path / "a.pcd").string(), xyzrgbn), 0);
  ASSERT_EQ(w.writeBinary((tmp.path / "b.pcd").string(), xyzrgbn), 0);
  ASSERT_EQ(w.writeBinaryCompressed((tmp.path / "c.pcd").string(), xyzrgbn), 0);
  ASSERT_EQ(w.writeASCII((tmp.path / "la.pcd").string(), labelled), 0);
  ASSERT_EQ(w.writeBinary((tmp.path / "lb.pcd").string(), labelled), 0);
  ASSERT_EQ(w.writeBinaryCompressed((tmp.path / "lc.pcd").string(), labelled), 0);
  std::string err;
  seq::LoadedCloud ref;
  ASSERT_TRUE(seq::load_cloud((tmp.path / "a.pcd").string(), ref, err)) << err;
  const std::size_t finite = W * H - (W * H + 2) / 4;
  ASSERT_EQ(ref.cloud.size(), finite);
  ASSERT_TRUE(ref.cloud.has_normals() && ref.cloud.has_colors());
  EXPECT_EQ(ref.width, W);
  EXPECT_EQ(ref.height, H);
  EXPECT_EQ(ref.pixel[1], 2u);  // pixel 1 is a hole
  EXPECT_FLOAT_EQ(ref.cloud.normal[2], 1.0f);
  EXPECT_EQ(ref.cloud.rgb[3], 6);  // point of pixel 2: r = 6
  for (const char* f : {"b.pcd", "c.pcd"}) {
    SCOPED_TRACE(f);
    seq::LoadedCloud c;
    ASSERT_TRUE(seq::load_cloud((tmp.path / f).string(), c, err)) << err;
    EXPECT_EQ(c.cloud.xyz, ref.cloud.xyz);
    EXPECT_EQ(c.cloud.rgb, ref.cloud.rgb);
    EXPECT_EQ(c.cloud.normal, ref.cloud.normal);
    EXPECT_EQ(c.pixel, ref.pixel);
    EXPECT_EQ(c.fields, ref.fields);
  }
  seq::LoadedCloud la;
  ASSERT_TRUE(seq::load_cloud((tmp.path / "la.pcd").string(), la, err)) << err;
  ASSERT_EQ(la.label.size(), finite);
  EXPECT_EQ(la.label[1], 12u);  // pixel 2
  for (const char* f : {"lb.pcd", "lc.pcd"}) {
    SCOPED_TRACE(f);
    seq::LoadedCloud c;
    ASSERT_TRUE(seq::load_cloud((tmp.path / f).string(), c, err)) << err;
    EXPECT_EQ(c.cloud.xyz, la.cloud.xyz);
    EXPECT_EQ(c.cloud.rgb, la.cloud.rgb);
    EXPECT_EQ(c.label, la.label);
  }
  // A compressed block that does not decompress to the declared size.
  {
    std::ifstream in(tmp.path / "c.pcd", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t body = bytes.find("DATA binary_compressed\n") + 23;
    for (std::size_t i = body + 8; i < bytes.size(); ++i) bytes[i] = static_cast<char>(0xff);
    std::ofstream(tmp.path / "bad.pcd", std::ios::binary) << bytes;
    seq::LoadedCloud c;
    EXPECT_FALSE(seq::load_cloud((tmp.path / "bad.pcd").string(), c, err));
    EXPECT_NE(err.find("bad.pcd: malformed"), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
}

// The region's row spans hold every pixel from which a point of the sphere can be seen, when a
// point's pixel lies up to `margin` pixels from its projection, and they are the silhouette, not
// its rectangle: about pi/4 of the rectangle's pixels.
TEST(RealSequence, RegionSpansHoldEveryPixelThatCanSeeTheSphere) {
  sdk::CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = 525;
  K.fy = 520;
  K.cx = 319.5;
  K.cy = 239.5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  int checked = 0, tight = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const float c[3] = {0.6f * unit(rng), 0.45f * unit(rng), 1.45f + 1.05f * unit(rng)};
    const float radius = 0.165f + 0.135f * unit(rng);
    const double margin = trial % 4 == 0 ? 0.0 : 3.0 * (0.5 + 0.5 * unit(rng));
    SCOPED_TRACE(testing::Message() << "trial " << trial << " centre " << c[0] << " " << c[1] << " "
                                    << c[2] << " radius " << radius << " margin " << margin);
    const seq::Roi roi = seq::roi_for_sphere(c, radius, K, margin);
    ASSERT_TRUE(roi.enabled);
    if (c[2] - radius < 0.05f) continue;  // the whole image
    if (roi.u0 > roi.u1 || roi.v0 > roi.v1) {
      EXPECT_TRUE(roi.span.empty());
    } else {
      ASSERT_EQ(roi.span.size(), 2 * (std::size_t{roi.v1} - roi.v0 + 1));
    }
    for (int s = 0; s < 4000; ++s) {
      float d[3] = {unit(rng), unit(rng), unit(rng)};
      const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(len > 1e-3f) || len > 1.0f) continue;
      const float scale = (s % 2 ? 1.0f / len : 1.0f) * radius;  // half on the surface
      const double x = c[0] + scale * d[0], y = c[1] + scale * d[1], z = c[2] + scale * d[2];
      const double u = std::lround(K.fx * x / z + K.cx + margin * unit(rng));
      const double v = std::lround(K.fy * y / z + K.cy + margin * unit(rng));
      if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
      ++checked;
      ASSERT_GE(v, roi.v0);
      ASSERT_LE(v, roi.v1);
      const std::size_t j = static_cast<std::size_t>(v) - roi.v0;
      ASSERT_GE(u, roi.span[2 * j]) << "row " << v;
      ASSERT_LE(u, roi.span[2 * j + 1]) << "row " << v;
    }
    // Well inside the image and wide: the spans cover at most 85 % of the rectangle.
    const double pr = K.fx * radius / c[2];
    if (roi.u0 > 0 && roi.v0 > 0 && roi.u1 + 1u < 640u && roi.v1 + 1u < 480u && pr > 40 &&
        margin < 1.0) {
      std::size_t in_spans = 0;
      for (std::size_t j = 0; 2 * j < roi.span.size(); ++j)
        if (roi.span[2 * j] <= roi.span[2 * j + 1])
          in_spans += roi.span[2 * j + 1] - roi.span[2 * j] + 1;
      const double rect = (roi.u1 - roi.u0 + 1.0) * (roi.v1 - roi.v0 + 1.0);
      EXPECT_LT(static_cast<double>(in_spans), 0.85 * rect);
      ++tight;
    }
  }
  EXPECT_GT(checked, 100000);
  EXPECT_GT(tight, 5);
}

// A region of interest keeps exactly the points of the whole frame that lie within its sphere, in
// the same order with the same pixels, however the file is encoded.
TEST(RealSequence, RegionOfInterestKeepsExactlyThePointsInItsSphere) {
  realdata::TempDir tmp("seq_roi");
  sdk::CameraIntrinsics K;
  K.width = 64;
  K.height = 48;
  K.fx = K.fy = 50;
  K.cx = 32;
  K.cy = 24;
  pcl::PointCloud<pcl::PointXYZRGB> img;
  img.width = 64;
  img.height = 48;
  img.is_dense = false;
  img.resize(64 * 48);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      auto& p = img[static_cast<std::size_t>(v * 64 + u)];
      const float z = 1.0f + 0.2f * std::sin(0.3f * u) * std::cos(0.2f * v);
      p.x = (u - 32) * z / 50;
      p.y = (v - 24) * z / 50;
      p.z = (u + v) % 7 == 0 ? std::numeric_limits<float>::quiet_NaN() : z;
      p.r = static_cast<std::uint8_t>(u);
      p.g = static_cast<std::uint8_t>(v);
      p.b = 9;
    }
  pcl::PCDWriter w;
  ASSERT_EQ(w.writeBinary((tmp.path / "b.pcd").string(), img), 0);
  ASSERT_EQ(w.writeBinaryCompressed((tmp.path / "c.pcd").string(), img), 0);
  ASSERT_EQ(w.writeASCII((tmp.path / "a.pcd").string(), img), 0);
  const float centre[3] = {0.1f, -0.05f, 1.0f};
  const float radius = 0.12f;
  const seq::Roi roi = seq::roi_for_sphere(centre, radius, K);
  EXPECT_GT(roi.u0, 0u);  // a real rectangle, not the whole image
  EXPECT_LT(roi.u1, 63u);
  EXPECT_LT(roi.v1 - roi.v0, 47u);
  for (const char* f : {"b.pcd", "c.pcd", "a.pcd"}) {
    SCOPED_TRACE(f);
    std::string err;
    seq::LoadedCloud whole, part;
    ASSERT_TRUE(seq::load_cloud((tmp.path / f).string(), whole, err)) << err;
    seq::LoadOptions lo;
    lo.roi = roi;
    ASSERT_TRUE(seq::load_cloud((tmp.path / f).string(), part, err, lo)) << err;
    std::vector<float> xyz;
    std::vector<std::uint8_t> rgb;
    std::vector<std::uint32_t> pixel;
    for (std::size_t i = 0; i < whole.cloud.size(); ++i) {
      const float* p = &whole.cloud.xyz[3 * i];
      const float dx = p[0] - centre[0], dy = p[1] - centre[1], dz = p[2] - centre[2];
      if (dx * dx + dy * dy + dz * dz > radius * radius) continue;
      xyz.insert(xyz.end(), p, p + 3);
      rgb.insert(rgb.end(), &whole.cloud.rgb[3 * i], &whole.cloud.rgb[3 * i + 3]);
      pixel.push_back(whole.pixel[i]);
    }
    ASSERT_GT(pixel.size(), 20u);
    ASSERT_LT(pixel.size(), whole.cloud.size() / 2);
    EXPECT_EQ(part.cloud.xyz, xyz);
    EXPECT_EQ(part.cloud.rgb, rgb);
    EXPECT_EQ(part.pixel, pixel);
    // Trimming the whole frame to the sphere gives the same points (the read-ahead's trim).
    sdk::PointCloud trimmed = whole.cloud;
    EXPECT_EQ(seq::keep_in_sphere(trimmed, centre, radius), pixel.size());
    EXPECT_EQ(trimmed.xyz, xyz);
    EXPECT_EQ(trimmed.rgb, rgb);
    // The whole image gives the intrinsics it was made with; a region gives none.
    ASSERT_TRUE(whole.intrinsics.has_value());
    EXPECT_EQ(whole.intrinsics->width, 64);
    EXPECT_EQ(whole.intrinsics->height, 48);
    EXPECT_NEAR(whole.intrinsics->fx, 50.0, 1e-3);
    EXPECT_NEAR(whole.intrinsics->fy, 50.0, 1e-3);
    EXPECT_NEAR(whole.intrinsics->cx, 32.0, 1e-3);
    EXPECT_NEAR(whole.intrinsics->cy, 24.0, 1e-3);
    EXPECT_FALSE(part.intrinsics.has_value());
    // Without intrinsics the region is the sphere alone over the whole image: the same points,
    // and the image's intrinsics all the same.
    sdk::CameraIntrinsics unknown;
    unknown.width = unknown.height = 0;
    seq::LoadOptions sphere;
    sphere.roi = seq::roi_for_sphere(centre, radius, unknown);
    seq::LoadedCloud only;
    ASSERT_TRUE(seq::load_cloud((tmp.path / f).string(), only, err, sphere)) << err;
    EXPECT_EQ(only.cloud.xyz, xyz);
    EXPECT_EQ(only.pixel, pixel);
    ASSERT_TRUE(only.intrinsics.has_value());
    EXPECT_DOUBLE_EQ(only.intrinsics->fx, whole.intrinsics->fx);
  }
}

TEST(RealSequenceErrors, GarbageAndEmptyFilesAreReportedByFileName) {
  realdata::TempDir tmp("seq_garbage");
  std::ofstream(tmp.path / "junk.pcd") << "this is not a point cloud\n\x01\x02\x03";
  std::ofstream(tmp.path / "junk.ply") << "ply\nformat nonsense\n";
  std::ofstream(tmp.path / "empty.pcd");
  seq::LoadedCloud c;
  std::string err;
  for (const char* f : {"junk.pcd", "junk.ply", "empty.pcd"}) {
    EXPECT_FALSE(seq::load_cloud((tmp.path / f).string(), c, err)) << f;
    EXPECT_NE(err.find((tmp.path / f).string() + ": "), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
}

TEST(RealSequenceErrors, MalformedGroundTruthNamesFileAndLine) {
  realdata::TempDir tmp("seq_gt");
  std::ofstream(tmp.path / "bad.motion") << "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n1 2 3\n";
  std::ofstream(tmp.path / "bad.txt") << "0 1 2 3 0 0 0 1\n1 1 2 x 0 0 0 1\n";
  std::ofstream(tmp.path / "skew.motion") << "2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n";
  std::vector<seq::TimedPose> p;
  std::string err;
  EXPECT_FALSE(seq::read_motion((tmp.path / "bad.motion").string(), p, err));
  EXPECT_NE(err.find("bad.motion:2: expected 16 numbers"), std::string::npos) << err;
  EXPECT_FALSE(seq::read_tum((tmp.path / "bad.txt").string(), p, err));
  EXPECT_NE(err.find("bad.txt:2: not a number: 'x'"), std::string::npos) << err;
  EXPECT_FALSE(seq::read_motion((tmp.path / "skew.motion").string(), p, err));
  EXPECT_NE(err.find("skew.motion:1: the 3x3 block is not a rotation"), std::string::npos) << err;
}

TEST(RealSequence, PlyFramesWithSeparateColoursLoad) {
  realdata::TempDir tmp("seq_ply");
  std::ofstream(tmp.path / "f.ply")
      << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
         "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
         "end_header\n0 0 1 255 0 0\n0.1 0 1 0 0 255\n";
  seq::LoadedCloud c;
  std::string err;
  ASSERT_TRUE(seq::load_cloud((tmp.path / "f.ply").string(), c, err)) << err;
  ASSERT_EQ(c.cloud.size(), 2u);
  ASSERT_TRUE(c.cloud.has_colors());
  EXPECT_EQ(c.cloud.rgb[0], 255);
  EXPECT_EQ(c.cloud.rgb[5], 255);
  EXPECT_EQ(c.cloud.rgb[3], 0);
}
