// Identity of the `field` structure with its documented definition (docs/likelihood.md,
// "field"): the CUDA implementation mirrors the CPU field's lattice, cell candidates and float
// expressions exactly, so any faster CPU build or evaluation must reproduce them bit for bit.
// Both tests compare against straightforward brute-force references written from the docs.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "tpsc/likelihood/likelihood.h"
#include "tpsc/likelihood/neighbours.h"
#include "tpsc/sdk/color.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/testing/box_scene.h"

namespace {

using tpsc::lik::FieldGrid;
namespace sdk = tpsc::sdk;

// The cell rule by brute force over every (cell, point) pair, with the build's float
// expressions: centre offsets dz = oz + (iz + 0.5) h - pz, dy likewise, dx = (ox + 0.5 h - px) +
// ix h, d2 = (dz dz + dy dy) + dx dx; a point is a candidate iff d2 <= R^2, R = r + h 0.8660254;
// the winner has the smallest d2, ties to the smaller slot.
std::vector<std::uint32_t> brute_force_cells(const std::vector<float>& sxyz, const FieldGrid& f,
                                             float r) {
  const float h = f.cell_size();
  const float R = r + h * 0.8660254f, R2 = R * R;
  const std::size_t m = sxyz.size() / 3;
  std::vector<std::uint32_t> out(static_cast<std::size_t>(f.nx()) * f.ny() * f.nz(),
                                 FieldGrid::kNone);
  std::size_t c = 0;
  for (int iz = 0; iz < f.nz(); ++iz)
    for (int iy = 0; iy < f.ny(); ++iy)
      for (int ix = 0; ix < f.nx(); ++ix, ++c) {
        float best = std::numeric_limits<float>::infinity();
        for (std::size_t k = 0; k < m; ++k) {
          const float px = sxyz[3 * k], py = sxyz[3 * k + 1], pz = sxyz[3 * k + 2];
          const float dz = f.oz() + (static_cast<float>(iz) + 0.5f) * h - pz;
          const float dy = f.oy() + (static_cast<float>(iy) + 0.5f) * h - py;
          const float dx = (f.ox() + 0.5f * h - px) + static_cast<float>(ix) * h;
          const float d2 = (dz * dz + dy * dy) + dx * dx;
          if (d2 <= R2 && d2 < best) {
            best = d2;
            out[c] = static_cast<std::uint32_t>(k);
          }
        }
      }
  return out;
}

std::vector<float> cloud(std::mt19937& rng, int n, bool lattice) {
  std::uniform_real_distribution<float> u(-0.04f, 0.05f);
  std::vector<float> xyz;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xyz.push_back(lattice ? std::round(u(rng) * 200) / 200 : u(rng));
  xyz[3 * 7 + 1] = std::numeric_limits<float>::quiet_NaN();       // ignored, no slot
  for (int k = 0; k < 3; ++k) xyz[3 * 12 + k] = xyz[3 * 11 + k];  // duplicate: exact tie
  return xyz;
}

TEST(FieldIdentity, CellsAndLatticeMatchTheDocumentedRuleByBruteForce) {
  std::mt19937 rng(2024);
  struct Case {
    bool lattice;
    float hr;      // h / r
    float offset;  // added to every coordinate [m] (real scenes sit metres from the origin)
  };
  const Case cases[] = {{false, 0.25f, 0.f}, {false, 0.5f, 0.f},   {false, 1.0f, 0.f},
                        {true, 0.25f, 0.f},  {true, 0.5f, 0.f},    {true, 1.0f, 0.f},
                        {false, 0.5f, 2.7f}, {true, 0.5f, -31.3f}, {false, 0.125f, 1.1f},
                        {true, 0.7f, 0.9f},  {false, 0.5f, 400.0f}};  // 400 m: exact per-row path
  int trial = 0;
  for (const Case& cs : cases) {
    const bool lattice = cs.lattice;
    const float hr = cs.hr;
    const float r = 0.01f, h = r * hr;
    const int n = hr < 0.2f ? 150 : (hr < 0.3f ? 300 : 900);
    std::vector<float> xyz = cloud(rng, n, lattice);
    for (float& x : xyz) x += cs.offset;
    for (const int threads : {1, 2, 3, 4}) {
      const bool avx2 = threads % 2 == 0;  // 2 and 4 threads splat 8 cells at a time (if AVX2)
      FieldGrid f;
      ASSERT_TRUE(
          f.build(xyz.data(), xyz.size() / 3, r, h, std::size_t{64} << 20, threads, false, avx2));
      // Slots: finite points in input order.
      std::vector<float> sxyz;
      float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
      std::uint32_t slot = 0;
      for (int i = 0; i < n; ++i) {
        const float* p = &xyz[3 * i];
        const bool fin = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
        ASSERT_EQ(f.slot_of_point()[i], fin ? slot : FieldGrid::kNone) << i;
        if (!fin) continue;
        ++slot;
        for (int k = 0; k < 3; ++k) {
          sxyz.push_back(p[k]);
          lo[k] = std::min(lo[k], p[k]);
          hi[k] = std::max(hi[k], p[k]);
        }
      }
      ASSERT_EQ(f.slots(), slot);
      // Lattice: box padded by r + h, n = int(extent / h) + 1 per axis.
      const float pad = r + h, ih = 1.0f / h;
      EXPECT_EQ(f.cell_size(), h);
      EXPECT_EQ(f.inv_h(), ih);
      EXPECT_EQ(f.ox(), lo[0] - pad);
      EXPECT_EQ(f.oy(), lo[1] - pad);
      EXPECT_EQ(f.oz(), lo[2] - pad);
      EXPECT_EQ(f.nx(), static_cast<int>((hi[0] - lo[0] + 2 * pad) * ih) + 1);
      EXPECT_EQ(f.ny(), static_cast<int>((hi[1] - lo[1] + 2 * pad) * ih) + 1);
      EXPECT_EQ(f.nz(), static_cast<int>((hi[2] - lo[2] + 2 * pad) * ih) + 1);
      const std::vector<std::uint32_t> ref = brute_force_cells(sxyz, f, r);
      std::size_t diff = 0, some = 0;
      for (std::size_t c = 0; c < ref.size(); ++c) {
        diff += f.cells()[c] != ref[c];
        some += ref[c] != FieldGrid::kNone;
      }
      EXPECT_EQ(diff, 0u) << "trial " << trial << " threads " << threads << " of " << ref.size()
                          << " cells";
      EXPECT_GT(some, ref.size() / 10);
    }
    ++trial;
  }
}

TEST(FieldIdentity, ReusedFieldIsRebuiltExactlyFrameAfterFrame) {
  // One FieldGrid across frames of different sizes (buffer reuse must not leak old cells).
  std::mt19937 rng(99);
  FieldGrid f;
  for (int frame = 0; frame < 4; ++frame) {
    const std::vector<float> xyz = cloud(rng, frame % 2 ? 200 : 700, frame >= 2);
    ASSERT_TRUE(
        f.build(xyz.data(), xyz.size() / 3, 0.01f, 0.005f, std::size_t{64} << 20, 2, false));
    FieldGrid fresh;
    fresh.build(xyz.data(), xyz.size() / 3, 0.01f, 0.005f, std::size_t{64} << 20, 1, false);
    const std::size_t cells = static_cast<std::size_t>(f.nx()) * f.ny() * f.nz();
    ASSERT_EQ(fresh.nx(), f.nx());
    ASSERT_EQ(fresh.ny(), f.ny());
    ASSERT_EQ(fresh.nz(), f.nz());
    EXPECT_TRUE(std::equal(f.cells(), f.cells() + cells, fresh.cells())) << "frame " << frame;
  }
}

// One-pass reference of the field evaluation (docs/likelihood.md steps 1-7 with the field's
// candidate), written independently of Likelihood::particle_field.
tpsc::lik::ParticleDetail reference(const sdk::ObjectModel& model, const sdk::PointCloud& scene,
                                    const FieldGrid& f, const tpsc::lik::Settings& s,
                                    const float t[3], const float q_in[4]) {
  float q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  sdk::geom::quat_normalize(q);
  float R[9];
  sdk::geom::quat_to_matrix(q, R);
  std::vector<std::uint32_t> point_of_slot(f.slots());
  for (std::size_t i = 0; i < scene.size(); ++i)
    if (f.slot_of_point()[i] != FieldGrid::kNone) point_of_slot[f.slot_of_point()[i]] = i;
  const int nb = s.hue_bins * s.sat_bins;
  std::vector<std::uint32_t> hm(nb, 0), hs(nb, 0);
  const float inv_r = 1.0f / s.radius, r2 = s.radius * s.radius, half_beta = 0.5f * s.beta;
  double sum = 0;
  int visible = 0, matched = 0;
  const auto& c = model.surface;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const float* p = &c.xyz[3 * i];
    const float* n = &c.normal[3 * i];
    const float nx = R[0] * n[0] + R[1] * n[1] + R[2] * n[2];
    const float ny = R[3] * n[0] + R[4] * n[1] + R[5] * n[2];
    const float nz = R[6] * n[0] + R[7] * n[1] + R[8] * n[2];
    const float px = R[0] * p[0] + R[1] * p[1] + R[2] * p[2] + t[0];
    const float py = R[3] * p[0] + R[4] * p[1] + R[5] * p[2] + t[1];
    const float pz = R[6] * p[0] + R[7] * p[1] + R[8] * p[2] + t[2];
    bool vis = false;
    for (const auto& v : scene.viewpoints)
      vis |= nx * (v[0] - px) + ny * (v[1] - py) + nz * (v[2] - pz) > 0.0f;
    if (!vis) continue;
    ++visible;
    const std::uint32_t k = f.candidate(px, py, pz);
    if (k == FieldGrid::kNone) {
      sum += 1.0;
      continue;
    }
    const std::size_t j = point_of_slot[k];
    const float dx = scene.xyz[3 * j] - px, dy = scene.xyz[3 * j + 1] - py,
                dz = scene.xyz[3 * j + 2] - pz;
    const float d2 = dx * dx + dy * dy + dz * dz;
    const float dot =
        nx * scene.normal[3 * j] + ny * scene.normal[3 * j + 1] + nz * scene.normal[3 * j + 2];
    const float e = std::sqrt(d2) * inv_r + half_beta * (1.0f - dot);
    if (!(d2 <= r2)) {
      sum += 1.0;
      continue;
    }
    sum += e < 1.0f ? e : 1.0f;
    ++matched;
    ++hm[tpsc::sdk::color::hs_bin(c.rgb[3 * i], c.rgb[3 * i + 1], c.rgb[3 * i + 2], s.hue_bins,
                                  s.sat_bins)];
    ++hs[tpsc::sdk::color::hs_bin(scene.rgb[3 * j], scene.rgb[3 * j + 1], scene.rgb[3 * j + 2],
                                  s.hue_bins, s.sat_bins)];
  }
  tpsc::lik::ParticleDetail d;
  d.visible = visible;
  d.matched = matched;
  d.dp = visible > 0 ? sum / visible : 1.0;
  if (matched > 0) {
    double bc = 0;
    for (int b = 0; b < nb; ++b)
      if (hm[b] && hs[b]) bc += std::sqrt(static_cast<double>(hm[b]) * hs[b]);
    bc /= matched;
    d.dc = std::sqrt(std::max(0.0, 1.0 - bc));
  }
  d.df = (1.0 - s.alpha_c) * d.dp + s.alpha_c * d.dc;
  return d;
}

// Both kernels: 4 lanes (SSE2) and, where the CPU has AVX2, 8 lanes.
TEST(FieldIdentity, EvaluationMatchesAOnePassReferenceBitForBit) {
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.005);
  // Scene: the model moved, with noise, a few recoloured points, two cameras (back faces
  // invisible for some particles).
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0.0f, 0.002f);
  const Eigen::Quaterniond qs(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.1, 0.4, 1).normalized()));
  const Eigen::Vector3d ts(0.05, -0.02, 0.6);
  const Eigen::Matrix3d Rs = qs.toRotationMatrix();
  sdk::PointCloud scene;
  const auto& mc = model.surface;
  for (std::size_t i = 0; i < mc.size(); ++i) {
    const Eigen::Vector3d p =
        Rs * Eigen::Vector3d(mc.xyz[3 * i], mc.xyz[3 * i + 1], mc.xyz[3 * i + 2]) + ts;
    const Eigen::Vector3d n =
        Rs * Eigen::Vector3d(mc.normal[3 * i], mc.normal[3 * i + 1], mc.normal[3 * i + 2]);
    for (int k = 0; k < 3; ++k) {
      scene.xyz.push_back(static_cast<float>(p[k]) + g(rng));
      scene.normal.push_back(static_cast<float>(n[k]));
      scene.rgb.push_back(static_cast<std::uint8_t>(i % 5 == 0 ? 40 * k : mc.rgb[3 * i + k]));
    }
  }
  scene.viewpoints = {{1.0f, 0.2f, 0.0f}, {-0.5f, -1.0f, 0.2f}};
  for (const auto variant :
       {tpsc::lik::Variant::Point, tpsc::lik::Variant::Color, tpsc::lik::Variant::Fused})
    for (const bool avx2 : {false, true}) {
      SCOPED_TRACE(avx2 ? "avx2" : "sse2");
      tpsc::lik::Settings s;
      s.structure = tpsc::lik::Structure::Field;
      s.avx2 = avx2;
      tpsc::lik::Likelihood L(variant, s);
      L.set_model(model);
      L.prepare(scene);
      ASSERT_EQ(L.active_structure(), tpsc::lik::Structure::Field);
      std::normal_distribution<double> u(0.0, 1.0);
      int checked = 0;
      for (int i = 0; i < 200; ++i) {
        const double spread = i < 150 ? 0.01 : 0.2;  // some far off, partly outside the field
        const Eigen::Vector3d t = ts + spread * Eigen::Vector3d(u(rng), u(rng), u(rng));
        const Eigen::Vector3d ax(u(rng), u(rng), u(rng));
        const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(
                                         i % 3 == 2 ? 3.0 : 0.1 * u(rng), ax.normalized())) *
                                     qs;
        const float tf[3] = {static_cast<float>(t[0]), static_cast<float>(t[1]),
                             static_cast<float>(t[2])};
        // Unnormalised on purpose (the likelihood normalises).
        const float qf[4] = {static_cast<float>(1.3 * q.x()), static_cast<float>(1.3 * q.y()),
                             static_cast<float>(1.3 * q.z()), static_cast<float>(1.3 * q.w())};
        const auto got = L.evaluate_one(tf, qf);
        const auto ref = reference(model, scene, L.field(), s, tf, qf);
        ASSERT_EQ(got.visible, ref.visible) << i;
        ASSERT_EQ(got.dp, ref.dp) << i;
        if (variant != tpsc::lik::Variant::Point) {
          ASSERT_EQ(got.matched, ref.matched) << i;
          ASSERT_EQ(got.dc, ref.dc) << i;
          if (variant == tpsc::lik::Variant::Fused) {
            ASSERT_EQ(got.df, ref.df) << i;
          }
        }
        checked += ref.matched > 0 && ref.visible > ref.matched;
      }
      EXPECT_GT(checked, 50);  // partial matches occur, not only all-or-nothing
    }
}

}  // namespace
