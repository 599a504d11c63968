#include "atlasgs/scene/point_filter.h"

#include <open3d/geometry/PointCloud.h>

#include "atlasgs/util/error.h"

namespace atlasgs {

void OutlierFilterOptions::Validate() const {
  ATLASGS_CHECK(neighbors >= 1, "init_filter.neighbors must be >= 1 (got ", neighbors, ")");
  ATLASGS_CHECK(std_ratio > 0, "init_filter.std_ratio must be > 0 (got ", std_ratio, ")");
}

PointCloud RemoveStatisticalOutliers(const PointCloud& cloud, const OutlierFilterOptions& options,
                                     int64_t* removed) {
  options.Validate();
  if (removed) *removed = 0;
  if (cloud.size() <= static_cast<size_t>(options.neighbors)) return cloud;
  open3d::geometry::PointCloud o3d;
  o3d.points_ = cloud.xyz;
  // Open3D counts the query point among its neighbours; ask for one more to get k others.
  const auto [kept_cloud, kept] = o3d.RemoveStatisticalOutliers(options.neighbors + 1, options.std_ratio);
  PointCloud out;
  out.xyz.reserve(kept.size());
  for (size_t i : kept) {
    out.xyz.push_back(cloud.xyz[i]);
    if (!cloud.rgb.empty()) out.rgb.push_back(cloud.rgb[i]);
    if (cloud.HasTracks()) out.tracks.push_back(cloud.tracks[i]);
  }
  if (removed) *removed = static_cast<int64_t>(cloud.size() - kept.size());
  return out;
}

}  // namespace atlasgs
