// What the mesh readers share: building a checked mesh from polygons, a
// tokenizing line reader with line numbers, opening a file with a clear
// error; and the readers of the formats that have their own source files.
// Internal to core/src/geometry.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <istream>
#include <sstream>
#include <string>
#include <vector>

#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"

namespace fieldsense::geometry::detail {

namespace fs = std::filesystem;

// Accumulates polygons and vertices, checking as it goes.
class MeshBuilder {
 public:
  explicit MeshBuilder(std::string file) : file_(std::move(file)) {}

  void vertex(double x, double y, double z, const std::string& where) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      std::ostringstream s;
      s << file_ << ": " << where << ": vertex " << verts_.size() << " has a non-finite coordinate (" << x << ", " << y
        << ", " << z << "); expected finite numbers";
      throw InputError(s.str());
    }
    verts_.push_back({x, y, z});
  }

  // Polygon with 0-based indices; fanned into triangles.
  void polygon(const std::vector<int64_t>& idx, const std::string& where) {
    if (idx.size() < 3)
      throw InputError(file_ + ": " + where + ": face " + std::to_string(face_count_) + " has " +
                       std::to_string(idx.size()) + " vertices; expected at least 3");
    for (int64_t i : idx)
      if (i < 0 || i >= static_cast<int64_t>(expected_vertices_ >= 0 ? expected_vertices_ : verts_.size()))
        throw InputError(file_ + ": " + where + ": face " + std::to_string(face_count_) + " refers to vertex " +
                         std::to_string(i) + ", out of range [0, " +
                         std::to_string(expected_vertices_ >= 0 ? expected_vertices_ : verts_.size()) + ")");
    if (idx.size() > 3) ++polygons_triangulated_;
    for (size_t k = 1; k + 1 < idx.size(); ++k)
      faces_.push_back({static_cast<int>(idx[0]), static_cast<int>(idx[k]), static_cast<int>(idx[k + 1])});
    ++face_count_;
  }

  // Some formats declare the vertex count before the faces can be checked.
  void expect_vertices(int64_t n) { expected_vertices_ = n; }

  MeshReadResult finish(double factor) {
    if (verts_.empty()) throw InputError(file_ + ": empty mesh: no vertices");
    if (faces_.empty()) throw InputError(file_ + ": empty mesh: no faces");
    MeshReadResult r;
    r.mesh.V.resize(static_cast<Eigen::Index>(verts_.size()), 3);
    for (size_t i = 0; i < verts_.size(); ++i)
      for (int c = 0; c < 3; ++c) r.mesh.V(static_cast<Eigen::Index>(i), c) = verts_[i][static_cast<size_t>(c)] * factor;
    r.mesh.F.resize(static_cast<Eigen::Index>(faces_.size()), 3);
    for (size_t f = 0; f < faces_.size(); ++f)
      for (int c = 0; c < 3; ++c) r.mesh.F(static_cast<Eigen::Index>(f), c) = faces_[f][static_cast<size_t>(c)];
    r.report.polygons_triangulated = polygons_triangulated_;
    r.report.degenerate_faces_dropped = drop_degenerate_faces(r.mesh);
    if (r.report.degenerate_faces_dropped > 0)
      r.report.warnings.push_back(file_ + ": dropped " + std::to_string(r.report.degenerate_faces_dropped) +
                                  " degenerate (zero-area) triangles");
    if (r.mesh.num_faces() == 0) throw InputError(file_ + ": empty mesh: every face is degenerate");
    r.report.topology = analyze_topology(r.mesh);
    const MeshTopology& t = r.report.topology;
    if (!t.closed())
      r.report.warnings.push_back(
          file_ + ": mesh is not closed (" + std::to_string(t.boundary_edges) + " boundary edges, " +
          std::to_string(t.non_manifold_edges) + " non-manifold edges, " + std::to_string(t.inconsistent_edges) +
          " inconsistently oriented edges): inside tests and interior points will refuse it");
    return r;
  }

  const std::string& file() const { return file_; }
  size_t num_vertices() const { return verts_.size(); }

 private:
  std::string file_;
  std::vector<std::array<double, 3>> verts_;
  std::vector<std::array<int, 3>> faces_;
  int64_t face_count_ = 0;
  int64_t polygons_triangulated_ = 0;
  int64_t expected_vertices_ = -1;
};

// Reads whitespace-separated tokens line by line, skipping comments and
// blank lines, keeping the line number for messages.
class LineReader {
 public:
  LineReader(std::istream& in, std::string file, char comment = '#')
      : in_(in), file_(std::move(file)), comment_(comment) {}

  // Next non-empty line's tokens; false at end of file.
  bool next(std::vector<std::string>& tokens) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      if (comment_ != 0) {
        const auto pos = line.find(comment_);
        if (pos != std::string::npos) line.erase(pos);
      }
      std::istringstream s(line);
      tokens.clear();
      for (std::string t; s >> t;) tokens.push_back(t);
      if (!tokens.empty()) return true;
    }
    return false;
  }

  std::string where() const { return "line " + std::to_string(line_no_); }

  double number(const std::string& tok) const {
    // strtod accepts nan/inf, so non-finite values reach the finite check
    // with their value instead of failing as "not a number".
    const char* b = tok.c_str();
    char* e = nullptr;
    const double v = std::strtod(b, &e);
    if (e == b || *e != '\0')
      throw InputError(file_ + ": " + where() + ": '" + tok + "' is not a number");
    return v;
  }

  int64_t integer(const std::string& tok) const {
    const char* b = tok.c_str();
    char* e = nullptr;
    errno = 0;
    const long long v = std::strtoll(b, &e, 10);
    if (e == b || *e != '\0') throw InputError(file_ + ": " + where() + ": '" + tok + "' is not an integer");
    if (errno == ERANGE) throw InputError(file_ + ": " + where() + ": '" + tok + "' is out of range");
    return v;
  }

  std::istream& stream() { return in_; }

 private:
  std::istream& in_;
  std::string file_;
  char comment_;
  int64_t line_no_ = 0;
};

inline std::ifstream open_input(const std::string& path, std::ios::openmode mode = std::ios::in) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, expected a mesh file");
  std::ifstream in(path, mode);
  if (!in) throw InputError(path + ": cannot open for reading");
  return in;
}

/// PLY (ascii, binary little- and big-endian): mesh_read_ply.cpp.
MeshReadResult read_ply(const std::string& path, double factor);
/// STL (ascii and binary), corners welded: mesh_read_stl.cpp.
MeshReadResult read_stl(const std::string& path, double factor);

}  // namespace fieldsense::geometry::detail
