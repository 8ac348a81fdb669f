#include "fieldsense/runner/io/vtk_writer.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fieldsense/error.h"

namespace fieldsense::runner {

int VtkPolyData::add_mesh(const geometry::TriangleMesh& mesh) {
  const auto offset = static_cast<int>(points.rows());
  geometry::Vertices p(points.rows() + mesh.V.rows(), 3);
  p << points, mesh.V;
  points = std::move(p);
  geometry::Faces t(triangles.rows() + mesh.F.rows(), 3);
  t << triangles, (mesh.F.array() + offset).matrix();
  triangles = std::move(t);
  return offset;
}

int VtkPolyData::add_points(const geometry::Vertices& q) {
  const auto offset = static_cast<int>(points.rows());
  geometry::Vertices p(points.rows() + q.rows(), 3);
  p << points, q;
  points = std::move(p);
  for (int i = 0; i < q.rows(); ++i) verts.push_back(offset + i);
  return offset;
}

namespace {

// Accumulates the appended-data blob and the XML that refers into it.
class Appended {
 public:
  template <typename T>
  std::string array(const std::string& attrs, const std::vector<T>& data, const char* type, int components) {
    std::ostringstream x;
    x << "<DataArray type=\"" << type << "\" " << attrs << " NumberOfComponents=\"" << components
      << "\" format=\"appended\" offset=\"" << blob_.size() << "\"/>\n";
    const uint64_t bytes = data.size() * sizeof(T);
    append(&bytes, sizeof bytes);
    if (bytes) append(data.data(), bytes);
    return x.str();
  }
  const std::string& blob() const { return blob_; }

 private:
  void append(const void* p, size_t n) { blob_.append(static_cast<const char*>(p), n); }
  std::string blob_;
};

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

void write_atomically(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot open for writing");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    if (!out) throw InputError(path + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

void write_vtp(const std::string& path, const VtkPolyData& d) {
  const auto n = static_cast<size_t>(d.points.rows());
  for (const VtkArray& a : d.point_data)
    if (a.values.size() != n * static_cast<size_t>(a.components))
      throw InputError(path + ": point array '" + a.name + "' has " + std::to_string(a.values.size()) +
                       " values; expected " + std::to_string(n) + " points × " + std::to_string(a.components));
  static_assert(sizeof(double) == 8);
  Appended blob;
  std::ostringstream x;
  x << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    << "<PolyData>\n<Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << d.verts.size() << "\" NumberOfLines=\""
    << d.lines.size() << "\" NumberOfStrips=\"0\" NumberOfPolys=\"" << d.triangles.rows() << "\">\n";
  x << "<PointData>\n";
  for (const VtkArray& a : d.point_data) {
    if (a.integer) {
      std::vector<int32_t> v(a.values.begin(), a.values.end());
      x << blob.array("Name=\"" + xml_escape(a.name) + "\"", v, "Int32", a.components);
    } else {
      x << blob.array("Name=\"" + xml_escape(a.name) + "\"", a.values, "Float64", a.components);
    }
  }
  x << "</PointData>\n<Points>\n";
  std::vector<double> xyz(n * 3);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) xyz[3 * i + static_cast<size_t>(c)] = d.points(static_cast<Eigen::Index>(i), c);
  x << blob.array("Name=\"Points\"", xyz, "Float64", 3) << "</Points>\n";
  auto cells = [&](const char* tag, const std::vector<int64_t>& conn, const std::vector<int64_t>& offs) {
    x << "<" << tag << ">\n"
      << blob.array("Name=\"connectivity\"", conn, "Int64", 1) << blob.array("Name=\"offsets\"", offs, "Int64", 1)
      << "</" << tag << ">\n";
  };
  {
    std::vector<int64_t> conn(d.verts.begin(), d.verts.end()), offs(d.verts.size());
    for (size_t i = 0; i < offs.size(); ++i) offs[i] = static_cast<int64_t>(i + 1);
    cells("Verts", conn, offs);
  }
  {
    std::vector<int64_t> conn, offs;
    for (const auto& l : d.lines) {
      conn.push_back(l[0]);
      conn.push_back(l[1]);
      offs.push_back(static_cast<int64_t>(conn.size()));
    }
    cells("Lines", conn, offs);
  }
  {
    std::vector<int64_t> conn, offs;
    for (int f = 0; f < d.triangles.rows(); ++f) {
      for (int c = 0; c < 3; ++c) conn.push_back(d.triangles(f, c));
      offs.push_back(static_cast<int64_t>(conn.size()));
    }
    cells("Polys", conn, offs);
  }
  for (int i : d.verts)
    if (i < 0 || static_cast<size_t>(i) >= n) throw InputError(path + ": vertex cell refers to point " + std::to_string(i));
  x << "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  std::string content = x.str();
  content += blob.blob();
  content += "\n</AppendedData>\n</VTKFile>\n";
  write_atomically(path, content);
}

void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& steps) {
  std::ostringstream x;
  x.precision(17);
  x << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n";
  for (const auto& [t, f] : steps)
    x << "<DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << xml_escape(f) << "\"/>\n";
  x << "</Collection>\n</VTKFile>\n";
  write_atomically(path, x.str());
}

}  // namespace fieldsense::runner
