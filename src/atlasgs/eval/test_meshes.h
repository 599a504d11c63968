// Meshes made in code for the eval tests, and checks they share.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "atlasgs/eval/mesh_metrics.h"
#include "atlasgs/scene/ply_io.h"

namespace atlasgs::testing_meshes {

// Whether p lies in triangle (a, b, c): in its plane and with barycentric coordinates >= 0 (to 1e-9).
inline ::testing::AssertionResult InTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double u = (b - p).cross(c - p).dot(n) / n.squaredNorm(), v = (c - p).cross(a - p).dot(n) / n.squaredNorm();
  const double off = std::abs((p - a).dot(n)) / n.norm();
  if (off < 1e-9 && u >= -1e-9 && v >= -1e-9 && u + v <= 1 + 1e-9) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "point " << p.transpose() << ": " << off << " off the plane, barycentric ("
                                       << u << ", " << v << ")";
}

// The totals of metrics computed with labels are those without, bit for bit.
inline void ExpectSameTotals(const ReconstructionMetrics& labelled, const ReconstructionMetrics& plain) {
  EXPECT_FALSE(labelled.per_class.empty());
  EXPECT_TRUE(plain.per_class.empty());
  EXPECT_EQ(labelled.accuracy, plain.accuracy);
  EXPECT_EQ(labelled.completeness, plain.completeness);
  EXPECT_EQ(labelled.precision, plain.precision);
  EXPECT_EQ(labelled.recall, plain.recall);
  EXPECT_EQ(labelled.fscore, plain.fscore);
  EXPECT_EQ(labelled.normal_consistency, plain.normal_consistency);
  EXPECT_EQ(labelled.num_pred, plain.num_pred);
  EXPECT_EQ(labelled.num_gt, plain.num_gt);
}

// Square [0, size]^2 at height z in the xy-plane, n x n quads (2 triangles each).
inline TriangleMesh Plane(int n, double size, double z) {
  TriangleMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.vertices.emplace_back(size * i / n, size * j / n, z);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.triangles.emplace_back(a, b, d);
      m.triangles.emplace_back(a, d, c);
    }
  return m;
}

// Closed axis-aligned box [lo, hi], 12 triangles, outward-facing.
inline TriangleMesh Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  return m;
}

inline TriangleMesh Append(TriangleMesh a, const TriangleMesh& b);
inline TriangleMesh Transformed(TriangleMesh m, const Eigen::Matrix3d& r, const Eigen::Vector3d& t);

// Box [lo, hi] whose six faces are n x n grids (dense vertices, as the vertex-based protocols need;
// the faces are separate grids, so edge vertices are duplicated).
inline TriangleMesh DenseBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int n) {
  const Eigen::Vector3d e = hi - lo;
  TriangleMesh out;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      // Plane's (a, b, z) -> coordinates (u, v, w) with w along `axis`.
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      m(u, 0) = e[u];
      m(v, 1) = e[v];
      m(axis, 2) = 1;
      Eigen::Vector3d t = lo;
      t[axis] += side * e[axis];
      out = Append(out, Transformed(Plane(n, 1.0, 0.0), m, t));
    }
  return out;
}

inline TriangleMesh Append(TriangleMesh a, const TriangleMesh& b) {
  const int off = int(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const auto& t : b.triangles) a.triangles.push_back(t + Eigen::Vector3i::Constant(off));
  return a;
}

inline TriangleMesh Transformed(TriangleMesh m, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  for (auto& v : m.vertices) v = r * v + t;
  return m;
}

}  // namespace atlasgs::testing_meshes
