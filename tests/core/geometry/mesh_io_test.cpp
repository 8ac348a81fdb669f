// References: the bunny's published counts (1,839 vertices, 3,674 faces,
// data/bunny.obj), exact round trips through each writer, and hand-written
// files in every format variant; every bad-input case checks its message.
#include "fieldsense/geometry/mesh_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "fieldsense/error.h"
#include "test_meshes.h"

namespace fieldsense::geometry {
namespace {

namespace fs = std::filesystem;

class MeshIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("fieldsense_mesh_io_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& content = "", bool write = true) {
    const std::string p = (dir_ / name).string();
    if (write) {
      std::ofstream out(p, std::ios::binary);
      out << content;
    }
    return p;
  }
  fs::path dir_;
};

// Expects read_mesh to throw an InputError whose message contains every fragment.
void expect_error(const std::string& path, std::initializer_list<std::string> fragments) {
  try {
    read_mesh(path);
    FAIL() << "no error for " << path;
  } catch (const InputError& e) {
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what() << " lacks '" << f << "'";
  }
}

const char* kTetraOff =
    "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

TEST_F(MeshIo, BunnyHasPublishedCountsAndIsClosed) {
  const MeshReadResult r = read_mesh(testing::bunny_path());
  EXPECT_EQ(r.mesh.num_vertices(), 1839);
  EXPECT_EQ(r.mesh.num_faces(), 3674);
  EXPECT_TRUE(r.report.topology.closed());
  EXPECT_TRUE(r.report.warnings.empty());
  EXPECT_GT(signed_volume(r.mesh), 0);  // outward orientation
}

TEST_F(MeshIo, UnitsAndScaleConvertToMetres) {
  const std::string p = file("t.off", kTetraOff);
  MeshReadOptions o;
  o.units = "mm";
  o.scale = 2.0;
  const MeshReadResult r = read_mesh(p, o);
  EXPECT_DOUBLE_EQ(r.mesh.V(1, 0), 2e-3);
  EXPECT_NEAR(signed_volume(r.mesh), std::pow(2e-3, 3) / 6, 1e-24);
  o.units = "furlong";
  EXPECT_THROW(read_mesh(p, o), InputError);
  o.units = "m";
  o.scale = -1;
  EXPECT_THROW(read_mesh(p, o), InputError);
}

TEST_F(MeshIo, RoundTripsThroughObjOffPly) {
  const TriangleMesh bunny = read_mesh(testing::bunny_path()).mesh;
  for (const char* ext : {".obj", ".off", ".ply"}) {
    const std::string p = file(std::string("b") + ext, "", false);
    write_mesh(p, bunny);
    const TriangleMesh back = read_mesh(p).mesh;
    // OFF (strtod) and binary PLY are exact; tinyobjloader's own number
    // parser is not correctly rounded (a few ulp).
    const double tol = std::string(ext) == ".obj" ? 1e-14 * bunny.V.cwiseAbs().maxCoeff() : 0.0;
    EXPECT_LE((back.V - bunny.V).cwiseAbs().maxCoeff(), tol) << ext;
    EXPECT_TRUE(back.F == bunny.F) << ext;
  }
}

TEST_F(MeshIo, StlRoundTripWeldsVerticesAtFloatPrecision) {
  const TriangleMesh bunny = read_mesh(testing::bunny_path()).mesh;
  const std::string p = file("b.stl", "", false);
  write_mesh(p, bunny);
  const MeshReadResult back = read_mesh(p);
  EXPECT_EQ(back.mesh.num_vertices(), bunny.num_vertices());  // welding restores sharing
  EXPECT_EQ(back.mesh.num_faces(), bunny.num_faces());
  EXPECT_TRUE(back.report.topology.closed());
  EXPECT_NEAR(signed_volume(back.mesh), signed_volume(bunny), 1e-6 * signed_volume(bunny));
}

TEST_F(MeshIo, AsciiStlAndPolygonTriangulation) {
  const std::string stl = file("t.stl",
                               "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\n"
                               "endloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                               "vertex 0 0 1\nendloop\nendfacet\nendsolid t\n");
  const MeshReadResult r = read_mesh(stl);
  EXPECT_EQ(r.mesh.num_vertices(), 4);
  EXPECT_EQ(r.mesh.num_faces(), 2);
  EXPECT_FALSE(r.report.topology.closed());
  ASSERT_EQ(r.report.warnings.size(), 1u);
  EXPECT_NE(r.report.warnings[0].find("not closed"), std::string::npos);

  const std::string quad = file("q.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  const MeshReadResult q = read_mesh(quad);
  EXPECT_EQ(q.mesh.num_faces(), 2);
  EXPECT_EQ(q.report.polygons_triangulated, 1);
  EXPECT_NEAR(surface_area(q.mesh), 1.0, 1e-15);
}

TEST_F(MeshIo, PlyAsciiAndBigEndianMatchTheSameTetrahedron) {
  const TriangleMesh ref = read_mesh(file("t.off", kTetraOff)).mesh;
  const std::string ascii = file("a.ply",
                                 "ply\nformat ascii 1.0\ncomment hand-written\nelement vertex 4\nproperty float x\n"
                                 "property float y\nproperty float z\nproperty uchar red\nelement face 4\n"
                                 "property list uchar int vertex_indices\nend_header\n0 0 0 255\n1 0 0 0\n0 1 0 0\n"
                                 "0 0 1 0\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const TriangleMesh a = read_mesh(ascii).mesh;
  EXPECT_TRUE(a.V == ref.V);
  EXPECT_TRUE(a.F == ref.F);
  // Big endian: doubles and ushort-counted uint lists.
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
                   "property double z\nelement face 4\nproperty list ushort uint vertex_indices\nend_header\n";
  auto put = [&be](const void* p, size_t n) {
    const auto* c = static_cast<const char*>(p);
    for (size_t k = 0; k < n; ++k) be.push_back(c[n - 1 - k]);  // little → big (x86)
  };
  for (int v = 0; v < 4; ++v)
    for (int c = 0; c < 3; ++c) put(&ref.V(v, c), 8);
  for (int f = 0; f < 4; ++f) {
    const uint16_t three = 3;
    put(&three, 2);
    for (int c = 0; c < 3; ++c) {
      const auto i = static_cast<uint32_t>(ref.F(f, c));
      put(&i, 4);
    }
  }
  const TriangleMesh b = read_mesh(file("b.ply", be)).mesh;
  EXPECT_TRUE(b.V == ref.V);
  EXPECT_TRUE(b.F == ref.F);
}

TEST_F(MeshIo, DegenerateTrianglesAreDroppedAndCounted) {
  const MeshReadResult r = read_mesh(
      file("d.off", "OFF\n5 6 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n2 0 0\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 1 4\n"
                    "3 1 1 2\n"));
  EXPECT_EQ(r.report.degenerate_faces_dropped, 2);
  EXPECT_EQ(r.mesh.num_faces(), 4);
  ASSERT_FALSE(r.report.warnings.empty());
  EXPECT_NE(r.report.warnings[0].find("dropped 2 degenerate"), std::string::npos) << r.report.warnings[0];
}

TEST_F(MeshIo, BadInputNamesFileAndElement) {
  expect_error((dir_ / "missing.obj").string(), {"missing.obj", "no such file"});
  expect_error(file("x.xyz", "1 2 3"), {"x.xyz", "unknown mesh extension '.xyz'"});
  expect_error(file("empty.off", "OFF\n0 0 0\n"), {"empty.off", "empty mesh"});
  expect_error(file("e.obj", "# nothing\n"), {"e.obj", "empty mesh"});
  expect_error(file("nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"),
               {"nan.off", "line 4", "vertex 1", "non-finite"});
  expect_error(file("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n"), {"nan.obj", "line 3", "vertex 2", "non-finite"});
  expect_error(file("inf.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                               "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                               "0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n"),
               {"inf.ply", "vertex 1", "non-finite"});
  expect_error(file("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
               {"range.off", "line 6", "face 0", "vertex 7", "out of range [0, 3)"});
  expect_error(file("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), {"range.obj", "face 0", "vertex 8", "out of range"});
  expect_error(file("range.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
               {"range.ply", "face 0", "vertex 3", "out of range"});
  expect_error(file("trunc.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n"), {"trunc.off", "truncated", "4 vertices"});
  // Counts at and beyond int64's end (found by fuzz_mesh: n + 1 overflowed).
  expect_error(file("big.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n9223372036854775807 0 1 2\n"),
               {"big.off", "line 6", "face 0 declares 9223372036854775807 vertices but lists 3"});
  expect_error(file("huge.off", "OFF\n3 42222222222222222222222 0\n"), {"huge.off", "line 2", "'42222222222222222222222' is out of range"});
  // An ASCII index or list length beyond int64's range (found by fuzz_mesh: the conversion was undefined).
  const std::string ascii_head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n";
  expect_error(file("bigindex.ply", ascii_head + "3 0 1 888888888888888888888888888\n"), {"bigindex.ply", "face 0", "vertex index", "not an integer in range"});
  expect_error(file("biglist.ply", ascii_head + "1e30 0 1 2\n"), {"biglist.ply", "face 0", "list length", "not an integer in range"});
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  ply += std::string(20, '\0');  // 3 vertices need 36 bytes
  expect_error(file("trunc.ply", ply), {"trunc.ply", "truncated binary PLY", "vertex 1"});
  std::string stl(80, ' ');
  const uint32_t n = 10;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  stl += std::string(120, '\0');  // 10 triangles need 500 bytes
  expect_error(file("trunc.stl", stl), {"trunc.stl", "truncated binary STL", "10 triangles", "584 bytes", "204 bytes"});
  expect_error(file("bad.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"),
               {"bad.ply", "no 'end_header'"});
}

TEST_F(MeshIo, OpenMeshLoadsWithWarningButClosedOperationsRefuseIt) {
  TriangleMesh open = testing::box_mesh(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  open.F.conservativeResize(10, 3);  // remove the x = hi face
  const std::string p = file("open.obj", "", false);
  write_mesh(p, open);
  const MeshReadResult r = read_mesh(p);
  EXPECT_EQ(r.report.topology.boundary_edges, 4);
  ASSERT_EQ(r.report.warnings.size(), 1u);
  try {
    require_closed(r.mesh, p, "an inside test");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("4 boundary edges"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("open.obj"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fieldsense::geometry
