#include "mesh_readers.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <map>

namespace fieldsense::geometry::detail {

namespace {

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

}  // namespace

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

}  // namespace fieldsense::geometry::detail
