// Reference: the VTK XML format description (appended raw data, UInt64
// block headers, byte offsets from the '_' marker): the test decodes the
// file independently of the writer's code path and compares with the input.
#include "fieldsense/runner/io/vtk_writer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "fieldsense/error.h"

namespace fieldsense::runner {
namespace {

struct Decoded {
  std::string xml;
  std::string blob;
};

Decoded read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  const std::string all = s.str();
  const auto mark = all.find("<AppendedData encoding=\"raw\">");
  const auto us = all.find('_', mark);
  return {all.substr(0, mark), all.substr(us + 1)};
}

template <typename T>
std::vector<T> block(const Decoded& d, const std::string& name) {
  const std::regex re("Name=\"" + name + "\"[^>]*offset=\"([0-9]+)\"");
  std::smatch m;
  EXPECT_TRUE(std::regex_search(d.xml, m, re)) << name;
  const size_t off = std::stoull(m[1]);
  uint64_t bytes = 0;
  std::memcpy(&bytes, d.blob.data() + off, 8);
  std::vector<T> v(bytes / sizeof(T));
  std::memcpy(v.data(), d.blob.data() + off + 8, bytes);
  return v;
}

TEST(VtkWriter, PolyDataDecodesToTheInput) {
  VtkPolyData d;
  geometry::TriangleMesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  d.add_mesh(m);
  geometry::Vertices p(2, 3);
  p << 0.5, 0.5, 1, 0.25, 0.25, 2;
  EXPECT_EQ(d.add_points(p), 3);
  d.lines.push_back({3, 4});
  d.point_data.push_back({"temperature", 1, false, {300, 301, 302, 1700.5, 1600.25}});
  d.point_data.push_back({"kind", 1, true, {0, 0, 0, 1, 2}});
  const std::string path = (std::filesystem::temp_directory_path() / "fs_vtk_test.vtp").string();
  write_vtp(path, d);
  const Decoded f = read(path);
  EXPECT_NE(f.xml.find("NumberOfPoints=\"5\" NumberOfVerts=\"2\" NumberOfLines=\"1\" NumberOfStrips=\"0\" NumberOfPolys=\"1\""),
            std::string::npos);
  const auto pts = block<double>(f, "Points");
  ASSERT_EQ(pts.size(), 15u);
  EXPECT_EQ(pts[9], 0.5);
  EXPECT_EQ(pts[14], 2.0);
  EXPECT_EQ(block<double>(f, "temperature"), (std::vector<double>{300, 301, 302, 1700.5, 1600.25}));
  EXPECT_EQ(block<int32_t>(f, "kind"), (std::vector<int32_t>{0, 0, 0, 1, 2}));
  // Cell arrays appear Verts, Lines, Polys in that order: the last
  // connectivity/offsets pair is the triangle.
  EXPECT_NE(f.xml.find("<Polys>"), std::string::npos);
  d.point_data.push_back({"short", 1, false, {1.0}});
  EXPECT_THROW(write_vtp(path, d), InputError);
  std::filesystem::remove(path);
}

TEST(VtkWriter, PvdListsTheSteps) {
  const std::string path = (std::filesystem::temp_directory_path() / "fs_vtk_test.pvd").string();
  write_pvd(path, {{0.0, "a.vtp"}, {6.15, "b.vtp"}});
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_NE(s.str().find("timestep=\"6.1500000000000004\" group=\"\" part=\"0\" file=\"b.vtp\""), std::string::npos) << s.str();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace fieldsense::runner
