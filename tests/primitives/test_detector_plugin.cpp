// tpsc.primitive_detector.ransac through the real plugin .so: with `model` connected its region is
// the model's bounding sphere placed by the previous estimate, moved on by the estimate's motion to
// this frame's stamp, radius bounding radius + margin + search radius; an explicit `radius`
// is the old absolute sphere around the estimate's origin.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

using tpsc::test_plugins::registry;

// A 0.06 x 0.10 x 0.20 m carton, object origin at the centre of its bottom face: its four side
// faces' points every 5 mm.
std::shared_ptr<const sdk::ObjectModel> carton() {
  auto m = std::make_shared<sdk::ObjectModel>();
  auto add = [&](double x, double y, double z) {
    for (double v : {x, y, z}) m->surface.xyz.push_back(static_cast<float>(v));
  };
  for (double z = 0; z <= 0.2 + 1e-9; z += 0.005) {
    for (double a = -0.03; a <= 0.03 + 1e-9; a += 0.005) add(a, -0.05, z), add(a, 0.05, z);
    for (double b = -0.045; b <= 0.045 + 1e-9; b += 0.005) add(-0.03, b, z), add(0.03, b, z);
  }
  return m;
}

// The carton's points at `t`, and a ring of 300 points 0.5 m around it.
std::shared_ptr<const sdk::PointCloud> scene(const sdk::ObjectModel& m, const sdk::Vec3& t) {
  auto c = std::make_shared<sdk::PointCloud>();
  for (std::size_t i = 0; i < m.surface.size(); ++i)
    for (int k = 0; k < 3; ++k)
      c->xyz.push_back(static_cast<float>(m.surface.xyz[3 * i + k] + t[k]));
  for (int i = 0; i < 300; ++i) {
    const double a = 0.021 * i;
    for (double v : {t[0] + 0.5 * std::cos(a), t[1] + 0.5 * std::sin(a), t[2] + 0.1})
      c->xyz.push_back(static_cast<float>(v));
  }
  return c;
}

// The detector's region size on one frame at `stamp`, from the previous frame's estimate.
double region_points(const std::string& params, std::shared_ptr<const sdk::ObjectModel> model,
                     std::shared_ptr<const sdk::PointCloud> cloud,
                     std::shared_ptr<const sdk::Estimate> est, double stamp) {
  auto node = std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.primitive_detector.ransac", params));
  sdk::FrameIO io;
  io.stamp = stamp;
  io.inputs()["cloud"] = {"PointCloud", cloud};
  io.inputs()["estimate"] = {"Estimate", est};
  if (model) io.inputs()["model"] = {"ObjectModel", model};
  node->process(io);
  sdk::Report r;
  node->finish(r);
  for (const auto& [k, v] : r.entries())
    if (k == "region_points_mean") return std::stod(v);
  return -1;
}

}  // namespace

TEST(DetectorPlugin, RegionFollowsTheModelSphereAndTheEstimatesMotion) {
  if (!registry().find("tpsc.primitive_detector.ransac"))
    GTEST_SKIP() << "tpsc_primitives not built";
  const auto m = carton();
  const sdk::Vec3 at{0.3, -0.2, 0.8};
  const auto cloud = scene(*m, at);
  const double object = static_cast<double>(m->surface.size());
  // use_model off: the carton has no primitives to limit the search by (the region still
  // comes from its sphere).
  const std::string base =
      "{support: false, use_model: false, max_primitives: 1, min_inliers: 100000, ";
  auto est = std::make_shared<sdk::Estimate>();
  est->world_from_object.t = at;
  est->stamp = 2.0;
  // The model's sphere + 1 cm: the whole carton, not the ring.
  EXPECT_EQ(region_points(base + "margin: 0.01}", m, cloud, est, 2.1), object);
  // The old sphere around the origin at the carton's bottom (explicit radius) cuts its top off.
  EXPECT_LT(region_points(base + "radius: 0.15}", m, cloud, est, 2.1), 0.9 * object);
  // Without a model: the default 0.2 m around the origin, as before.
  EXPECT_LT(region_points(base + "margin: 0.01}", nullptr, cloud, est, 2.1), object);
  // An estimate 8 cm behind, moving at 0.8 m/s towards the carton: 0.1 s later it is there.
  auto behind = std::make_shared<sdk::Estimate>(*est);
  behind->world_from_object.t[0] -= 0.08;
  EXPECT_LT(region_points(base + "margin: 0.01}", m, cloud, behind, 2.1), object);
  behind->velocity = {0.8, 0.0, 0.0};
  EXPECT_EQ(region_points(base + "margin: 0.01}", m, cloud, behind, 2.1), object);
  // Standing still 8 cm behind, but searching 9 cm around: the region covers it too.
  auto searching = std::make_shared<sdk::Estimate>(*est);
  searching->world_from_object.t[0] -= 0.08;
  searching->search_radius = 0.09;
  EXPECT_EQ(region_points(base + "margin: 0.01}", m, cloud, searching, 2.1), object);
}
