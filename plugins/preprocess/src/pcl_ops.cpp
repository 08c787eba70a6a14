// The PCL-based variants (kept in one translation unit: PCL's templates are slow to compile).
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <cmath>
#include <limits>

#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/pcl_interop.h"

namespace tpsc::pre {

void voxel_grid_pcl(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out) {
  sdk::PointCloud finite;
  crop_sphere(in, nullptr, 0.0f, finite);
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == in.size() && !in.empty();
  sdk::PclCloud::Ptr src(new sdk::PclCloud);
  sdk::to_pcl(finite, *src);
  sdk::PclCloud dst;
  if (!src->empty()) {
    pcl::VoxelGrid<sdk::PclPoint> vg;
    vg.setInputCloud(src);
    vg.setLeafSize(leaf, leaf, leaf);
    vg.setDownsampleAllData(true);  // averages rgb, normals and curvature (our sensor) too
    vg.filter(dst);
  }
  sdk::PointCloud o;
  o.frame_id = in.frame_id;
  o.stamp = in.stamp;
  o.viewpoints = in.viewpoints;
  sdk::from_pcl(dst, o, normals, colors, sensors);
  out = std::move(o);
}

void normals_pcl(sdk::PointCloud& cloud, const NormalOptions& opt) {
  crop_sphere(cloud, nullptr, 0.0f, cloud);
  if (cloud.empty()) {
    cloud.normal.clear();
    return;
  }
  const bool colors = cloud.has_colors();
  const bool sensors = cloud.sensor.size() == cloud.size();
  sdk::PclCloud::Ptr src(new sdk::PclCloud);
  sdk::to_pcl(cloud, *src);
  pcl::NormalEstimationOMP<sdk::PclPoint, pcl::Normal> ne(
      static_cast<unsigned>(opt.threads > 0 ? opt.threads : 0));
  ne.setInputCloud(src);
  pcl::search::KdTree<sdk::PclPoint>::Ptr tree(new pcl::search::KdTree<sdk::PclPoint>);
  ne.setSearchMethod(tree);
  if (opt.k > 0)
    ne.setKSearch(opt.k);
  else
    ne.setRadiusSearch(opt.radius);
  pcl::PointCloud<pcl::Normal> nrm;
  ne.compute(nrm);
  sdk::PointCloud o;
  o.frame_id = cloud.frame_id;
  o.stamp = cloud.stamp;
  o.viewpoints = cloud.viewpoints;
  for (std::size_t i = 0; i < nrm.size(); ++i) {
    const auto& n = nrm[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z))
      continue;
    o.xyz.insert(o.xyz.end(), &cloud.xyz[3 * i], &cloud.xyz[3 * i] + 3);
    o.normal.push_back(n.normal_x);
    o.normal.push_back(n.normal_y);
    o.normal.push_back(n.normal_z);
    if (colors) o.rgb.insert(o.rgb.end(), &cloud.rgb[3 * i], &cloud.rgb[3 * i] + 3);
    if (sensors) o.sensor.push_back(cloud.sensor[i]);
  }
  orient_normals(o);
  cloud = std::move(o);
}

void mls(const sdk::PointCloud& in, float radius, int order, sdk::PointCloud& out) {
  sdk::PointCloud finite;
  crop_sphere(in, nullptr, 0.0f, finite);
  const bool colors = in.has_colors();
  const bool sensors = in.sensor.size() == in.size() && !in.empty();
  sdk::PclCloud::Ptr src(new sdk::PclCloud);
  sdk::to_pcl(finite, *src);
  sdk::PclCloud dst;
  std::vector<int> corr;
  if (!src->empty()) {
    pcl::MovingLeastSquares<sdk::PclPoint, sdk::PclPoint> m;
    m.setInputCloud(src);
    pcl::search::KdTree<sdk::PclPoint>::Ptr tree(new pcl::search::KdTree<sdk::PclPoint>);
    m.setSearchMethod(tree);
    m.setSearchRadius(radius);
    m.setPolynomialOrder(order);
    m.setComputeNormals(true);
    m.process(dst);
    if (auto ci = m.getCorrespondingIndices()) corr.assign(ci->indices.begin(), ci->indices.end());
  }
  sdk::PointCloud o;
  o.frame_id = in.frame_id;
  o.stamp = in.stamp;
  o.viewpoints = in.viewpoints;
  sdk::from_pcl(dst, o, true, colors, false);
  if (sensors) {
    // MLS writes the fit's curvature into `curvature`: take the sensor from the source point.
    o.sensor.resize(o.size(), 0);
    for (std::size_t i = 0; i < o.size(); ++i) {
      const std::size_t j = i < corr.size() && corr[i] >= 0 ? static_cast<std::size_t>(corr[i]) : i;
      if (j < finite.sensor.size()) o.sensor[i] = finite.sensor[j];
    }
  }
  // Drop points whose fit gave no normal.
  sdk::PointCloud keep;
  keep.frame_id = o.frame_id;
  keep.stamp = o.stamp;
  keep.viewpoints = o.viewpoints;
  for (std::size_t i = 0; i < o.size(); ++i) {
    const float* p = &o.xyz[3 * i];
    const float* n = &o.normal[3 * i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]) ||
        !std::isfinite(n[0]) || !std::isfinite(n[1]) || !std::isfinite(n[2]))
      continue;
    keep.xyz.insert(keep.xyz.end(), p, p + 3);
    keep.normal.insert(keep.normal.end(), n, n + 3);
    if (colors) keep.rgb.insert(keep.rgb.end(), &o.rgb[3 * i], &o.rgb[3 * i] + 3);
    if (sensors) keep.sensor.push_back(o.sensor[i]);
  }
  orient_normals(keep);
  out = std::move(keep);
}

}  // namespace tpsc::pre
