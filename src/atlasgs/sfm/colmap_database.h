// Reading what COLMAP stored in its SQLite database (database.db): the ids it gave the images and
// cameras, the feature counts and the verified image pairs. COLMAP assigns the ids itself, so a model
// written for point_triangulator must take them from here rather than assume an order.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace atlasgs {

struct ColmapDatabaseCamera {
  uint32_t camera_id = 0;
  int model_id = -1;  // COLMAP's model id: 0 SIMPLE_PINHOLE, 1 PINHOLE, ...
  uint64_t width = 0, height = 0;
  std::vector<double> params;
};

struct ColmapDatabaseImage {
  uint32_t image_id = 0;
  uint32_t camera_id = 0;
  std::string name;
  int64_t num_keypoints = 0;  // 0 when the image has no keypoints row
};

struct ColmapDatabase {
  std::map<uint32_t, ColmapDatabaseCamera> cameras;
  std::vector<ColmapDatabaseImage> images;  // by image id
  int64_t num_matched_pairs = 0;            // pairs with raw matches
  int64_t num_verified_pairs = 0;           // pairs with geometrically verified inliers

  // The image called `name`, or nullptr.
  const ColmapDatabaseImage* FindImage(const std::string& name) const;
};

// Reads the cameras, images and pair counts of `path` (read-only). Errors name the file.
ColmapDatabase ReadColmapDatabase(const std::filesystem::path& path);

}  // namespace atlasgs
