// What the capture importers share: the frames they keep, and the GT in the layout `atlasgs eval`
// finds (<scene>/gt/mesh.ply, <scene>/gt/mesh_labels.npy: uint8, one class per face, 0 wall, 1 floor,
// 2 ceiling, 3 other).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <vector>

#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

// At most `max_count` of `kept` (0: all), evenly spread, the first and the last included.
std::vector<size_t> ThinEvenly(const std::vector<size_t>& kept, int max_count);

// Each face's class: the majority of its three vertices' (with three different classes, the first
// vertex's). `vertex_classes` has one entry in 0..3 per vertex.
std::vector<uint8_t> FaceClassesFromVertices(const std::vector<int>& vertex_classes,
                                             const std::vector<Eigen::Vector3i>& triangles);

// Writes the mesh, and the face classes when given (one per face); returns their share per class
// (empty without classes).
std::vector<double> WriteGt(const std::filesystem::path& scene, const TriangleMesh& mesh,
                            const std::vector<uint8_t>& face_classes);

}  // namespace atlasgs
