// Small meshes built in code for geometry tests, and independent reference
// computations (generalized winding number) to compare against.
#pragma once

#include "build_paths.h"
#include <cmath>
#include <numbers>
#include <string>

#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/subdivision.h"

namespace fieldsense::geometry::testing {

/// Axis-aligned box [lo, hi] as 12 outward-facing triangles.
inline TriangleMesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh m;
  m.V.resize(8, 3);
  for (int c = 0; c < 8; ++c)
    m.V.row(c) << ((c & 1) ? hi.x() : lo.x()), ((c & 2) ? hi.y() : lo.y()), ((c & 4) ? hi.z() : lo.z());
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3,  // z = lo
      4, 5, 6, 5, 7, 6,     // z = hi
      0, 1, 4, 1, 5, 4,     // y = lo
      2, 6, 3, 3, 6, 7,     // y = hi
      0, 4, 2, 2, 4, 6,     // x = lo
      1, 3, 5, 3, 7, 5;     // x = hi
  return m;
}

/// Generalized winding number (Jacobson et al. 2013): the sum of signed
/// solid angles / 4π, brute force over all faces. 1 inside, 0 outside a
/// closed mesh — an independent reference for the ray-parity inside test.
inline double winding_number(const TriangleMesh& m, const Eigen::Vector3d& p) {
  double total = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)).transpose() - p, b = m.V.row(m.F(f, 1)).transpose() - p,
                          c = m.V.row(m.F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2 * std::atan2(num, den);
  }
  return total / (4 * std::numbers::pi);
}

/// Unit sphere: an icosahedron midpoint-subdivided `levels` times, vertices
/// projected to radius 1 (10 · 4^levels + 2 vertices).
inline TriangleMesh icosphere(int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  TriangleMesh ico;
  ico.V.resize(12, 3);
  ico.V << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1,
      -t, 0, 1;
  ico.F.resize(20, 3);
  ico.F << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4,
      2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1;
  TriangleMesh s = subdivide(ico, levels, SubdivisionScheme::kMidpoint);
  for (int i = 0; i < s.V.rows(); ++i) s.V.row(i).normalize();
  return s;
}

inline std::string bunny_path() { return std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj"; }

}  // namespace fieldsense::geometry::testing
