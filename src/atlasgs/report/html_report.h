// `atlasgs report <run>`: one self-contained report.html (images embedded as base64 PNG data URIs,
// charts as inline SVG) with
//   - the run's configuration and final counts,
//   - a metrics table: mesh metrics from eval's metrics.json (if present) and image PSNR/SSIM
//     computed here over the test views (or the training views when the run holds none out),
//   - loss, loss-term and PSNR curves from log.jsonl,
//   - for a few views side by side: GT RGB, render, depth, normal, semantics,
//   - the mesh from a few viewpoints (CPU z-buffer), coloured by the distance of each vertex to the
//     GT mesh where one exists, with a colour bar in cm.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/util/image_io.h"

namespace atlasgs {

struct ReportOptions {
  std::filesystem::path scene;      // empty: the scene in the run's config.json
  std::filesystem::path eval_json;  // empty: <run>/metrics.json if it exists
  std::filesystem::path mesh;       // empty: <run>/mesh.ply if it exists
  std::filesystem::path gt_mesh;    // empty: <scene>/gt/mesh.ply if it exists
  std::filesystem::path output;     // empty: <run>/report.html
  int num_views = 3;                // views shown side by side
  int max_metric_views = 0;         // views rendered for PSNR/SSIM (0 = all of the split)
  int mesh_views = 3;               // training-camera viewpoints of the mesh (plus one overview)
  int mesh_image_width = 400;
  double error_max = 0.05;          // metres at the top of the error colour scale (the F-score threshold)
  void Validate() const;
};

struct ReportSummary {
  std::filesystem::path path;
  std::string split;          // views the image metrics come from: "test" or "train"
  int metric_views = 0;
  double mean_psnr = 0, mean_ssim = 0;
  bool has_mesh_metrics = false, has_mesh = false, has_gt = false;
  bool has_viewer = false;    // linked to <run>/viewer/index.html
  int images = 0;             // embedded images
  double seconds = 0;
};

ReportSummary WriteReport(const std::filesystem::path& run_dir, const ReportOptions& options = {});

// An image as a PNG data URI ("data:image/png;base64,...").
std::string PngDataUri(const ImageU8& image);
std::string Base64(const std::vector<uint8_t>& bytes);

}  // namespace atlasgs
