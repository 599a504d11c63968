// `atlasgs view <run> -o <dir>`: an interactive page of a run that works offline from a file://
// URL — the mesh (coloured by RGB, normal, or distance to the GT mesh with the report's colour bar
// and scale; the GT beside it), the splats (Spark, a Gaussian-splat renderer for three.js) and the
// training and held-out cameras, with orbit controls, a cut along gravity (so that a room can be
// seen from above without its ceiling) and views from the cameras.
//
// The folder holds index.html, atlasgs-viewer.js (the page script with three.js and Spark) and
// data.js (the layers, base64 in one script: a file:// page may not fetch() files beside it).
// Meshes over max_triangles are decimated (Open3D quadric decimation) and splats over max_splats
// keep those that contribute most; the summary says what was kept.
#pragma once

#include <filesystem>
#include <string>

namespace atlasgs {

struct ViewerOptions {
  std::filesystem::path scene;    // empty: the scene in the run's config.json
  std::filesystem::path mesh;     // empty: <run>/mesh.ply if it exists
  std::filesystem::path gt_mesh;  // empty: <scene>/gt/mesh.ply if it exists
  size_t max_triangles = 250000;  // per mesh (prediction and GT), decimated past it
  size_t max_splats = 200000;     // 0: every visible splat
  bool splats = true;             // false: no splat layer (a smaller page)
  double error_max = 0.05;        // metres at the top of the error colour scale (report.html's)
  void Validate() const;
};

struct ViewerSummary {
  std::filesystem::path index_html;
  size_t mesh_vertices = 0, mesh_triangles = 0;              // on the page
  size_t source_vertices = 0, source_triangles = 0;          // of the mesh file
  size_t gt_triangles = 0;                                   // on the page, 0 without a GT
  size_t splats = 0, source_splats = 0;                      // on the page, of the run
  size_t cameras = 0;
  double mean_error_cm = 0, within_error_max = 0;            // with a GT: of the page's vertices
  size_t data_bytes = 0;                                     // data.js
  double seconds = 0;
};

ViewerSummary WriteViewer(const std::filesystem::path& run_dir, const std::filesystem::path& out_dir,
                          const ViewerOptions& options = {});

}  // namespace atlasgs
