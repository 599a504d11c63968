// Semantic classes of a labelled GT mesh, for the per-class metrics (docs/evaluation.md "Per-class
// metrics"). Synth scenes ship gt/mesh_labels.npy: uint8 (F,), one label per face of gt/mesh.ply,
// 0 wall, 1 floor, 2 ceiling, 3 other.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/dataset.h"
#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

// The classes are scene/dataset.h's SemanticClass.
inline constexpr const char* kSemanticClassNames[kNumSemanticClasses] = {"wall", "floor", "ceiling", "other"};
constexpr int kNoLabel = -1;  // a point of no class: a GT vertex no face references

// A per-face label file (.npy, 1-D, any integer dtype, values 0..3) for a GT mesh of `num_faces` faces;
// errors name the file (and, for a length mismatch, both counts and `gt_name`).
std::vector<int> ReadFaceLabels(const std::filesystem::path& path, size_t num_faces, const std::string& gt_name);

// One label per vertex for the vertex-based protocols: the label of its largest-area adjacent face
// (the lowest face index among equal areas; a zero-area face counts, with area 0), kNoLabel for a
// vertex no face references.
std::vector<int> VertexLabels(const TriangleMesh& mesh, const std::vector<int>& face_labels);

struct GtLabels {
  std::vector<int> faces;      // one per GT face; empty: no per-class metrics
  std::filesystem::path path;  // where they came from
  std::string note;            // how they were found, or why the scene's file is not used (empty: no file)
};

// The GT's face labels: `explicit_path` when given (a length mismatch is an error); otherwise, when
// `gt` is <scene>/gt/mesh.ply, <scene>/gt/mesh_labels.npy if it exists and has one label per face of
// the GT (another length leaves it unused, said in `note`).
GtLabels ResolveGtLabels(const std::filesystem::path& explicit_path, const std::filesystem::path& scene,
                         const std::filesystem::path& gt, size_t num_faces);

}  // namespace atlasgs
