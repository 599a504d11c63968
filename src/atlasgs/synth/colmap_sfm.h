// `synth --sfm colmap`: the SfM cloud triangulated by COLMAP from the rendered images at the known
// poses (sfm/colmap_triangulation.h), as a real capture gets it: sparse on plain walls, nothing on a
// plain ceiling, far outliers kept. Its statistics are measured against the scene's rendered
// surface: the distance of every point to the nearest face (Open3D's RaycastingScene) and that
// face's label.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/sfm/colmap_triangulation.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/sfm.h"

namespace atlasgs {

// Runs COLMAP on <out_dir>/images/<names[v]> with `cameras[v]`, its work folder <out_dir>/colmap,
// and fills `stats` (points, mean track length, images with points, distances, labels).
ColmapModel TriangulateSynthImages(const SynthScene& scene, const std::vector<Camera>& cameras,
                                   const std::vector<std::string>& names, const std::filesystem::path& out_dir,
                                   const ColmapRunOptions& options, SfmStats* stats);

// The statistics alone, for a model of `scene`'s images.
void MeasureSfmAgainstSurface(const SynthScene& scene, const ColmapModel& model, SfmStats* stats);

}  // namespace atlasgs
