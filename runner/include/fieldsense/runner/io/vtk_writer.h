// VTK XML PolyData (.vtp) files for ParaView: points, vertex cells, line
// and triangle cells, and named point-data arrays. Written as "appended raw"
// binary with UInt64 block headers (what VTK's own writers produce).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::runner {

struct VtkArray {
  std::string name;
  int components = 1;
  bool integer = false;        ///< Int32 instead of Float64
  std::vector<double> values;  ///< points × components, point-major
};

struct VtkPolyData {
  geometry::Vertices points;                ///< m
  std::vector<int> verts;                   ///< points drawn as vertex cells
  std::vector<std::array<int, 2>> lines;    ///< line cells
  geometry::Faces triangles;                ///< triangle cells
  std::vector<VtkArray> point_data;         ///< each sized points × components

  /// Appends a mesh's vertices and triangles; returns the index offset.
  int add_mesh(const geometry::TriangleMesh& mesh);
  /// Appends points as vertex cells; returns the index offset.
  int add_points(const geometry::Vertices& p);
};

/// Writes atomically (temporary file + rename). Throws InputError if an
/// array's size does not match the point count or the file cannot be written.
void write_vtp(const std::string& path, const VtkPolyData& data);

/// ParaView collection (.pvd) of time steps: (time, file relative to the .pvd).
void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& steps);

}  // namespace fieldsense::runner
