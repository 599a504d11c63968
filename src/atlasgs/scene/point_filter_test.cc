#include "atlasgs/scene/point_filter.h"

#include <gtest/gtest.h>

#include <random>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

// A dense noisy plane plus isolated points 0.1-0.5 m off it (the synth SfM outlier model): the
// isolated points go, the plane stays, colours and tracks follow their points.
TEST(PointFilter, RemovesIsolatedPointsAndKeepsTheSurface) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 2), off(0.1, 0.5);
  std::normal_distribution<double> noise(0, 0.01);
  PointCloud cloud;
  const int plane = 4000, outliers = 80;
  for (int i = 0; i < plane + outliers; ++i) {
    const bool outlier = i >= plane;
    cloud.xyz.emplace_back(u(rng), u(rng), outlier ? off(rng) : noise(rng));
    cloud.rgb.emplace_back(outlier ? 1.f : 0.f, 0.f, 0.f);
    cloud.tracks.push_back({static_cast<uint32_t>(i)});
  }
  OutlierFilterOptions options;
  options.enabled = true;
  int64_t removed = 0;
  const PointCloud kept = RemoveStatisticalOutliers(cloud, options, &removed);
  ASSERT_EQ(kept.size() + removed, cloud.size());
  int kept_outliers = 0, kept_far = 0;
  for (size_t i = 0; i < kept.size(); ++i) {
    const bool outlier = kept.xyz[i].z() >= 0.1;
    kept_outliers += outlier;
    kept_far += kept.xyz[i].z() >= 0.2;
    EXPECT_EQ(kept.rgb[i].x(), outlier ? 1.f : 0.f);
    EXPECT_EQ(kept.xyz[i], cloud.xyz[kept.tracks[i][0]]);
  }
  // The mean distance to 20 neighbours on this plane is ~5 cm: every point 20 cm or more off it goes;
  // of those 10-20 cm off, which sit at 2-4 neighbour spacings, most go.
  EXPECT_EQ(kept_far, 0);
  EXPECT_LE(kept_outliers, outliers / 5);
  EXPECT_GE(static_cast<int>(kept.size()) - kept_outliers, plane * 97 / 100);  // <= 3% of the surface lost
}

TEST(PointFilter, SmallCloudsAndValidation) {
  PointCloud cloud;
  cloud.xyz = {{0, 0, 0}, {1, 0, 0}, {5, 5, 5}};
  OutlierFilterOptions options;
  EXPECT_EQ(RemoveStatisticalOutliers(cloud, options).size(), 3u);
  options.std_ratio = 0;
  EXPECT_THROW(options.Validate(), Error);
}

}  // namespace
}  // namespace atlasgs
