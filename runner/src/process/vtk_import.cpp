// VTK XML time series → ground-truth table (docs/ground_truth.md, "Tables
// from elsewhere"). The XML structure is read with pugixml; the binary
// blobs (base64 or raw appended, optionally zlib-compressed in blocks) are
// decoded here following the VTK XML file format: a UInt32/UInt64 header
// before every blob (the byte count, or for compressed data the block table
// #blocks, block size, last block size, compressed sizes), base64-encoded
// separately from the data that follows it.
#include "fieldsense/runner/process/vtk_import.h"

#include <zlib.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <cstdlib>
#include <cstdio>
#include <pugixml.hpp>
#include <sstream>
#include <unordered_map>

#include "fieldsense/error.h"
#include "fieldsense/runner/process/ground_truth.h"

namespace fieldsense::runner::process {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& p, const std::string& referenced_from) {
  std::ifstream in(p, std::ios::binary);
  if (!in)
    throw InputError(p.string() + ": cannot open" + (referenced_from.empty() ? "" : " (referenced from " + referenced_from + ")"));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int b64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Decodes `chars` base64 characters (a multiple of 4) from s at pos.
std::string b64_decode(const std::string& s, size_t pos, size_t chars, const std::string& where) {
  if (pos > s.size() || chars > s.size() - pos) throw InputError(where + ": base64 data ends early");
  std::string out;
  out.reserve(chars / 4 * 3);
  for (size_t i = pos; i + 4 <= pos + chars; i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s[i + static_cast<size_t>(k)];
      if (c == '=') {
        v[k] = 0;
        ++pad;
      } else if ((v[k] = b64_value(c)) < 0) {
        throw InputError(where + ": invalid base64 character '" + std::string(1, c) + "'");
      }
    }
    const uint32_t w = (static_cast<uint32_t>(v[0]) << 18) | (static_cast<uint32_t>(v[1]) << 12) | (static_cast<uint32_t>(v[2]) << 6) |
                       static_cast<uint32_t>(v[3]);
    out.push_back(static_cast<char>((w >> 16) & 0xff));
    if (pad < 2) out.push_back(static_cast<char>((w >> 8) & 0xff));
    if (pad < 1) out.push_back(static_cast<char>(w & 0xff));
  }
  return out;
}

size_t b64_chars(size_t bytes) { return (bytes + 2) / 3 * 4; }

// The next n bytes of a separately base64-encoded unit starting at pos.
std::string take_base64(const std::string& text, size_t& pos, size_t n, const std::string& where) {
  if (n > text.size()) throw InputError(where + ": base64 data ends early (" + std::to_string(n) + " bytes declared)");
  const size_t chars = b64_chars(n);
  std::string out = b64_decode(text, pos, chars, where);
  pos += chars;
  out.resize(std::min(out.size(), n));
  return out;
}

// The next n bytes of plain bytes starting at pos.
std::string take_bytes(const std::string& bytes, size_t& pos, size_t n, const std::string& where) {
  if (pos > bytes.size() || n > bytes.size() - pos)
    throw InputError(where + ": binary data ends early (" + std::to_string(n) + " bytes declared at offset " + std::to_string(pos) + ")");
  std::string out = bytes.substr(pos, n);
  pos += n;
  return out;
}

// The encoding facts of one .vtu file.
struct Format {
  bool big_endian = false, compressed = false;
  int header_bytes = 4;  // UInt32 or UInt64
  std::string file;
};

uint64_t read_uint(const char* p, int bytes, bool big) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) {
    const uint64_t b = static_cast<unsigned char>(p[big ? i : bytes - 1 - i]);
    v = (v << 8) | b;
  }
  return v;
}

// A blob from a byte source: `take(n)` returns the next n decoded bytes.
// Handles the header (plain or compressed block table) and the blocks.
template <class Take>
std::string read_blob(const Format& f, Take take, const std::string& where) {
  const int w = f.header_bytes;
  if (!f.compressed) {
    const std::string h = take(static_cast<size_t>(w));
    return take(static_cast<size_t>(read_uint(h.data(), w, f.big_endian)));
  }
  const std::string h0 = take(static_cast<size_t>(3 * w));  // #blocks, block size, last block size
  const uint64_t nb = read_uint(h0.data(), w, f.big_endian), bs = read_uint(h0.data() + w, w, f.big_endian),
                 last = read_uint(h0.data() + 2 * w, w, f.big_endian);
  if (nb > (uint64_t{1} << 40)) throw InputError(where + ": " + std::to_string(nb) + " zlib blocks declared");
  const std::string hc = take(static_cast<size_t>(nb) * static_cast<size_t>(w));  // throws when the data is shorter
  std::string out;
  std::vector<uint64_t> cs(nb);
  uint64_t total = 0;
  for (uint64_t b = 0; b < nb; ++b) {
    cs[b] = read_uint(hc.data() + b * static_cast<uint64_t>(w), w, f.big_endian);
    const uint64_t usize = (b + 1 == nb && last != 0) ? last : bs;
    // zlib expands at most 1032:1: a larger claim is a damaged header, not
    // a reason to allocate it.
    if (cs[b] > (uint64_t{1} << 40) || usize > 1032 * cs[b] + 64)
      throw InputError(where + ": zlib block " + std::to_string(b) + " claims " + std::to_string(usize) + " bytes from " +
                       std::to_string(cs[b]) + " compressed (a damaged header?)");
    total += cs[b];
  }
  const std::string data = take(static_cast<size_t>(total));
  size_t at = 0;
  for (uint64_t b = 0; b < nb; ++b) {
    const uLongf usize = static_cast<uLongf>((b + 1 == nb && last != 0) ? last : bs);
    std::string block(usize, '\0');
    uLongf got = usize;
    if (::uncompress(reinterpret_cast<Bytef*>(block.data()), &got, reinterpret_cast<const Bytef*>(data.data() + at),
                     static_cast<uLong>(cs[b])) != Z_OK || got != usize)
      throw InputError(where + ": zlib block " + std::to_string(b) + " does not decompress to " + std::to_string(usize) + " bytes");
    out += block;
    at += cs[b];
  }
  return out;
}

// A DataArray's values as doubles: ascii, inline binary (base64) or appended.
std::vector<double> read_array(const pugi::xml_node& a, const Format& f, const std::string& appended, bool appended_base64,
                               const std::string& where) {
  const std::string type = a.attribute("type").as_string();
  const std::string format = a.attribute("format").as_string("ascii");
  static const std::map<std::string, int> sizes = {{"Float32", 4}, {"Float64", 8}, {"Int8", 1},   {"UInt8", 1},  {"Int16", 2},
                                                   {"UInt16", 2},  {"Int32", 4},   {"UInt32", 4}, {"Int64", 8},  {"UInt64", 8}};
  const auto sz = sizes.find(type);
  if (sz == sizes.end())
    throw InputError(where + ": DataArray type '" + type + "' (expected Float32, Float64 or an Int/UInt type)");
  std::vector<double> v;
  if (format == "ascii") {
    std::istringstream in(a.child_value());
    double x;
    while (in >> x) v.push_back(x);
    return v;
  }
  std::string bytes;
  if (format == "binary") {
    std::string text;
    for (char c : std::string(a.child_value()))
      if (!std::isspace(static_cast<unsigned char>(c))) text.push_back(c);
    size_t pos = 0;
    // VTK's writers base64-encode the header and the data separately; some
    // others encode both as one stream. Separate encoding shows as '=' where
    // the header ends when its length is not a multiple of 3 bytes.
    const size_t w = static_cast<size_t>(f.header_bytes);
    const bool joint = w % 3 != 0 && text.size() >= b64_chars(w) && text[b64_chars(w) - 1] != '=';
    std::string whole;
    if (joint) whole = b64_decode(text, 0, text.size() / 4 * 4, where);
    bytes = read_blob(f, [&](size_t n) { return joint ? take_bytes(whole, pos, n, where) : take_base64(text, pos, n, where); }, where);
  } else if (format == "appended") {
    size_t pos = static_cast<size_t>(a.attribute("offset").as_ullong());
    bytes = read_blob(f, [&](size_t n) { return appended_base64 ? take_base64(appended, pos, n, where) : take_bytes(appended, pos, n, where); },
                      where);
  } else {
    throw InputError(where + ": DataArray format '" + format + "' (expected ascii, binary or appended)");
  }
  const size_t s = static_cast<size_t>(sz->second), count = bytes.size() / s;
  v.resize(count);
  for (size_t i = 0; i < count; ++i) {
    char b[8];
    std::memcpy(b, bytes.data() + i * s, s);
    if (f.big_endian) std::reverse(b, b + s);
    if (type == "Float32") {
      float x;
      std::memcpy(&x, b, 4);
      v[i] = x;
    } else if (type == "Float64") {
      std::memcpy(&v[i], b, 8);
    } else {
      int64_t x = 0;
      uint64_t u = 0;
      std::memcpy(&u, b, s);
      const bool is_signed = type[0] == 'I';
      if (is_signed && s < 8 && (u >> (8 * s - 1)) & 1) u |= ~uint64_t{0} << (8 * s);
      std::memcpy(&x, &u, 8);
      v[i] = is_signed ? static_cast<double>(x) : static_cast<double>(u);
    }
  }
  return v;
}

struct PieceData {
  std::vector<double> xyz, value;  // 3 per point, 1 per point
};

// Every piece of a .vtu (or, through a .pvtu, of its pieces).
void read_grid(const fs::path& file, const std::string& array, const std::string& referenced_from, std::vector<PieceData>& out) {
  const std::string text = read_file(file, referenced_from);
  const std::string where0 = file.string();
  std::string xml = text, appended;
  bool appended_base64 = false;
  const size_t ad = text.find("<AppendedData");
  if (ad != std::string::npos) {
    const size_t tag_end = text.find('>', ad);
    const size_t us = text.find('_', tag_end);
    const size_t close = text.rfind("</AppendedData>");
    if (tag_end == std::string::npos || us == std::string::npos || close == std::string::npos || close < us)
      throw InputError(where0 + ": malformed <AppendedData> section");
    appended = text.substr(us + 1, close - us - 1);
    const std::string tag = text.substr(ad, tag_end - ad);
    appended_base64 = tag.find("base64") != std::string::npos;
    if (appended_base64) appended.erase(std::remove_if(appended.begin(), appended.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); }), appended.end());
    xml = text.substr(0, tag_end + 1) + "</AppendedData></VTKFile>";
  }
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_buffer(xml.data(), xml.size());
  if (!r) throw InputError(where0 + ": not valid XML (" + std::string(r.description()) + " at byte " + std::to_string(r.offset) + ")");
  const pugi::xml_node root = doc.child("VTKFile");
  if (!root) throw InputError(where0 + ": no <VTKFile> element");
  const std::string type = root.attribute("type").as_string();
  if (type == "PUnstructuredGrid") {
    for (const pugi::xml_node p : root.child("PUnstructuredGrid").children("Piece"))
      read_grid(file.parent_path() / p.attribute("Source").as_string(), array, file.string(), out);
    return;
  }
  if (type != "UnstructuredGrid")
    throw InputError(where0 + ": VTKFile type '" + type + "' (expected UnstructuredGrid or PUnstructuredGrid)");
  Format f;
  f.file = where0;
  f.big_endian = std::string(root.attribute("byte_order").as_string("LittleEndian")) == "BigEndian";
  const std::string ht = root.attribute("header_type").as_string("UInt32");
  if (ht != "UInt32" && ht != "UInt64") throw InputError(where0 + ": header_type '" + ht + "' (expected UInt32 or UInt64)");
  f.header_bytes = ht == "UInt64" ? 8 : 4;
  const std::string comp = root.attribute("compressor").as_string();
  if (!comp.empty() && comp != "vtkZLibDataCompressor")
    throw InputError(where0 + ": compressor '" + comp + "' (only vtkZLibDataCompressor is supported)");
  f.compressed = !comp.empty();
  int piece_no = 0;
  for (const pugi::xml_node piece : root.child("UnstructuredGrid").children("Piece")) {
    const std::string where = where0 + " piece " + std::to_string(piece_no++);
    const long np = piece.attribute("NumberOfPoints").as_llong(-1);
    if (np < 0) throw InputError(where + ": no NumberOfPoints");
    if (np > (1L << 40)) throw InputError(where + ": NumberOfPoints = " + std::to_string(np) + " (more than 2^40)");
    PieceData d;
    const pugi::xml_node pa = piece.child("Points").child("DataArray");
    if (!pa) throw InputError(where + ": no <Points><DataArray>");
    if (pa.attribute("NumberOfComponents") && pa.attribute("NumberOfComponents").as_int(-1) != 3)
      throw InputError(where + ": Points has NumberOfComponents = " + pa.attribute("NumberOfComponents").as_string() + ", expected 3");
    d.xyz = read_array(pa, f, appended, appended_base64, where + " Points");
    if (static_cast<long>(d.xyz.size()) != 3 * np)
      throw InputError(where + ": Points has " + std::to_string(d.xyz.size()) + " values for " + std::to_string(np) + " points × 3");
    for (size_t i = 0; i < d.xyz.size(); ++i)
      if (!std::isfinite(d.xyz[i]))
        throw InputError(where + ": point " + std::to_string(i / 3) + " has a coordinate that is not finite (" + std::to_string(d.xyz[i]) + ")");
    std::string names;
    for (const pugi::xml_node a : piece.child("PointData").children("DataArray")) {
      if (array == a.attribute("Name").as_string()) {
        d.value = read_array(a, f, appended, appended_base64, where + " PointData " + array);
        break;
      }
      names += (names.empty() ? "" : ", ") + std::string(a.attribute("Name").as_string());
    }
    if (d.value.empty() && np > 0)
      throw InputError(where + ": no point-data array '" + array + "' (it has: " + (names.empty() ? "none" : names) + ")");
    if (static_cast<long>(d.value.size()) != np)
      throw InputError(where + ": '" + array + "' has " + std::to_string(d.value.size()) + " values for " + std::to_string(np) +
                       " points (expected one component)");
    out.push_back(std::move(d));
  }
}

}  // namespace

VtkImportSummary import_vtk_series(const std::string& pvd_file, const std::string& table_file, const VtkImportOptions& o) {
  if (!(o.length_scale > 0)) throw InputError("import: length scale " + std::to_string(o.length_scale) + " (expected > 0)");
  if (!(o.merge_tolerance > 0)) throw InputError("import: merge tolerance " + std::to_string(o.merge_tolerance) + " (expected > 0)");
  const std::string text = read_file(pvd_file, "");
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_buffer(text.data(), text.size());
  if (!r) throw InputError(pvd_file + ": not valid XML (" + std::string(r.description()) + ")");
  const pugi::xml_node coll = doc.child("VTKFile").child("Collection");
  if (!coll || std::string(doc.child("VTKFile").attribute("type").as_string()) != "Collection")
    throw InputError(pvd_file + ": not a VTK collection (.pvd): expected <VTKFile type=\"Collection\"><Collection>");
  // Time steps (several parts per time: a partitioned output).
  std::map<double, std::vector<fs::path>> steps;
  int k = 0;
  for (const pugi::xml_node ds : coll.children("DataSet")) {
    const pugi::xml_attribute t = ds.attribute("timestep"), file = ds.attribute("file");
    if (!t || !file) throw InputError(pvd_file + ": DataSet " + std::to_string(k) + " lacks timestep or file");
    const std::string ts = t.as_string();
    char* end = nullptr;
    const double time = std::strtod(ts.c_str(), &end);
    if (ts.empty() || !end || *end != 0 || !std::isfinite(time))
      throw InputError(pvd_file + ": DataSet " + std::to_string(k) + " (" + file.as_string() + "): timestep = '" + ts +
                       "': expected a finite number of seconds");
    const fs::path path = fs::path(pvd_file).parent_path() / file.as_string();
    std::vector<fs::path>& at = steps[time];
    if (std::find(at.begin(), at.end(), path) != at.end())
      throw InputError(pvd_file + ": DataSet " + std::to_string(k) + " lists " + file.as_string() + " at timestep " + ts +
                       " a second time");
    at.push_back(path);
    ++k;
  }
  if (steps.empty()) throw InputError(pvd_file + ": the collection holds no DataSet");

  // Pass 1: the union of the points (merged within the tolerance) and, per
  // frame, each node's value.
  const double cell = o.merge_tolerance;
  std::unordered_map<uint64_t, std::vector<int>> buckets;  // quantized cell → nodes
  std::vector<double> xyz;
  const auto key = [](int64_t a, int64_t b, int64_t c) {
    return static_cast<uint64_t>(a) * 73856093ULL ^ static_cast<uint64_t>(b) * 19349663ULL ^ static_cast<uint64_t>(c) * 83492791ULL;
  };
  const auto node_of = [&](double x, double y, double z) {
    const int64_t a = static_cast<int64_t>(std::floor(x / cell)), b = static_cast<int64_t>(std::floor(y / cell)),
                  c = static_cast<int64_t>(std::floor(z / cell));
    for (int64_t da = -1; da <= 1; ++da)
      for (int64_t db = -1; db <= 1; ++db)
        for (int64_t dc = -1; dc <= 1; ++dc) {
          const auto it = buckets.find(key(a + da, b + db, c + dc));
          if (it == buckets.end()) continue;
          for (int n : it->second) {
            const double* p = &xyz[3 * static_cast<size_t>(n)];
            if (std::abs(p[0] - x) <= cell && std::abs(p[1] - y) <= cell && std::abs(p[2] - z) <= cell) return n;
          }
        }
    const int n = static_cast<int>(xyz.size() / 3);
    xyz.insert(xyz.end(), {x, y, z});
    buckets[key(a, b, c)].push_back(n);
    return n;
  };
  std::vector<double> times;
  std::vector<std::vector<std::pair<int, float>>> frames;
  bool extent_checked = false;
  for (const auto& [t, files] : steps) {
    std::vector<PieceData> pieces;
    for (const auto& f : files) read_grid(f, o.array, pvd_file, pieces);
    if (!extent_checked) {
      // A tolerance near the series' size merges everything into a few nodes.
      Eigen::AlignedBox3d box;
      for (const auto& p : pieces)
        for (size_t i = 0; i + 2 < p.xyz.size(); i += 3)
          box.extend(o.length_scale * Eigen::Vector3d(p.xyz[i], p.xyz[i + 1], p.xyz[i + 2]));
      const double diagonal = box.isEmpty() ? 0.0 : box.diagonal().norm();
      if (diagonal > 0 && o.merge_tolerance > 0.01 * diagonal) {
        char buf[300];
        std::snprintf(buf, sizeof buf,
                      ": merge tolerance (--merge-tolerance) %g m is more than 1 %% of the series' extent (%g m across): its points would "
                      "merge into a few nodes (the tolerance is for coordinates that agree to rounding, e.g. 1e-9 m)",
                      o.merge_tolerance, diagonal);
        throw InputError(pvd_file + buf);
      }
      extent_checked = true;
    }
    std::vector<std::pair<int, float>> fr;
    for (const auto& p : pieces)
      for (size_t i = 0; i < p.value.size(); ++i) {
        const double x = o.length_scale * p.xyz[3 * i], y = o.length_scale * p.xyz[3 * i + 1], z = o.length_scale * p.xyz[3 * i + 2];
        if (!(std::max({std::abs(x), std::abs(y), std::abs(z)}) / cell < 1e15)) {
          char buf[300];
          std::snprintf(buf, sizeof buf, ": a point of the DataSet at t = %g lies at (%g, %g, %g) m, beyond 1e15 merge tolerances (%g m) of the origin",
                        t, x, y, z, cell);
          throw InputError(pvd_file + buf);
        }
        const int n = node_of(x, y, z);
        fr.emplace_back(n, static_cast<float>(p.value[i] + o.temperature_offset));
      }
    // Pieces of one time step may share points (a partitioned output): the
    // same value; two DataSets that disagree at a point are an error.
    {
      std::vector<std::pair<int, float>> sorted = fr;
      std::sort(sorted.begin(), sorted.end());
      for (size_t i = 1; i < sorted.size(); ++i)
        if (sorted[i].first == sorted[i - 1].first && std::isfinite(sorted[i].second) && std::isfinite(sorted[i - 1].second) &&
            std::abs(sorted[i].second - sorted[i - 1].second) > 1e-3 + 1e-6 * std::abs(sorted[i].second)) {
          const double* p = &xyz[3 * static_cast<size_t>(sorted[i].first)];
          char buf[300];
          std::snprintf(buf, sizeof buf,
                        ": at timestep %g the DataSets give the point (%g, %g, %g) m two values, %g and %g: they overlap and disagree",
                        t, p[0], p[1], p[2], static_cast<double>(sorted[i - 1].second), static_cast<double>(sorted[i].second));
          throw InputError(pvd_file + buf);
        }
    }
    times.push_back(t);
    frames.push_back(std::move(fr));
  }
  const long N = static_cast<long>(xyz.size() / 3);
  if (N == 0) throw InputError(pvd_file + ": the series holds no points");

  // Activation: the first frame where a node holds a finite value.
  std::vector<double> activation(static_cast<size_t>(N), std::numeric_limits<double>::infinity());
  for (size_t f = 0; f < frames.size(); ++f)
    for (const auto& [n, v] : frames[f])
      if (std::isfinite(v) && std::isinf(activation[static_cast<size_t>(n)])) activation[static_cast<size_t>(n)] = times[f];
  Eigen::Matrix<double, Eigen::Dynamic, 3> nodes(N, 3);
  for (long i = 0; i < N; ++i) nodes.row(i) << xyz[3 * static_cast<size_t>(i)], xyz[3 * static_cast<size_t>(i) + 1], xyz[3 * static_cast<size_t>(i) + 2];
  TableWriter w(table_file, nodes, activation, nullptr,
                {{"length_scale", o.length_scale, "m per input unit"}, {"temperature_offset", o.temperature_offset, "K"},
                 {"merge_tolerance", o.merge_tolerance, "m"}},
                "");
  VtkImportSummary s;
  s.peak_temperature = -std::numeric_limits<double>::infinity();
  for (size_t f = 0; f < frames.size(); ++f) {
    ProcessFrame fr;
    fr.time = times[f];
    fr.index = static_cast<long>(f);
    fr.temperature.assign(static_cast<size_t>(N), std::nanf(""));
    fr.enthalpy.assign(static_cast<size_t>(N), 0.0);  // no simulation state: the table is not resumable by simulate
    for (const auto& [n, v] : frames[f]) {
      fr.temperature[static_cast<size_t>(n)] = v;
      if (std::isfinite(v)) s.peak_temperature = std::max(s.peak_temperature, static_cast<double>(v));
    }
    w.append(fr);
  }
  ProcessSummary ps;
  ps.time = times.back();
  ps.peak_temperature = s.peak_temperature;
  ps.nodes = N;
  ps.frames = static_cast<long>(frames.size());
  w.finish(ps);
  s.frames = static_cast<long>(frames.size());
  s.nodes = N;
  s.start_time = times.front();
  s.end_time = times.back();
  return s;
}

}  // namespace fieldsense::runner::process
