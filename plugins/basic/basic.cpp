#include "basic.h"

#include <pcl/io/pcd_io.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "tpsc/sdk/pcl_interop.h"
#include "tpsc/sdk/plugin.h"
#include "tpsc/sdk/random.h"

namespace tpsc::basic {

using sdk::ParamSpec;

sdk::PointCloud make_test_cloud(std::uint64_t seed, int frame, int points, double radius,
                                double clutter) {
  sdk::PointCloud c;
  c.frame_id = "world";
  c.stamp = frame / 30.0;
  c.viewpoints.push_back({0.0f, 0.0f, 0.0f});
  const int n_clutter = static_cast<int>(std::lround(points * clutter));
  const int n_sphere = points - n_clutter;
  c.reserve(static_cast<std::size_t>(points), true, true);
  c.sensor.reserve(static_cast<std::size_t>(points));
  const double a = 0.1 * frame;
  const double cx = 0.3 * std::cos(a), cy = 0.3 * std::sin(a), cz = 1.0;
  const auto stream = static_cast<std::uint32_t>(frame);
  for (int i = 0; i < points; ++i) {
    const auto idx = static_cast<std::uint32_t>(i);
    float g[4];
    sdk::rng::normal4(seed, stream, idx, 0, g);
    double x, y, z, nx, ny, nz;
    std::uint8_t r, gr, b;
    if (i < n_sphere) {
      const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]) + 1e-12;
      nx = g[0] / len;
      ny = g[1] / len;
      nz = g[2] / len;
      x = cx + radius * nx;
      y = cy + radius * ny;
      z = cz + radius * nz;
      r = 220;
      gr = static_cast<std::uint8_t>(80 + 100 * (nz * 0.5 + 0.5));
      b = 40;
    } else {
      x = 2.0 * sdk::rng::uniform(seed, stream, idx) - 1.0;
      y = 2.0 * sdk::rng::uniform(seed, stream + 0x10000u, idx) - 1.0;
      z = 2.0 * sdk::rng::uniform(seed, stream + 0x20000u, idx);
      nx = 0;
      ny = 0;
      nz = 1;
      r = gr = b = 128;
    }
    c.xyz.insert(c.xyz.end(),
                 {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
    c.normal.insert(c.normal.end(),
                    {static_cast<float>(nx), static_cast<float>(ny), static_cast<float>(nz)});
    c.rgb.insert(c.rgb.end(), {r, gr, b});
    c.sensor.push_back(0);
  }
  return c;
}

sdk::ComponentInfo TestCloud::info() {
  sdk::ComponentInfo i;
  i.type = "tpsc.source.test_cloud";
  i.kind = sdk::ComponentKind::Source;
  i.description =
      "Deterministic synthetic cloud (seeded): a sphere moving on a circle plus uniform clutter";
  i.params = {
      ParamSpec::integer("frames", 10, "number of frames before the source ends").at_least(1),
      ParamSpec::integer("points", 1000, "points per frame").range(1, 10000000),
      ParamSpec::real("radius", 0.2, "sphere radius [m]").range(0.001, 10),
      ParamSpec::real("clutter", 0.2, "fraction of uniform clutter points").range(0, 1)};
  i.outputs = {sdk::port<sdk::PointCloud>("cloud", "world cloud with normals, colours, sensor 0")};
  i.factory = sdk::make_component<TestCloud>;
  return i;
}

void TestCloud::configure(const sdk::Config& config) {
  seed_ = config.seed;
  frames_ = static_cast<int>(config.params.get_int("frames"));
  points_ = static_cast<int>(config.params.get_int("points"));
  radius_ = config.params.get_double("radius");
  clutter_ = config.params.get_double("clutter");
}

bool TestCloud::process(sdk::FrameIO& io) {
  if (io.index >= frames_) return false;
  io.output("cloud", make_test_cloud(seed_, io.index, points_, radius_, clutter_));
  return true;
}

sdk::PointCloud passthrough(const sdk::PointCloud& in, const std::vector<double>& lo,
                            const std::vector<double>& hi) {
  sdk::PointCloud out;
  out.frame_id = in.frame_id;
  out.stamp = in.stamp;
  out.viewpoints = in.viewpoints;
  const std::size_t n = in.size();
  const bool normals = in.has_normals(), colors = in.has_colors(), sensors = in.sensor.size() == n;
  out.reserve(n, normals, colors);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &in.xyz[3 * i];
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && p[k] >= lo[k] && p[k] <= hi[k];
    if (!inside) continue;
    out.xyz.insert(out.xyz.end(), p, p + 3);
    if (normals) out.normal.insert(out.normal.end(), &in.normal[3 * i], &in.normal[3 * i] + 3);
    if (colors) out.rgb.insert(out.rgb.end(), &in.rgb[3 * i], &in.rgb[3 * i] + 3);
    if (sensors) out.sensor.push_back(in.sensor[i]);
  }
  return out;
}

sdk::ComponentInfo PassThrough::info() {
  sdk::ComponentInfo i;
  i.type = "tpsc.preprocessor.passthrough";
  i.kind = sdk::ComponentKind::Preprocessor;
  i.description = "Keeps the points inside an axis-aligned box [min, max]";
  i.params = {ParamSpec::list("min", {-1.0, -1.0, -1.0}, "box minimum corner x y z [m]").size(3),
              ParamSpec::list("max", {1.0, 1.0, 1.0}, "box maximum corner x y z [m]").size(3)};
  i.inputs = {sdk::port<sdk::PointCloud>("cloud", "input cloud")};
  i.outputs = {sdk::port<sdk::PointCloud>("cloud", "the points inside the box")};
  i.factory = sdk::make_component<PassThrough>;
  i.check = [](const sdk::Params& p) {
    const auto& lo = p.get_list("min");
    const auto& hi = p.get_list("max");
    for (int k = 0; k < 3; ++k) {
      if (lo[k] <= hi[k]) continue;
      char text[128];
      std::snprintf(text, sizeof text, "min[%d] (%g) must be <= max[%d] (%g)", k, lo[k], k, hi[k]);
      throw sdk::ParamError({"min", "max"}, text);
    }
  };
  return i;
}

void PassThrough::configure(const sdk::Config& config) {
  min_ = config.params.get_list("min");
  max_ = config.params.get_list("max");
}

bool PassThrough::process(sdk::FrameIO& io) {
  auto in = io.input<sdk::PointCloud>("cloud");
  if (!in) return true;
  io.output("cloud", passthrough(*in, min_, max_));
  return true;
}

sdk::ComponentInfo CloudWriter::info() {
  sdk::ComponentInfo i;
  i.type = "tpsc.sink.cloud_writer";
  i.kind = sdk::ComponentKind::Sink;
  i.description =
      "Writes every received cloud to <out>/<node>/cloud_%05d.pcd (nothing without --out)";
  i.params = {
      ParamSpec::integer("buffer", 8, "clouds kept in memory before writing").range(1, 100000),
      ParamSpec::boolean("binary", true, "binary PCD (false: ASCII)")};
  i.inputs = {sdk::port<sdk::PointCloud>("cloud", "cloud to write")};
  i.factory = sdk::make_component<CloudWriter>;
  return i;
}

void CloudWriter::configure(const sdk::Config& config) {
  buffer_ = static_cast<std::size_t>(config.params.get_int("buffer"));
  binary_ = config.params.get_bool("binary");
  log_ = config.log;
  if (!config.out_dir.empty()) {
    dir_ = (std::filesystem::path(config.out_dir) / config.name).string();
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    if (ec) throw std::runtime_error("cannot create " + dir_ + ": " + ec.message());
  }
}

bool CloudWriter::process(sdk::FrameIO& io) {
  auto in = io.input<sdk::PointCloud>("cloud");
  if (!in) return true;
  ++frames_;
  points_ += in->size();
  if (dir_.empty()) return true;
  pending_.emplace_back(io.index, std::move(in));
  if (pending_.size() >= buffer_) flush();
  return true;
}

void CloudWriter::flush() {
  for (const auto& [index, cloud] : pending_) {
    char name[32];
    std::snprintf(name, sizeof name, "cloud_%05d.pcd", index);
    const std::string file = (std::filesystem::path(dir_) / name).string();
    sdk::PclCloud pc;
    sdk::to_pcl(*cloud, pc);
    int rc = 0;
    if (pc.empty()) {
      // PCL refuses to write an empty cloud; write a valid empty PCD header instead.
      std::FILE* f = std::fopen(file.c_str(), "w");
      rc = f ? 0 : -1;
      if (f) {
        std::fputs(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            "FIELDS x y z rgb normal_x normal_y normal_z curvature\nSIZE 4 4 4 4 4 4 4 4\n"
            "TYPE F F F U F F F F\nCOUNT 1 1 1 1 1 1 1 1\nWIDTH 0\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n",
            f);
        rc = std::fclose(f) == 0 ? 0 : -1;
      }
    } else {
      rc = binary_ ? pcl::io::savePCDFileBinary(file, pc) : pcl::io::savePCDFileASCII(file, pc);
    }
    if (rc != 0) throw std::runtime_error("cannot write " + file);
    ++written_;
  }
  pending_.clear();
}

void CloudWriter::finish(sdk::Report& report) {
  report.set("frames", frames_);
  report.set("points", static_cast<double>(points_));
  if (!dir_.empty()) {
    flush();
    report.set("written", written_);
    report.set("dir", dir_);
  }
}

}  // namespace tpsc::basic
