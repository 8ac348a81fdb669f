#include "mesh_readers.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <map>

namespace fieldsense::geometry::detail {

namespace {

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

}  // namespace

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
  // A list length or vertex index as an integer: ASCII data may hold any
  // number there, and one beyond int64's range may not be converted.
  auto as_integer = [&](double v, const std::string& what, const std::string& element, int64_t index) -> int64_t {
    if (!(std::isfinite(v) && std::abs(v) < 9.0e18))
      throw InputError(path + ": PLY " + element + " " + std::to_string(index) + ": " + what + " " + std::to_string(v) +
                       " is not an integer in range");
    return static_cast<int64_t>(v);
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
          if (nd < 0) throw InputError(path + ": PLY " + e.name + " " + std::to_string(i) + ": negative list length");
          const int64_t n = as_integer(nd, "list length", e.name, i);
          if (static_cast<int>(p) == ilist) idx.clear();
          for (int64_t k = 0; k < n; ++k) {
            const double v = next_value(prop.type, e.name, i);
            if (static_cast<int>(p) == ilist) idx.push_back(as_integer(v, "vertex index", e.name, i));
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

}  // namespace fieldsense::geometry::detail
