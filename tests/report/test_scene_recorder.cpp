// The scene recorder's decimation and encoding (plugins/scene_recorder): what the report's 3-D
// view draws.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "recorder.h"

namespace sr = tpsc::scene_recorder;

namespace {

// A 2 m x 2 m plane at z = 0 sampled every 2 mm (1M points), grey, with a red patch.
tpsc::sdk::PointCloud plane() {
  tpsc::sdk::PointCloud c;
  for (int i = 0; i < 1000; ++i)
    for (int j = 0; j < 1000; ++j) {
      const float x = -1.0f + 0.002f * i, y = -1.0f + 0.002f * j;
      c.xyz.insert(c.xyz.end(), {x, y, 0.0f});
      const bool red = std::fabs(x) < 0.1f && std::fabs(y) < 0.1f;
      c.rgb.insert(c.rgb.end(), {static_cast<std::uint8_t>(red ? 255 : 100), 100, 100});
    }
  return c;
}

void decode(const std::uint8_t* p, float xyz[3]) {
  for (int k = 0; k < 3; ++k)
    xyz[k] = static_cast<std::int16_t>(p[2 * k] | (p[2 * k + 1] << 8)) / 1000.0f;
}

}  // namespace

TEST(SceneRecorder, EncodesMillimetresLittleEndianThenColour) {
  const float xyz[3] = {1.2345f, -0.0014f, 32.0f};
  const std::uint8_t rgb[3] = {1, 2, 3};
  std::uint8_t out[sr::kPointBytes];
  sr::encode_point(xyz, rgb, out);
  float back[3];
  decode(out, back);
  EXPECT_FLOAT_EQ(back[0], 1.235f);  // 1234.5 mm rounds away from zero
  EXPECT_FLOAT_EQ(back[1], -0.001f);
  EXPECT_FLOAT_EQ(back[2], 32.0f);
  EXPECT_EQ(out[0], 1235 & 0xFF);
  EXPECT_EQ(out[1], 1235 >> 8);
  EXPECT_EQ(out[6], 1);
  EXPECT_EQ(out[8], 3);
}

TEST(SceneRecorder, KeepsAtMostMaxPointsFinerNearTheObjectAndTheSameTwice) {
  const auto cloud = plane();
  sr::Decimation d;
  d.leaf = 0.1;
  d.object_leaf = 0.01;
  d.object_radius = 0.1;
  d.center = {0, 0, 0};
  d.max_points = 1000;
  const auto bytes = sr::decimate(cloud, d);
  ASSERT_EQ(bytes.size() % sr::kPointBytes, 0u);
  const std::size_t n = bytes.size() / sr::kPointBytes;
  EXPECT_LE(n, 1000u);
  std::size_t near = 0, far = 0;
  for (std::size_t i = 0; i < n; ++i) {
    float p[3];
    decode(&bytes[i * sr::kPointBytes], p);
    (std::hypot(p[0], p[1]) <= 0.1 ? near : far)++;
  }
  // Near: a disc of radius 0.1 m at 1 cm cells, ~300 points; far: 4 m^2 at 10 cm cells, ~400.
  EXPECT_GT(near, 200u);
  EXPECT_GT(far, 250u);
  EXPECT_GT(near / (M_PI * 0.01), 20 * far / 4.0) << "the object's neighbourhood is not finer";
  EXPECT_EQ(sr::decimate(cloud, d), bytes);
}

TEST(SceneRecorder, ObjectPointsComeFirstWhenTheBudgetIsShortAndRangeDropsTheRest) {
  const auto cloud = plane();
  sr::Decimation d;
  d.leaf = 0.02;  // ~10000 far cells: far over budget
  d.object_leaf = 0.01;
  d.object_radius = 0.1;
  d.max_points = 400;
  auto bytes = sr::decimate(cloud, d);
  std::size_t near = 0;
  for (std::size_t i = 0; i < bytes.size() / sr::kPointBytes; ++i) {
    float p[3];
    decode(&bytes[i * sr::kPointBytes], p);
    near += std::hypot(p[0], p[1]) <= 0.1;
  }
  EXPECT_EQ(bytes.size() / sr::kPointBytes, 400u);
  EXPECT_GE(near, 250u) << "the object's points gave way to the context";
  EXPECT_GE(400u - near, 100u) << "the context keeps a quarter of the budget";

  d.range = 0.5;
  d.max_points = 100000;
  bytes = sr::decimate(cloud, d);
  for (std::size_t i = 0; i < bytes.size() / sr::kPointBytes; ++i) {
    float p[3];
    decode(&bytes[i * sr::kPointBytes], p);
    ASSERT_LE(std::hypot(p[0], p[1]), 0.5 + 1e-3);
  }
}

TEST(SceneRecorder, FramesJsonHoldsPosesStatesAndPointRanges) {
  sr::FrameRecord a;
  a.index = 0;
  a.count = 10;
  a.estimate = tpsc::sdk::Estimate{};
  a.estimate->state = tpsc::sdk::TrackState::Lost;
  a.estimate->particles = 300;
  a.estimate->world_from_object.t = {0.5, 0, 1};
  sr::FrameRecord b;
  b.index = 1;
  b.stamp = 0.05;
  b.first = 10;
  b.count = 5;
  b.groundtruth = tpsc::sdk::Pose{};
  b.groundtruth->q = {0, 0, 0.6, 0.8};
  const auto j = nlohmann::json::parse(sr::frames_json({a, b}, "juice", 7, 0.11));
  EXPECT_EQ(j["format"], "tpsc.sink.scene_recorder/1");
  EXPECT_EQ(j["point_bytes"], sr::kPointBytes);
  EXPECT_EQ(j["model"], nlohmann::json::parse(R"({"name": "juice", "points": 7, "radius": 0.11})"));
  ASSERT_EQ(j["frames"].size(), 2u);
  const auto& f0 = j["frames"][0];
  EXPECT_EQ(f0["index"], 0);
  EXPECT_EQ(f0["first"], 0);
  EXPECT_EQ(f0["count"], 10);
  EXPECT_EQ(f0["estimate"]["state"], "lost");
  EXPECT_EQ(f0["estimate"]["particles"], 300);
  EXPECT_EQ(f0["estimate"]["t"], nlohmann::json::parse("[0.5, 0, 1]"));
  EXPECT_EQ(f0["estimate"]["q"], nlohmann::json::parse("[0, 0, 0, 1]"));
  EXPECT_FALSE(f0.contains("groundtruth"));
  const auto& f1 = j["frames"][1];
  EXPECT_EQ(f1["stamp"], 0.05);
  EXPECT_EQ(f1["first"], 10);
  EXPECT_EQ(f1["count"], 5);
  EXPECT_EQ(f1["groundtruth"]["q"], nlohmann::json::parse("[0, 0, 0.6, 0.8]"));
  EXPECT_FALSE(f1.contains("estimate"));
}

TEST(SceneRecorder, FramesJsonKeepsAModelNameWithQuotesBackslashesAndControlCharacters) {
  const std::string name = "ju\"ice\\ \x01\t\n\x1f carton";
  const std::string text = sr::frames_json({}, name, 7, 0.11);
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(text)) << text;
  EXPECT_EQ(j["model"]["name"], name);
  EXPECT_TRUE(j["frames"].is_array());
}

TEST(SceneRecorder, FramesJsonReplacesBytesOfAModelNameThatAreNotUtf8) {
  const std::string text = sr::frames_json({}, "caf\xe9", 7, 0.11);
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(text)) << text;
  EXPECT_EQ(j["model"]["name"], "caf\xef\xbf\xbd");  // U+FFFD
}
