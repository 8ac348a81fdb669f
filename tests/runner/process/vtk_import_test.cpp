// References: a known field written here in every VTK XML encoding the
// importer reads (ascii; inline base64 with a UInt32 header; raw appended,
// zlib-compressed in two blocks, UInt64 header, split over a .pvtu's two
// pieces; base64 appended, big-endian Float64), by an encoder written from
// the format's description — read back through the table reader, values and
// activation times must be exactly what was written.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "fieldsense/error.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/runner/process/vtk_import.h"

namespace fieldsense::runner::process {
namespace {

namespace fs = std::filesystem;

// 8 corners of a 10 × 20 × 30 mm box, in mm.
const double kCorners[8][3] = {{0, 0, 0}, {10, 0, 0}, {0, 20, 0}, {10, 20, 0}, {0, 0, 30}, {10, 0, 30}, {0, 20, 30}, {10, 20, 30}};
double field(const double* p_mm, double t) { return 300 + 1000 * p_mm[0] * 1e-3 + 2000 * p_mm[1] * 1e-3 + 3000 * p_mm[2] * 1e-3 + 10 * t; }

std::string b64(const std::string& bytes) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t w = static_cast<uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) w |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) w |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 2]));
    out += a[(w >> 18) & 63];
    out += a[(w >> 12) & 63];
    out += i + 1 < bytes.size() ? a[(w >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? a[w & 63] : '=';
  }
  return out;
}

template <class T>
std::string bytes_of(const std::vector<T>& v, bool big = false) {
  std::string s(v.size() * sizeof(T), '\0');
  std::memcpy(s.data(), v.data(), s.size());
  if (big)
    for (size_t i = 0; i < v.size(); ++i) std::reverse(s.begin() + static_cast<long>(i * sizeof(T)), s.begin() + static_cast<long>((i + 1) * sizeof(T)));
  return s;
}

template <class H>
std::string header(H v, bool big = false) { return bytes_of(std::vector<H>{v}, big); }

// zlib blocks of `block` bytes: the block table (UInt64) and the data.
std::pair<std::string, std::string> compress_blocks(const std::string& raw, size_t block) {
  std::vector<uint64_t> sizes;
  std::string data;
  for (size_t at = 0; at < raw.size(); at += block) {
    const size_t n = std::min(block, raw.size() - at);
    uLongf cap = compressBound(static_cast<uLong>(n));
    std::string c(cap, '\0');
    compress2(reinterpret_cast<Bytef*>(c.data()), &cap, reinterpret_cast<const Bytef*>(raw.data() + at), static_cast<uLong>(n), 6);
    c.resize(cap);
    data += c;
    sizes.push_back(cap);
  }
  const uint64_t last = raw.size() % block;
  std::vector<uint64_t> h = {sizes.size(), block, last};
  h.insert(h.end(), sizes.begin(), sizes.end());
  return {bytes_of(h), data};
}

std::vector<double> xyz(const std::vector<int>& ids) {
  std::vector<double> v;
  for (int i : ids) v.insert(v.end(), kCorners[i], kCorners[i] + 3);
  return v;
}
template <class T>
std::vector<T> temps(const std::vector<int>& ids, double t) {
  std::vector<T> v;
  for (int i : ids) v.push_back(static_cast<T>(field(kCorners[i], t)));
  return v;
}

std::string vtu_head(const std::string& attrs, size_t np) {
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" " + attrs +
         ">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"" + std::to_string(np) + "\" NumberOfCells=\"0\">\n";
}

void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

struct Series {
  fs::path dir;
  Series() : dir(fs::temp_directory_path() / ("fs_vtk_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    // t = 0: ascii, corners 0..5 only (6 and 7 are born later).
    {
      const std::vector<int> ids = {0, 1, 2, 3, 4, 5};
      std::string s = vtu_head("byte_order=\"LittleEndian\"", ids.size()) + "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">";
      for (double v : xyz(ids)) s += std::to_string(v) + " ";
      s += "</DataArray></Points>\n<PointData><DataArray type=\"Float32\" Name=\"id\" format=\"ascii\">1 2 3 4 5 6</DataArray>"
           "<DataArray type=\"Float64\" Name=\"temperature\" format=\"ascii\">";
      char b[40];
      for (double v : temps<double>(ids, 0.0)) {
        std::snprintf(b, sizeof b, "%.17g ", v);
        s += b;
      }
      s += "</DataArray></PointData>\n</Piece></UnstructuredGrid></VTKFile>\n";
      write(dir / "f0.vtu", s);
    }
    // t = 0.5: inline base64, UInt32 header encoded apart from the data, all
    // corners in another order.
    {
      const std::vector<int> ids = {7, 6, 5, 4, 3, 2, 1, 0};
      const std::string p = bytes_of(xyz(ids)), T = bytes_of(temps<float>(ids, 0.5));
      std::string s = vtu_head("byte_order=\"LittleEndian\" header_type=\"UInt32\"", ids.size()) +
                      "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">" +
                      b64(header<uint32_t>(static_cast<uint32_t>(p.size()))) + b64(p) + "</DataArray></Points>\n" +
                      "<PointData><DataArray type=\"Float32\" Name=\"temperature\" format=\"binary\">" +
                      b64(header<uint32_t>(static_cast<uint32_t>(T.size()))) + b64(T) +
                      "</DataArray></PointData>\n</Piece></UnstructuredGrid></VTKFile>\n";
      write(dir / "f1.vtu", s);
    }
    // t = 1: a .pvtu of two pieces, raw appended, zlib in 16-byte blocks, UInt64 headers.
    {
      const std::vector<std::vector<int>> pieces = {{0, 2, 4, 6}, {1, 3, 5, 7}};
      std::string pv = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\"><PUnstructuredGrid>";
      for (size_t k = 0; k < pieces.size(); ++k) {
        const auto [hp, dp] = compress_blocks(bytes_of(xyz(pieces[k])), 16);
        const auto [hT, dT] = compress_blocks(bytes_of(temps<double>(pieces[k], 1.0)), 16);
        const std::string blob_p = hp + dp, blob_T = hT + dT;
        std::string s = vtu_head("byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"", 4) +
                        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points>\n"
                        "<PointData><DataArray type=\"Float64\" Name=\"temperature\" format=\"appended\" offset=\"" +
                        std::to_string(blob_p.size()) + "\"/></PointData>\n</Piece></UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_" +
                        blob_p + blob_T + "\n</AppendedData></VTKFile>\n";
        const std::string name = "f2_" + std::to_string(k) + ".vtu";
        write(dir / name, s);
        pv += "<Piece Source=\"" + name + "\"/>";
      }
      write(dir / "f2.pvtu", pv + "</PUnstructuredGrid></VTKFile>\n");
    }
    // t = 1.5: base64 appended, big-endian, Float64, corner 3 not finite.
    {
      const std::vector<int> ids = {0, 1, 2, 3, 4, 5, 6, 7};
      std::vector<double> T = temps<double>(ids, 1.5);
      T[3] = std::nan("");
      const std::string p = bytes_of(xyz(ids), true), t = bytes_of(T, true);
      const std::string a1 = b64(header<uint32_t>(static_cast<uint32_t>(p.size()), true)) + b64(p);
      const std::string a2 = b64(header<uint32_t>(static_cast<uint32_t>(t.size()), true)) + b64(t);
      std::string s = vtu_head("byte_order=\"BigEndian\"", ids.size()) +
                      "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points>\n"
                      "<PointData><DataArray type=\"Float64\" Name=\"temperature\" format=\"appended\" offset=\"" +
                      std::to_string(a1.size()) + "\"/></PointData>\n</Piece></UnstructuredGrid>\n<AppendedData encoding=\"base64\">\n_" + a1 +
                      a2 + "\n</AppendedData></VTKFile>\n";
      write(dir / "f3.vtu", s);
    }
    write(dir / "series.pvd",
          "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\"><Collection>\n"
          "<DataSet timestep=\"1.5\" part=\"0\" file=\"f3.vtu\"/>\n<DataSet timestep=\"0\" part=\"0\" file=\"f0.vtu\"/>\n"
          "<DataSet timestep=\"0.5\" part=\"0\" file=\"f1.vtu\"/>\n<DataSet timestep=\"1\" part=\"0\" file=\"f2.pvtu\"/>\n"
          "</Collection></VTKFile>\n");
  }
  ~Series() { fs::remove_all(dir); }
};

TEST(VtkImport, EveryEncodingReadsBackExactly) {
  const Series s;
  VtkImportOptions o;
  o.length_scale = 0.001;  // the files are in mm
  const VtkImportSummary sum = import_vtk_series((s.dir / "series.pvd").string(), (s.dir / "truth.h5").string(), o);
  EXPECT_EQ(sum.frames, 4);
  EXPECT_EQ(sum.nodes, 8);  // the same corners in every frame merge into one node each
  EXPECT_DOUBLE_EQ(sum.start_time, 0.0);
  EXPECT_DOUBLE_EQ(sum.end_time, 1.5);
  const TableGroundTruth gt((s.dir / "truth.h5").string());
  ASSERT_EQ(gt.times(), (std::vector<double>{0.0, 0.5, 1.0, 1.5}));
  EXPECT_TRUE(gt.complete());
  for (long n = 0; n < 8; ++n) {
    // Which corner is node n (nodes in metres).
    int c = -1;
    for (int k = 0; k < 8; ++k)
      if ((gt.nodes().row(n).transpose() - Eigen::Vector3d(kCorners[k][0], kCorners[k][1], kCorners[k][2]) * 1e-3).norm() < 1e-12) c = k;
    ASSERT_GE(c, 0) << "node " << n << " at " << gt.nodes().row(n);
    EXPECT_DOUBLE_EQ(gt.activation_time()[static_cast<size_t>(n)], c >= 6 ? 0.5 : 0.0) << "corner " << c;
    for (long f = 0; f < 4; ++f) {
      const float v = gt.frame(f)[static_cast<size_t>(n)];
      const double t = gt.times()[static_cast<size_t>(f)];
      if ((f == 0 && c >= 6) || (f == 3 && c == 3)) {
        EXPECT_TRUE(std::isnan(v)) << "corner " << c << " frame " << f;
      } else {
        EXPECT_EQ(v, static_cast<float>(field(kCorners[c], t))) << "corner " << c << " frame " << f;
      }
    }
  }
}

// Writers other than VTK's encode a binary blob's header and data as one
// base64 stream: read the same.
TEST(VtkImport, HeaderAndDataInOneBase64Stream) {
  const fs::path dir = fs::temp_directory_path() / ("fs_vtk_joint_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::vector<int> ids = {0, 1, 2, 3, 4, 5, 6, 7};
  const std::string p = bytes_of(xyz(ids)), T = bytes_of(temps<float>(ids, 2.0));
  write(dir / "j.vtu", vtu_head("byte_order=\"LittleEndian\"", ids.size()) +
                           "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">" +
                           b64(header<uint32_t>(static_cast<uint32_t>(p.size())) + p) + "</DataArray></Points>\n" +
                           "<PointData><DataArray type=\"Float32\" Name=\"temperature\" format=\"binary\">" +
                           b64(header<uint32_t>(static_cast<uint32_t>(T.size())) + T) +
                           "</DataArray></PointData>\n</Piece></UnstructuredGrid></VTKFile>\n");
  write(dir / "j.pvd", "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"2\" file=\"j.vtu\"/></Collection></VTKFile>");
  VtkImportOptions o;
  o.length_scale = 0.001;
  import_vtk_series((dir / "j.pvd").string(), (dir / "j.h5").string(), o);
  const TableGroundTruth gt((dir / "j.h5").string());
  ASSERT_EQ(gt.nodes().rows(), 8);
  for (long n = 0; n < 8; ++n) {
    const Eigen::Vector3d mm = gt.nodes().row(n).transpose() * 1e3;
    const double c[3] = {mm.x(), mm.y(), mm.z()};
    EXPECT_NEAR(gt.frame(0)[static_cast<size_t>(n)], static_cast<float>(field(c, 2.0)), 1e-3) << n;
  }
  fs::remove_all(dir);
}

TEST(VtkImport, ErrorsNameTheFileAndWhatIsThere) {
  const Series s;
  try {
    VtkImportOptions o;
    o.array = "T";
    import_vtk_series((s.dir / "series.pvd").string(), (s.dir / "bad.h5").string(), o);
    FAIL() << "no error for a missing array";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("f0.vtu"), std::string::npos) << m;
    EXPECT_NE(m.find("no point-data array 'T' (it has: id, temperature)"), std::string::npos) << m;
  }
  fs::remove(s.dir / "f2_1.vtu");
  try {
    import_vtk_series((s.dir / "series.pvd").string(), (s.dir / "bad.h5").string());
    FAIL() << "no error for a missing piece";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("f2_1.vtu: cannot open (referenced from"), std::string::npos) << m;
    EXPECT_NE(m.find("f2.pvtu"), std::string::npos) << m;
  }
}

// A .pvd whose time steps are not numbers, that lists one file twice at a
// time, whose DataSets disagree at a shared point, or a merge tolerance
// near the series' size: refused, naming the DataSet and the values.
TEST(VtkImport, AmbiguousSeriesAreRefused) {
  const Series s;
  const auto refused = [&](const std::string& pvd, const std::string& fragment, VtkImportOptions o = {}) {
    write(s.dir / "x.pvd", "<VTKFile type=\"Collection\"><Collection>" + pvd + "</Collection></VTKFile>");
    try {
      import_vtk_series((s.dir / "x.pvd").string(), (s.dir / "x.h5").string(), o);
      ADD_FAILURE() << pvd << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  refused("<DataSet timestep=\"abc\" file=\"f0.vtu\"/>", "DataSet 0 (f0.vtu): timestep = 'abc': expected a finite number of seconds");
  refused("<DataSet timestep=\"0\" file=\"f0.vtu\"/><DataSet timestep=\"nan\" file=\"f1.vtu\"/>", "DataSet 1 (f1.vtu): timestep = 'nan'");
  refused("<DataSet timestep=\"0\" file=\"f0.vtu\"/><DataSet timestep=\"0\" file=\"f0.vtu\"/>",
          "DataSet 1 lists f0.vtu at timestep 0 a second time");
  // f0 and f1 hold the same corners with other temperatures.
  refused("<DataSet timestep=\"0\" file=\"f0.vtu\"/><DataSet timestep=\"0\" file=\"f1.vtu\"/>", "they overlap and disagree");
  VtkImportOptions wide;
  wide.merge_tolerance = 1e9;
  refused("<DataSet timestep=\"0\" file=\"f0.vtu\"/>", "merge tolerance (--merge-tolerance) 1e+09 m is more than 1 % of the series' extent", wide);
  EXPECT_FALSE(fs::exists(s.dir / "x.h5"));
}

}  // namespace
}  // namespace fieldsense::runner::process
