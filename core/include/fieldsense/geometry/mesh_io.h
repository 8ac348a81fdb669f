// Mesh files: OBJ (tinyobjloader), PLY (ASCII, binary little/big endian),
// STL (ASCII, binary) and OFF, read into metres; writers for all four.
#pragma once

#include <string>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

struct MeshReadOptions {
  /// Multiplies every coordinate after the unit conversion (dimensionless,
  /// > 0): the bunny is cm-scale arbitrary units, scale it to the part size.
  double scale = 1.0;
  /// Unit of the file's coordinates: "m", "cm", "mm", "um" or "in".
  std::string units = "m";
  void validate() const;
  /// Metres per file unit, times scale.
  double factor() const;
};

struct MeshReadReport {
  int64_t degenerate_faces_dropped = 0;
  int64_t polygons_triangulated = 0;  ///< faces with more than 3 vertices fanned into triangles
  MeshTopology topology;
  /// Human-readable warnings (degenerate faces, open or non-manifold mesh).
  std::vector<std::string> warnings;
};

struct MeshReadResult {
  TriangleMesh mesh;
  MeshReadReport report;
};

/// Reads a mesh, format chosen by the extension (.obj .ply .stl .off, any
/// case). Throws InputError naming the file and the line or element for a
/// missing file, unknown extension, empty mesh, non-finite coordinates,
/// face index out of range or truncated binary data. Degenerate triangles
/// are dropped and counted; open or non-manifold meshes load with a warning.
MeshReadResult read_mesh(const std::string& path, const MeshReadOptions& options = {});

/// Writes a mesh, format chosen by the extension: .obj (text), .ply (binary
/// little endian), .stl (binary), .off (text). Coordinates in metres,
/// written with round-trip precision.
void write_mesh(const std::string& path, const TriangleMesh& mesh);

}  // namespace fieldsense::geometry
