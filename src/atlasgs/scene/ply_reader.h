// A PLY reader of our own (the writers stay Open3D's): ascii, binary little- and big-endian, every
// scalar type, any elements and properties (those not used are skipped by their declared layout).
// Open3D's reader was fuzzed into segmentation faults by truncated bodies and out-of-range face
// indices (./run fuzz, harnesses ply_points and ply_mesh); this one checks every count against the
// bytes there are before it allocates, and every face index against the vertex count.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace atlasgs {

struct PlyContents {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> colors;     // [0, 1]; empty without red/green/blue vertex properties
  std::vector<Eigen::Vector3i> triangles;  // faces of n > 3 vertices as a fan (v0, vi, vi+1)
  // A vertex property named "label" (ScanNet's *_vh_clean_2.labels.ply: the NYU40 class id); empty
  // without one.
  std::vector<int64_t> vertex_labels;
};

// Parses a whole PLY file; `source` names it in errors. Throws atlasgs::Error on anything malformed:
// a bad header, a body shorter than its elements, a non-finite vertex, a face index out of range.
PlyContents ParsePly(const std::vector<uint8_t>& bytes, const std::string& source);

}  // namespace atlasgs
