#include "fieldsense/geometry/mesh_io.h"

#include <tiny_obj_loader.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

#include "fieldsense/error.h"
#include "mesh_readers.h"

namespace fieldsense::geometry {
namespace {

namespace fs = std::filesystem;
using detail::LineReader;
using detail::MeshBuilder;
using detail::open_input;
using detail::read_ply;
using detail::read_stl;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// ---------------------------------------------------------------- OBJ
MeshReadResult read_obj(const std::string& path, double factor) {
  open_input(path);  // uniform "no such file" message
  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // fan-triangulate ourselves to count and check
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config))
    throw InputError(path + ": OBJ parse error: " + reader.Error());
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  // tinyobjloader's number parser does not read "nan"/"inf" (it yields 0
  // or stops): scan the 'v' records ourselves so that a NaN in the file
  // never loads as a valid coordinate.
  {
    std::ifstream in(path);
    std::string line;
    int64_t line_no = 0, v_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.size() > 1 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) {
        ++v_no;
        std::istringstream s(line.substr(1));
        for (std::string tok; s >> tok;) {
          const double v = std::strtod(tok.c_str(), nullptr);
          if (!std::isfinite(v))
            throw InputError(path + ": line " + std::to_string(line_no) + ": vertex " + std::to_string(v_no - 1) +
                             " has a non-finite coordinate '" + tok + "'; expected finite numbers");
        }
      }
    }
  }
  MeshBuilder b(path);
  for (size_t i = 0; 3 * i + 2 < attrib.vertices.size(); ++i)
    b.vertex(attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2],
             "'v' record " + std::to_string(i + 1));
  std::vector<int64_t> idx;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    size_t offset = 0;
    for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const size_t nv = shape.mesh.num_face_vertices[f];
      idx.clear();
      for (size_t k = 0; k < nv; ++k) idx.push_back(shape.mesh.indices[offset + k].vertex_index);
      offset += nv;
      b.polygon(idx, "shape '" + shape.name + "'");
    }
  }
  return b.finish(factor);
}

// ---------------------------------------------------------------- OFF
MeshReadResult read_off(const std::string& path, double factor) {
  std::ifstream in = open_input(path);
  LineReader r(in, path);
  MeshBuilder b(path);
  std::vector<std::string> t;
  if (!r.next(t)) throw InputError(path + ": empty mesh: empty file");
  // The header keyword may share its line with the counts ("OFF 8 6 12").
  if (t[0] != "OFF") throw InputError(path + ": " + r.where() + ": expected 'OFF' header, found '" + t[0] + "'");
  t.erase(t.begin());
  if (t.empty() && !r.next(t)) throw InputError(path + ": truncated: missing the vertex/face counts line");
  if (t.size() < 2) throw InputError(path + ": " + r.where() + ": expected 'nvertices nfaces [nedges]'");
  const int64_t nv = r.integer(t[0]), nf = r.integer(t[1]);
  if (nv < 0 || nf < 0) throw InputError(path + ": " + r.where() + ": negative vertex or face count");
  b.expect_vertices(nv);
  for (int64_t i = 0; i < nv; ++i) {
    if (!r.next(t)) throw InputError(path + ": truncated: header declares " + std::to_string(nv) +
                                     " vertices, file ends after " + std::to_string(i));
    if (t.size() < 3) throw InputError(path + ": " + r.where() + ": vertex " + std::to_string(i) + " has " +
                                       std::to_string(t.size()) + " coordinates; expected 3");
    b.vertex(r.number(t[0]), r.number(t[1]), r.number(t[2]), r.where());
  }
  std::vector<int64_t> idx;
  for (int64_t f = 0; f < nf; ++f) {
    if (!r.next(t)) throw InputError(path + ": truncated: header declares " + std::to_string(nf) +
                                     " faces, file ends after " + std::to_string(f));
    const int64_t n = r.integer(t[0]);
    if (n < 0 || n > static_cast<int64_t>(t.size()) - 1)
      throw InputError(path + ": " + r.where() + ": face " + std::to_string(f) + " declares " + std::to_string(n) +
                       " vertices but lists " + std::to_string(t.size() - 1));
    idx.clear();
    for (int64_t k = 0; k < n; ++k) idx.push_back(r.integer(t[static_cast<size_t>(k + 1)]));
    b.polygon(idx, r.where());
  }
  return b.finish(factor);
}

// ---------------------------------------------------------------- writers
void put_le(std::ostream& out, const void* p, size_t n) {
  unsigned char buf[8];
  std::memcpy(buf, p, n);
  if (std::endian::native == std::endian::big) std::reverse(buf, buf + n);
  out.write(reinterpret_cast<const char*>(buf), static_cast<std::streamsize>(n));
}

}  // namespace

void MeshReadOptions::validate() const {
  if (!(std::isfinite(scale) && scale > 0))
    throw InputError("mesh.scale = " + std::to_string(scale) + ": must be finite and > 0");
  factor();
}

double MeshReadOptions::factor() const {
  static const std::map<std::string, double> units_m = {
      {"m", 1.0}, {"cm", 1e-2}, {"mm", 1e-3}, {"um", 1e-6}, {"in", 0.0254}};
  auto it = units_m.find(units);
  if (it == units_m.end()) throw InputError("mesh.units = '" + units + "': must be one of m, cm, mm, um, in");
  return it->second * scale;
}

MeshReadResult read_mesh(const std::string& path, const MeshReadOptions& options) {
  options.validate();
  const std::string ext = lower_extension(path);
  const double factor = options.factor();
  MeshReadResult r;
  if (ext == ".obj") r = read_obj(path, factor);
  else if (ext == ".ply") r = read_ply(path, factor);
  else if (ext == ".stl") r = read_stl(path, factor);
  else if (ext == ".off") r = read_off(path, factor);
  else throw InputError(path + ": unknown mesh extension '" + ext + "'; expected .obj, .ply, .stl or .off");
  // Finite but absurd (or overflowed by the scale): no part is 1000 km across.
  constexpr double kFar = 1e6;  // m
  for (Eigen::Index i = 0; i < r.mesh.V.rows(); ++i)
    if (!(r.mesh.V.row(i).cwiseAbs().maxCoeff() <= kFar)) {
      std::ostringstream m;
      m << path << ": vertex " << i << " lies at (" << r.mesh.V(i, 0) << ", " << r.mesh.V(i, 1) << ", " << r.mesh.V(i, 2)
        << ") m, beyond 1000 km of the origin; expected a part's coordinates (check mesh units and scale)";
      throw InputError(m.str());
    }
  return r;
}

void write_mesh(const std::string& path, const TriangleMesh& mesh) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory; expected a mesh file name ending .obj, .ply, .stl or .off");
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".stl" && ext != ".off")
    throw InputError(path + ": unknown mesh extension '" + ext + "'; expected .obj, .ply, .stl or .off");
  // Write to a temporary file and rename, so a failed write never leaves a
  // truncated mesh behind under the final name.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::out | std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot open for writing");
    out.precision(17);
    if (ext == ".obj") {
      out << "# written by fieldsense (metres)\n";
      for (int i = 0; i < mesh.num_vertices(); ++i)
        out << "v " << mesh.V(i, 0) << ' ' << mesh.V(i, 1) << ' ' << mesh.V(i, 2) << '\n';
      for (int f = 0; f < mesh.num_faces(); ++f)
        out << "f " << mesh.F(f, 0) + 1 << ' ' << mesh.F(f, 1) + 1 << ' ' << mesh.F(f, 2) + 1 << '\n';
    } else if (ext == ".off") {
      out << "OFF\n" << mesh.num_vertices() << ' ' << mesh.num_faces() << " 0\n";
      for (int i = 0; i < mesh.num_vertices(); ++i)
        out << mesh.V(i, 0) << ' ' << mesh.V(i, 1) << ' ' << mesh.V(i, 2) << '\n';
      for (int f = 0; f < mesh.num_faces(); ++f)
        out << "3 " << mesh.F(f, 0) << ' ' << mesh.F(f, 1) << ' ' << mesh.F(f, 2) << '\n';
    } else if (ext == ".ply") {
      out << "ply\nformat binary_little_endian 1.0\ncomment written by fieldsense (metres)\nelement vertex "
          << mesh.num_vertices() << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
          << mesh.num_faces() << "\nproperty list uchar int vertex_indices\nend_header\n";
      for (int i = 0; i < mesh.num_vertices(); ++i)
        for (int c = 0; c < 3; ++c) put_le(out, &mesh.V(i, c), 8);
      for (int f = 0; f < mesh.num_faces(); ++f) {
        const uint8_t three = 3;
        out.write(reinterpret_cast<const char*>(&three), 1);
        for (int c = 0; c < 3; ++c) put_le(out, &mesh.F(f, c), 4);
      }
    } else {  // .stl, binary
      char header[80] = {};
      std::snprintf(header, sizeof header, "binary STL written by fieldsense (metres)");
      out.write(header, 80);
      const auto n = static_cast<uint32_t>(mesh.num_faces());
      put_le(out, &n, 4);
      for (int f = 0; f < mesh.num_faces(); ++f) {
        const Eigen::Vector3d p0 = mesh.V.row(mesh.F(f, 0)), p1 = mesh.V.row(mesh.F(f, 1)), p2 = mesh.V.row(mesh.F(f, 2));
        Eigen::Vector3d nrm = (p1 - p0).cross(p2 - p0);
        if (nrm.norm() > 0) nrm.normalize();
        for (const Eigen::Vector3d& v : {nrm, p0, p1, p2})
          for (int c = 0; c < 3; ++c) {
            const auto x = static_cast<float>(v[c]);
            put_le(out, &x, 4);
          }
        const uint16_t attr = 0;
        put_le(out, &attr, 2);
      }
    }
    out.flush();
    if (!out) throw InputError(path + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace fieldsense::geometry
