// Statistical outlier removal for the initial SfM cloud. Structure-from-motion leaves isolated
// points in free space (bad matches). Each becomes an anchor whose nearest-neighbour scale is
// large, i.e. a big floating surfel. Over plain walls no photometric error ever removes it, since
// any colour fits there, and the wall ends up rendered in front of its true position. The reference
// trains on the raw cloud; this filter is an atlasgs option (TrainOptions::init_filter).
#pragma once

#include <cstdint>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct OutlierFilterOptions {
  bool enabled = false;
  int neighbors = 20;     // k nearest neighbours for the mean distance
  double std_ratio = 2.0; // keep mean distance <= global mean + std_ratio x standard deviation
  void Validate() const;
};

// The points (with their colours and tracks) that pass the filter, in input order. Clouds with no
// more than `neighbors` points are returned unchanged.
PointCloud RemoveStatisticalOutliers(const PointCloud& cloud, const OutlierFilterOptions& options,
                                     int64_t* removed = nullptr);

}  // namespace atlasgs
