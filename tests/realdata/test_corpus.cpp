// The robustness corpus generator: path-mode sequences move as requested (speed, jumps, lift-off,
// holds), dropped frames and occluders show in the frames read back, and corpus specs load,
// expand, fail with one-line errors and build sequences whose events.yaml reads back.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "realdata_common.h"
#include "tpsc/sequence/builder.h"
#include "tpsc/sequence/corpus.h"
#include "tpsc/sequence/sequence.h"

#ifndef TPSC_SOURCE_DIR
#define TPSC_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;
using namespace tpsc;

using realdata::iso;

namespace {
double step_mm(const seq::BuildResult& r, std::size_t f) {
  return 1e3 *
         (iso(r.groundtruth[f].pose).translation() - iso(r.groundtruth[f - 1].pose).translation())
             .norm();
}
double step_deg(const seq::BuildResult& r, std::size_t f) {
  const Eigen::Matrix3d d =
      iso(r.groundtruth[f - 1].pose).linear().transpose() * iso(r.groundtruth[f].pose).linear();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
}
double yaw(const seq::BuildResult& r, std::size_t f) {
  const Eigen::Matrix3d R = iso(r.groundtruth[f].pose).linear();
  return std::atan2(R(1, 0), R(0, 0)) * 180.0 / M_PI;
}
bool held(const seq::SequenceEvents& ev, int f) {
  for (const auto& h : ev.holds)
    if (f >= h.first && f <= h.last) return true;
  return false;
}

std::string scene(const std::string& name) { return realdata::dir() + "/mosd/" + name + ".pcd"; }

seq::BuildOptions path_options(const std::string& name, std::uint32_t label, int frames, double mm,
                               double deg) {
  seq::BuildOptions o;
  o.scene = scene(name);
  o.label = label;
  o.frames = frames;
  o.speed_mm = mm;
  o.speed_deg = deg;
  return o;
}
}  // namespace

#define REQUIRE_SCENE(name) \
  if (!fs::exists(scene(name))) GTEST_SKIP() << "real data not found at " << scene(name)

TEST(RealCorpus, PathGroundTruthMovesAtTheRequestedSpeedPerFrame) {
  REQUIRE_SCENE("test0");
  for (const double mm : {2.0, 10.0, 20.0}) {
    seq::BuildOptions o = path_options("test0", 20, 80, mm, mm / 5.0);
    o.hold = 5;
    seq::BuildResult r;
    std::string err;
    ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
    ASSERT_EQ(r.groundtruth.size(), 80u);
    const double rest_z = r.groundtruth[0].pose.t[2];
    double sum_mm = 0, sum_deg = 0;
    int moving = 0, stops = 0;
    for (std::size_t f = 1; f < r.groundtruth.size(); ++f) {
      // On the table, upright: no lift, no tilt without --lift-off.
      EXPECT_NEAR(r.groundtruth[f].pose.t[2], rest_z, 1e-9) << "frame " << f;
      EXPECT_NEAR(iso(r.groundtruth[f].pose).linear()(2, 2), 1.0, 1e-9) << "frame " << f;
      if (held(r.events, static_cast<int>(f))) {
        EXPECT_EQ(step_mm(r, f), 0.0) << "held frame " << f;
        continue;
      }
      sum_mm += step_mm(r, f);
      sum_deg += step_deg(r, f);
      ++moving;
      if (f + 1 < r.groundtruth.size() && step_mm(r, f) < 0.1 * mm && step_mm(r, f + 1) < 0.1 * mm)
        ++stops;
    }
    EXPECT_NEAR(sum_mm / moving, mm, 0.15 * mm) << mm << " mm per frame requested";
    EXPECT_NEAR(sum_deg / moving, mm / 5.0, 0.15 * mm / 5.0) << mm << " mm per frame requested";
    EXPECT_NEAR(r.events.mean_mm, sum_mm / moving, 1e-6);
    EXPECT_GE(r.events.holds.size(), 1u) << "holds at stops";
    EXPECT_GE(stops + static_cast<int>(r.events.holds.size()), 2) << "the path comes to rest";
    // Deterministic from the path seed.
    seq::BuildResult again;
    ASSERT_TRUE(seq::build_sequence(o, again, err)) << err;
    EXPECT_EQ(again.groundtruth.back().pose.t, r.groundtruth.back().pose.t);
  }
}

TEST(RealCorpus, JumpAppearsExactlyAtItsFrameWithItsSize) {
  REQUIRE_SCENE("test0");
  seq::BuildOptions o = path_options("test0", 20, 60, 10.0, 2.0);
  o.jumps.push_back({30, 5.0, 15.0});
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  ASSERT_EQ(r.events.jumps.size(), 1u);
  EXPECT_EQ(r.events.jumps[0].frame, 30);
  for (std::size_t f = 1; f < r.groundtruth.size(); ++f) {
    if (f == 30) continue;
    EXPECT_LT(step_mm(r, f), 10.0 * M_PI / 2 + 1e-6) << "no other jump at frame " << f;
  }
  // The jump is the step at 30 less the motion around it (smooth: the mean of its neighbours').
  const Eigen::Vector3d t29 = iso(r.groundtruth[29].pose).translation(),
                        t30 = iso(r.groundtruth[30].pose).translation(),
                        t28 = iso(r.groundtruth[28].pose).translation(),
                        t31 = iso(r.groundtruth[31].pose).translation();
  const Eigen::Vector3d jump = (t30 - t29) - 0.5 * ((t29 - t28) + (t31 - t30));
  EXPECT_NEAR(jump.norm(), 0.05, 0.002);
  EXPECT_NEAR(jump.z(), 0.0, 1e-9) << "horizontal";
  auto wrap = [](double a) { return std::remainder(a, 360.0); };
  const double dyaw = wrap(yaw(r, 30) - yaw(r, 29)) -
                      0.5 * (wrap(yaw(r, 29) - yaw(r, 28)) + wrap(yaw(r, 31) - yaw(r, 30)));
  EXPECT_NEAR(dyaw, 15.0, 0.5);
}

TEST(RealCorpus, LiftedFramesAreTheLiftHeightAboveTheTable) {
  REQUIRE_SCENE("test31");
  seq::BuildOptions o = path_options("test31", 30, 60, 10.0, 2.0);
  o.lift_off = 0.06;
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  const auto& ev = r.events;
  ASSERT_GE(ev.lift_first, 1);
  ASSERT_GT(ev.lift_last, ev.lift_first + 5);
  EXPECT_LE(ev.lift_first, 30);
  EXPECT_GE(ev.lift_last, 30);
  EXPECT_DOUBLE_EQ(ev.lift_height, 0.06);
  const double rest_z = r.groundtruth[0].pose.t[2];
  int at_height = 0;
  for (std::size_t f = 0; f < r.groundtruth.size(); ++f) {
    const double above = r.groundtruth[f].pose.t[2] - rest_z;
    const int fi = static_cast<int>(f);
    if (fi < ev.lift_first || fi > ev.lift_last) {
      EXPECT_NEAR(above, 0.0, 1e-9) << "frame " << f << " rests on the table";
    } else {
      EXPECT_GT(above, 0.0) << "frame " << f;
      EXPECT_LE(above, 0.06 + 1e-9) << "frame " << f;
      if (std::fabs(above - 0.06) < 1e-9) ++at_height;
    }
  }
  EXPECT_GE(at_height, 3) << "carried at H";
}

TEST(RealCorpus, DroppedFramesAreAbsentAndTheirStampsSkippedWhenReadBack) {
  REQUIRE_SCENE("test0");
  realdata::TempDir tmp("corpus_drop");
  seq::BuildOptions o = path_options("test0", 20, 16, 10.0, 2.0);
  o.drop = {5, 6, 12};
  o.rate_hz = 20;
  o.out_dir = tmp.path.string();
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  ASSERT_EQ(r.frames.size(), 13u);
  for (int d : o.drop) {
    char name[32];
    std::snprintf(name, sizeof name, "cloud%04d.pcd", d);
    EXPECT_FALSE(fs::exists(tmp.path / "frames" / name)) << name;
  }
  seq::SequenceOptions so;
  ASSERT_TRUE(seq::read_cameras((tmp.path / "cameras.yaml").string(), so.cameras, err)) << err;
  so.groundtruth = (tmp.path / "groundtruth.txt").string();
  seq::Sequence s;
  ASSERT_TRUE(s.open(so, err)) << err;
  EXPECT_EQ(s.timestamp_source(), "list");
  ASSERT_EQ(s.size(), 13u);
  const std::vector<int> expected = {0, 1, 2, 3, 4, 7, 8, 9, 10, 11, 13, 14, 15};
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(s.stamp(i), expected[i] / 20.0, 1e-9) << "entry " << i;
    sdk::Pose gt;
    ASSERT_TRUE(s.groundtruth(i, gt)) << "entry " << i;
    EXPECT_EQ(r.recorded[i], expected[i]);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(gt.t[k], r.groundtruth[i].pose.t[k], 1e-8);
  }
  seq::SequenceEvents ev;
  ASSERT_TRUE(seq::read_events(tmp.path.string(), ev, err)) << err;
  EXPECT_EQ(ev.drops, o.drop);
  EXPECT_EQ(ev.frames, 16);
}

TEST(RealCorpus, OccluderHidesObjectPixelsAtItsMiddleFrame) {
  REQUIRE_SCENE("test0");
  realdata::TempDir plain("corpus_plain"), occl("corpus_occluded");
  seq::BuildOptions o = path_options("test0", 20, 11, 10.0, 2.0);
  o.out_dir = plain.path.string();
  seq::BuildResult rp, ro;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, rp, err)) << err;
  o.out_dir = occl.path.string();
  o.occluder_first = 2;
  o.occluder_last = 8;
  ASSERT_TRUE(seq::build_sequence(o, ro, err)) << err;
  ASSERT_EQ(ro.object_pixels.size(), 11u);
  EXPECT_GT(rp.object_pixels[5], 3000);
  EXPECT_LT(ro.object_pixels[5], 0.4 * rp.object_pixels[5]) << "most of the object is hidden";
  EXPECT_EQ(ro.object_pixels[0], rp.object_pixels[0]);
  EXPECT_EQ(ro.object_pixels[10], rp.object_pixels[10]);
  // Outside the occlusion the frames are the same; inside, the board lies 15-25 cm in front of
  // the object, with depth noise within 1 mm of a plane.
  seq::LoadedCloud a, b;
  ASSERT_TRUE(seq::load_cloud(rp.frames[5], a, err)) << err;
  ASSERT_TRUE(seq::load_cloud(ro.frames[5], b, err)) << err;
  const Eigen::Isometry3d cam_from_obj =
      iso(ro.world_from_camera).inverse() * iso(ro.groundtruth[5].pose);
  const double obj_range = cam_from_obj.translation().norm();
  std::size_t board = 0;
  for (std::size_t i = 0; i < b.cloud.size(); ++i) {
    const Eigen::Vector3d p(b.cloud.xyz[3 * i], b.cloud.xyz[3 * i + 1], b.cloud.xyz[3 * i + 2]);
    if (b.cloud.rgb[3 * i] == 70 && b.cloud.rgb[3 * i + 1] == 110 &&
        b.cloud.rgb[3 * i + 2] == 160) {
      ++board;
      const double in_front = obj_range - p.dot(cam_from_obj.translation().normalized());
      EXPECT_GT(in_front, 0.15 - 0.002);
      EXPECT_LT(in_front, 0.25 + 0.002);
    }
  }
  EXPECT_GT(board, 5000u);
  seq::LoadedCloud a0, b0;
  ASSERT_TRUE(seq::load_cloud(rp.frames[0], a0, err)) << err;
  ASSERT_TRUE(seq::load_cloud(ro.frames[0], b0, err)) << err;
  EXPECT_EQ(a0.cloud.xyz, b0.cloud.xyz);
}

TEST(RealCorpus, UnorganizedSceneRendersWithDefaultKinectIntrinsics) {
  REQUIRE_SCENE("test43");
  realdata::TempDir tmp("corpus_unorganized");
  seq::BuildOptions o = path_options("test43", 50, 3, 10.0, 2.0);
  o.out_dir = tmp.path.string();
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  EXPECT_NE(r.note.find("default Kinect intrinsics"), std::string::npos) << r.note;
  EXPECT_LT(r.table_rms, 0.005);
  seq::LoadedCloud c;
  ASSERT_TRUE(seq::load_cloud(r.frames[0], c, err)) << err;
  ASSERT_TRUE(c.organized());
  EXPECT_EQ(c.width, 640u);
  ASSERT_TRUE(c.intrinsics.has_value());
  EXPECT_NEAR(c.intrinsics->fx, 525.0, 1.0);
  EXPECT_NEAR(c.intrinsics->cx, 319.5, 1.0);
  EXPECT_GT(c.cloud.size(), 150000u);  // most of the 170986 scene points have a pixel
}

TEST(RealCorpus, SpecLoadsAndExpandsToEntries) {
  REQUIRE_SCENE("test43");
  seq::CorpusSpec spec;
  std::string err;
  const std::string path = std::string(TPSC_SOURCE_DIR) + "/tests/corpus/robustness.yaml";
  ASSERT_TRUE(seq::load_corpus_spec(path, realdata::dir(), spec, err)) << err;
  EXPECT_EQ(spec.name, "robustness");
  // 11 objects x 3 speeds x 4 variants, 2 drop entries, 5 kidnap and 5 gap entries, 4 synthetic
  // objects x 3 speeds.
  ASSERT_EQ(spec.entries.size(), 11u * 12u + 2u + 10u + 12u);
  std::set<std::string> names;
  int real = 0, holdout = 0;
  for (const auto& e : spec.entries) {
    EXPECT_TRUE(names.insert(e.name).second) << e.name;
    if (e.kind == "real") {
      ++real;
      EXPECT_TRUE(fs::exists(e.build.scene)) << e.build.scene;
      EXPECT_EQ(e.build.label, e.label);
      const bool h = e.scene == "test16" || e.scene == "test43";
      EXPECT_EQ(e.split, h ? "holdout" : "tune") << e.name;
      holdout += h;
    } else {
      EXPECT_EQ(e.kind, "synthetic");
      EXPECT_TRUE(e.object == "box" || e.object == "juice" || e.object == "milk" ||
                  e.object == "kinectbox");
    }
  }
  EXPECT_EQ(real, 144);
  EXPECT_EQ(holdout, 5 * 12 + 1 + 4);
  auto find = [&](const std::string& n) {
    auto it = std::find_if(spec.entries.begin(), spec.entries.end(),
                           [&](const seq::CorpusEntry& e) { return e.name == n; });
    return it == spec.entries.end() ? nullptr : &*it;
  };
  const auto* gap = find("test16_l20_hand_gap");
  ASSERT_NE(gap, nullptr);
  EXPECT_EQ(gap->build.drop.size(), 30u);
  ASSERT_EQ(gap->build.jumps.size(), 1u);
  EXPECT_EQ(gap->build.jumps[0].frame, 50);
  EXPECT_DOUBLE_EQ(gap->build.jumps[0].cm, 12.0);
  const auto* j = find("test0_l20_fast_jump");
  ASSERT_NE(j, nullptr);
  EXPECT_EQ(j->speed, "fast");
  EXPECT_EQ(j->variant, "jump");
  EXPECT_EQ(j->build.frames, 60);
  EXPECT_DOUBLE_EQ(j->build.speed_mm, 20.0);
  EXPECT_DOUBLE_EQ(j->build.rate_hz, 20.0);
  EXPECT_EQ(j->build.format, "binary");
  ASSERT_EQ(j->build.jumps.size(), 1u);
  EXPECT_EQ(j->build.jumps[0].frame, 30);
  EXPECT_DOUBLE_EQ(j->build.jumps[0].cm, 5.0);
  EXPECT_TRUE(j->build.drop.empty());
  EXPECT_EQ(find("test16_l40_hand_plain"), nullptr) << "skipped label";
  const auto* s = find("synthetic_milk_s3.5");
  ASSERT_NE(s, nullptr);
  EXPECT_DOUBLE_EQ(s->synthetic_speed, 3.5);
  EXPECT_EQ(s->speed, "fast") << "3.5 x 5.7 mm a frame";
  const auto* d = find("test16_l20_hand_drops");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->build.drop, (std::vector<int>{12, 13, 14, 33, 47}));

  seq::CorpusSpec ci;
  ASSERT_TRUE(seq::load_corpus_spec(std::string(TPSC_SOURCE_DIR) + "/tests/corpus/ci.yaml",
                                    realdata::dir(), ci, err))
      << err;
  EXPECT_EQ(ci.entries.size(), 5u);
}

TEST(RealCorpus, BadSpecKeyGivesOneLineErrorWithFileAndLine) {
  REQUIRE_SCENE("test0");
  realdata::TempDir tmp("corpus_bad");
  auto load = [&](const std::string& text) {
    const std::string p = (tmp.path / "spec.yaml").string();
    std::ofstream(p) << text;
    seq::CorpusSpec spec;
    std::string err;
    EXPECT_FALSE(seq::load_corpus_spec(p, realdata::dir(), spec, err));
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
    EXPECT_EQ(err.rfind(p, 0), 0u) << err;
    return err;
  };
  const std::string head =
      "name: bad\nscenes:\n  - {scene: test0, split: tune, labels: [20]}\n"
      "speeds:\n  hand: {mm: 10, deg: 2, rate: 30}\n";
  std::string e = load(head + "variants:\n  plain: {}\n  jump: {jumps: [\"30:5:15\"], lift: 1}\n");
  EXPECT_NE(e.find("spec.yaml:8:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'lift'"), std::string::npos) << e;
  e = load(head + "variantz:\n  plain: {}\n");
  EXPECT_NE(e.find("spec.yaml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("'variantz'"), std::string::npos) << e;
  e = load(head + "variants:\n  plain: {mm: fast}\n");
  EXPECT_NE(e.find("spec.yaml:7:"), std::string::npos) << e;
  EXPECT_NE(e.find("mm"), std::string::npos) << e;
  e = load(head + "variants:\n  jump: {jumps: [\"30:5\"]}\n");
  EXPECT_NE(e.find("FRAME:CM:DEG"), std::string::npos) << e;
  e = load(
      "scenes:\n  - {scene: test99, split: tune, labels: [20]}\n"
      "speeds: {hand: {mm: 10}}\nvariants: {plain: {}}\n");
  EXPECT_NE(e.find("spec.yaml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("test99"), std::string::npos) << e;
  e = load("entries:\n  - {name: a, scene: test0, label: 20, split: train}\n");
  EXPECT_NE(e.find("expected tune or holdout"), std::string::npos) << e;
}

TEST(RealCorpus, BuiltEntryRoundTripsThroughReadEvents) {
  REQUIRE_SCENE("test0");
  seq::CorpusSpec ci;
  std::string err;
  ASSERT_TRUE(seq::load_corpus_spec(std::string(TPSC_SOURCE_DIR) + "/tests/corpus/ci.yaml",
                                    realdata::dir(), ci, err))
      << err;
  seq::CorpusEntry e = ci.entries[0];
  ASSERT_EQ(e.kind, "real");
  e.build.frames = 24;
  e.build.jumps = {{14, 5.0, 15.0}};
  e.build.drop = {3, 20};
  e.build.occluder_first = 6;
  e.build.occluder_last = 9;
  e.build.lift_off = 0.06;
  e.build.hold = 3;
  realdata::TempDir tmp("corpus_entry");
  ASSERT_TRUE(seq::build_corpus_entry(e, tmp.path.string(), err)) << err;
  for (const char* f : {"frames.txt", "groundtruth.txt", "cameras.yaml", "model.yaml",
                        "events.yaml", "frames/cloud0000.pcd"})
    EXPECT_TRUE(fs::exists(tmp.path / f)) << f;
  // entry.txt tells a complete build of exactly these options.
  EXPECT_TRUE(seq::corpus_entry_built(e, tmp.path.string()));
  seq::CorpusEntry changed = e;
  changed.build.speed_mm = 11.0;
  EXPECT_FALSE(seq::corpus_entry_built(changed, tmp.path.string()));
  EXPECT_FALSE(seq::corpus_entry_built(e, (tmp.path / "frames").string()));
  seq::SequenceEvents ev;
  ASSERT_TRUE(seq::read_events(tmp.path.string(), ev, err)) << err;
  EXPECT_DOUBLE_EQ(ev.rate_hz, 30.0);
  EXPECT_EQ(ev.frames, 24);
  ASSERT_EQ(ev.jumps.size(), 1u);
  EXPECT_EQ(ev.jumps[0].frame, 14);
  EXPECT_DOUBLE_EQ(ev.jumps[0].cm, 5.0);
  EXPECT_DOUBLE_EQ(ev.jumps[0].deg, 15.0);
  EXPECT_EQ(ev.drops, (std::vector<int>{3, 20}));
  EXPECT_EQ(ev.occlusion_first, 6);
  EXPECT_EQ(ev.occlusion_last, 9);
  EXPECT_GE(ev.lift_first, 1);
  EXPECT_GT(ev.lift_last, ev.lift_first);
  EXPECT_DOUBLE_EQ(ev.lift_height, 0.06);
  EXPECT_FALSE(ev.holds.empty());
  EXPECT_GT(ev.mean_mm, 8.0);
  EXPECT_GE(ev.max_mm, ev.mean_mm);
  EXPECT_GT(ev.mean_deg, 1.5);
  EXPECT_GE(ev.max_deg, ev.mean_deg);
  // The same numbers as the builder's, and a clear error where there is none.
  seq::BuildOptions o = e.build;
  seq::BuildResult r;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  EXPECT_NEAR(ev.mean_mm, r.events.mean_mm, 1e-3);
  EXPECT_NEAR(ev.max_deg, r.events.max_deg, 1e-3);
  EXPECT_EQ(ev.lift_first, r.events.lift_first);
  EXPECT_FALSE(seq::read_events((tmp.path / "none").string(), ev, err));
  EXPECT_NE(err.find("events.yaml: cannot read"), std::string::npos) << err;
  seq::CorpusEntry syn = ci.entries.back();
  EXPECT_EQ(syn.kind, "synthetic");
  EXPECT_FALSE(seq::build_corpus_entry(syn, tmp.path.string(), err));
}

TEST(RealCorpus, CiSliceBuildsEveryRealEntry) {
  REQUIRE_SCENE("test43");
  seq::CorpusSpec ci;
  std::string err;
  ASSERT_TRUE(seq::load_corpus_spec(std::string(TPSC_SOURCE_DIR) + "/tests/corpus/ci.yaml",
                                    realdata::dir(), ci, err))
      << err;
  realdata::TempDir tmp("corpus_ci");
  int real = 0;
  for (const auto& e : ci.entries) {
    if (e.kind != "real") continue;
    ++real;
    const fs::path dir = tmp.path / e.name;
    ASSERT_TRUE(seq::build_corpus_entry(e, dir.string(), err)) << err;
    seq::SequenceEvents ev;
    ASSERT_TRUE(seq::read_events(dir.string(), ev, err)) << err;
    EXPECT_EQ(ev.frames, 40) << e.name;
    EXPECT_NEAR(ev.mean_mm, e.build.speed_mm,
                0.15 * e.build.speed_mm + (ev.lift_first >= 0 ? 2 : 0))
        << e.name;
    fs::remove_all(dir / "frames");  // 40 binary frames are 200 MB
  }
  EXPECT_EQ(real, 4);
}
