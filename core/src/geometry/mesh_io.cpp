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

namespace fieldsense::geometry {
namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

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
    const long long v = std::strtoll(b, &e, 10);
    if (e == b || *e != '\0') throw InputError(file_ + ": " + where() + ": '" + tok + "' is not an integer");
    return v;
  }

  std::istream& stream() { return in_; }

 private:
  std::istream& in_;
  std::string file_;
  char comment_;
  int64_t line_no_ = 0;
};

std::ifstream open_input(const std::string& path, std::ios::openmode mode = std::ios::in) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, expected a mesh file");
  std::ifstream in(path, mode);
  if (!in) throw InputError(path + ": cannot open for reading");
  return in;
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
    if (n < 0 || static_cast<int64_t>(t.size()) < n + 1)
      throw InputError(path + ": " + r.where() + ": face " + std::to_string(f) + " declares " + std::to_string(n) +
                       " vertices but lists " + std::to_string(t.size() - 1));
    idx.clear();
    for (int64_t k = 0; k < n; ++k) idx.push_back(r.integer(t[static_cast<size_t>(k + 1)]));
    b.polygon(idx, r.where());
  }
  return b.finish(factor);
}

// ---------------------------------------------------------------- PLY
enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

PlyType ply_type(const std::string& name, const std::string& where) {
  static const std::map<std::string, PlyType> types = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16}, {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  auto it = types.find(name);
  if (it == types.end()) throw InputError(where + ": unknown PLY property type '" + name + "'");
  return it->second;
}

size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8: case PlyType::kUint8: return 1;
    case PlyType::kInt16: case PlyType::kUint16: return 2;
    case PlyType::kInt32: case PlyType::kUint32: case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> props;
};

enum class PlyFormat { kAscii, kLittle, kBig };

class PlyBinary {
 public:
  PlyBinary(std::istream& in, bool big, std::string file) : in_(in), big_(big), file_(std::move(file)) {}
  double read(PlyType t, const std::string& element, int64_t index) {
    unsigned char buf[8];
    const size_t n = ply_size(t);
    if (!in_.read(reinterpret_cast<char*>(buf), static_cast<std::streamsize>(n)))
      throw InputError(file_ + ": truncated binary PLY: data ends inside " + element + " " + std::to_string(index));
    if (big_ != (std::endian::native == std::endian::big)) std::reverse(buf, buf + n);
    switch (t) {
      case PlyType::kInt8: { int8_t v; std::memcpy(&v, buf, 1); return v; }
      case PlyType::kUint8: { uint8_t v; std::memcpy(&v, buf, 1); return v; }
      case PlyType::kInt16: { int16_t v; std::memcpy(&v, buf, 2); return v; }
      case PlyType::kUint16: { uint16_t v; std::memcpy(&v, buf, 2); return v; }
      case PlyType::kInt32: { int32_t v; std::memcpy(&v, buf, 4); return v; }
      case PlyType::kUint32: { uint32_t v; std::memcpy(&v, buf, 4); return v; }
      case PlyType::kFloat32: { float v; std::memcpy(&v, buf, 4); return v; }
      case PlyType::kFloat64: { double v; std::memcpy(&v, buf, 8); return v; }
    }
    return 0;
  }

 private:
  std::istream& in_;
  bool big_;
  std::string file_;
};

MeshReadResult read_ply(const std::string& path, double factor) {
  std::ifstream in = open_input(path, std::ios::in | std::ios::binary);
  std::string line;
  int64_t line_no = 0;
  auto where = [&] { return path + ": line " + std::to_string(line_no); };
  if (!std::getline(in, line)) throw InputError(path + ": empty mesh: empty file");
  ++line_no;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != "ply") throw InputError(where() + ": expected 'ply' magic, found '" + line.substr(0, 20) + "'");
  PlyFormat format = PlyFormat::kAscii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  for (;;) {
    if (!std::getline(in, line)) throw InputError(path + ": truncated PLY header: no 'end_header'");
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream s(line);
    std::string kw;
    s >> kw;
    if (kw == "end_header") break;
    if (kw == "comment" || kw == "obj_info" || kw.empty()) continue;
    if (kw == "format") {
      std::string f, ver;
      s >> f >> ver;
      if (f == "ascii") format = PlyFormat::kAscii;
      else if (f == "binary_little_endian") format = PlyFormat::kLittle;
      else if (f == "binary_big_endian") format = PlyFormat::kBig;
      else throw InputError(where() + ": unknown PLY format '" + f + "'");
      have_format = true;
    } else if (kw == "element") {
      PlyElement e;
      s >> e.name >> e.count;
      if (!s || e.count < 0) throw InputError(where() + ": malformed element line '" + line + "'");
      elements.push_back(e);
    } else if (kw == "property") {
      if (elements.empty()) throw InputError(where() + ": property before any element");
      PlyProperty p;
      std::string type;
      s >> type;
      if (type == "list") {
        std::string ct, it;
        s >> ct >> it >> p.name;
        p.is_list = true;
        p.count_type = ply_type(ct, where());
        p.type = ply_type(it, where());
      } else {
        p.type = ply_type(type, where());
        s >> p.name;
      }
      elements.back().props.push_back(p);
    } else {
      throw InputError(where() + ": unknown PLY header keyword '" + kw + "'");
    }
  }
  if (!have_format) throw InputError(path + ": PLY header has no 'format' line");

  MeshBuilder b(path);
  PlyBinary bin(in, format == PlyFormat::kBig, path);
  std::vector<std::string> tokens;
  LineReader ascii(in, path, 0);
  size_t tok_pos = 0;
  // One element record's values, ASCII or binary, as doubles.
  auto next_value = [&](PlyType t, const std::string& element, int64_t index) -> double {
    if (format != PlyFormat::kAscii) return bin.read(t, element, index);
    while (tok_pos >= tokens.size()) {
      if (!ascii.next(tokens))
        throw InputError(path + ": truncated PLY: data ends inside " + element + " " + std::to_string(index));
      tok_pos = 0;
    }
    return ascii.number(tokens[tok_pos++]);
  };
  std::vector<int64_t> idx;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, ilist = -1;
    for (size_t p = 0; p < e.props.size(); ++p) {
      const std::string& n = e.props[p].name;
      if (n == "x") ix = static_cast<int>(p);
      if (n == "y") iy = static_cast<int>(p);
      if (n == "z") iz = static_cast<int>(p);
      if (e.props[p].is_list && (n == "vertex_indices" || n == "vertex_index")) ilist = static_cast<int>(p);
    }
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0))
      throw InputError(path + ": PLY element 'vertex' lacks x, y or z properties");
    if (is_vertex) b.expect_vertices(e.count);
    if (is_face && ilist < 0) throw InputError(path + ": PLY element 'face' lacks a 'vertex_indices' list");
    double xyz[3] = {0, 0, 0};
    for (int64_t i = 0; i < e.count; ++i) {
      for (size_t p = 0; p < e.props.size(); ++p) {
        const PlyProperty& prop = e.props[p];
        if (prop.is_list) {
          const double nd = next_value(prop.count_type, e.name, i);
          const int64_t n = static_cast<int64_t>(nd);
          if (nd < 0) throw InputError(path + ": PLY " + e.name + " " + std::to_string(i) + ": negative list length");
          if (static_cast<int>(p) == ilist) idx.clear();
          for (int64_t k = 0; k < n; ++k) {
            const double v = next_value(prop.type, e.name, i);
            if (static_cast<int>(p) == ilist) idx.push_back(static_cast<int64_t>(v));
          }
        } else {
          const double v = next_value(prop.type, e.name, i);
          if (static_cast<int>(p) == ix) xyz[0] = v;
          if (static_cast<int>(p) == iy) xyz[1] = v;
          if (static_cast<int>(p) == iz) xyz[2] = v;
        }
      }
      if (is_vertex) b.vertex(xyz[0], xyz[1], xyz[2], "PLY vertex element");
      if (is_face) b.polygon(idx, "PLY face element");
    }
  }
  return b.finish(factor);
}

// ---------------------------------------------------------------- STL
// STL stores triangle soups; identical corner positions are welded into
// shared vertices (exact comparison) so that topology checks work.
class Welder {
 public:
  explicit Welder(MeshBuilder& b) : b_(b) {}
  int64_t add(double x, double y, double z, const std::string& where) {
    const std::array<double, 3> key = {x, y, z};
    auto it = map_.find(key);
    if (it != map_.end()) return it->second;
    const auto id = static_cast<int64_t>(b_.num_vertices());
    b_.vertex(x, y, z, where);
    map_.emplace(key, id);
    return id;
  }

 private:
  MeshBuilder& b_;
  std::map<std::array<double, 3>, int64_t> map_;
};

MeshReadResult read_stl(const std::string& path, double factor) {
  std::ifstream in = open_input(path, std::ios::in | std::ios::binary);
  const auto size = static_cast<int64_t>(fs::file_size(path));
  MeshBuilder b(path);
  Welder weld(b);
  char header[80] = {};
  in.read(header, 80);
  const bool starts_solid = in.gcount() >= 5 && std::strncmp(header, "solid", 5) == 0;
  uint32_t count = 0;
  bool binary_size_matches = false;
  if (size >= 84) {
    in.read(reinterpret_cast<char*>(&count), 4);
    if (std::endian::native == std::endian::big) count = __builtin_bswap32(count);
    binary_size_matches = size == 84 + 50 * static_cast<int64_t>(count);
  }
  // Some binary writers start the header with "solid" too: trust the size.
  if (starts_solid && !binary_size_matches) {
    in.clear();
    in.seekg(0);
    LineReader r(in, path, 0);
    std::vector<std::string> t;
    std::vector<int64_t> tri;
    int64_t facet = 0;
    while (r.next(t)) {
      if (t[0] == "vertex") {
        if (t.size() < 4) throw InputError(path + ": " + r.where() + ": 'vertex' needs 3 coordinates");
        tri.push_back(weld.add(r.number(t[1]), r.number(t[2]), r.number(t[3]), r.where()));
      } else if (t[0] == "endfacet") {
        if (tri.size() != 3)
          throw InputError(path + ": " + r.where() + ": facet " + std::to_string(facet) + " has " +
                           std::to_string(tri.size()) + " vertices; expected 3");
        b.polygon(tri, r.where());
        tri.clear();
        ++facet;
      }
    }
    if (!tri.empty()) throw InputError(path + ": truncated ASCII STL: last facet has no 'endfacet'");
    return b.finish(factor);
  }
  if (size < 84) throw InputError(path + ": truncated binary STL: " + std::to_string(size) +
                                  " bytes, shorter than the 84-byte header");
  if (!binary_size_matches)
    throw InputError(path + ": truncated binary STL: header declares " + std::to_string(count) +
                     " triangles (" + std::to_string(84 + 50 * static_cast<int64_t>(count)) + " bytes) but the file has " +
                     std::to_string(size) + " bytes");
  std::vector<int64_t> tri(3);
  for (uint32_t f = 0; f < count; ++f) {
    unsigned char rec[50];
    in.read(reinterpret_cast<char*>(rec), 50);
    for (int v = 0; v < 3; ++v) {
      float c[3];
      for (int k = 0; k < 3; ++k) {
        uint32_t u;
        std::memcpy(&u, rec + 12 + 12 * v + 4 * k, 4);
        if (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
        std::memcpy(&c[k], &u, 4);
      }
      tri[static_cast<size_t>(v)] = weld.add(c[0], c[1], c[2], "triangle " + std::to_string(f));
    }
    b.polygon(tri, "triangle " + std::to_string(f));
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
