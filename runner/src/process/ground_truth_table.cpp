#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "fieldsense/error.h"
#include "fieldsense/geometry/point_index.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "io/hdf5_util.h"

namespace fieldsense::runner::process {
namespace {
using namespace h5;

constexpr const char* kFormat = "fieldsense-ground-truth";
constexpr int kFormatVersion = 1;
const char* kSummaryFields[] = {"time_s",        "energy_in_J", "energy_lost_J", "energy_stored_J", "peak_temperature_K",
                                "steps",         "rhs_evals",   "newton_iters",  "linear_setups",   "linear_iters",
                                "restarts",      "nodes"};
constexpr int kSummarySize = 12;


// Silences HDF5's own error stack printing (errors come back as exceptions).
struct QuietHdf5 {
  QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const QuietHdf5 quiet;

}  // namespace

std::vector<TableParameter> table_parameters(const ProcessOptions& o) {
  const ProcessMaterial& m = o.material;
  return {{"voxel", o.voxel, "m"},
          {"voxel_z", o.voxel_z, "m"},
          {"growth", o.growth, "1"},
          {"material.density", m.density, "kg/m^3"},
          {"material.solidus", m.solidus, "K"},
          {"material.liquidus", m.liquidus, "K"},
          {"material.latent_heat", m.latent_heat, "J/kg"},
          {"material.emissivity", m.emissivity, "1"},
          {"material.convection", m.convection, "W/(m^2 K)"},
          {"material.ambient_temperature", m.ambient, "K"},
          {"source.efficiency", o.source.efficiency, "1"},
          {"source.a_front", o.source.a_front, "m"},
          {"source.a_rear", o.source.a_rear, "m"},
          {"source.b", o.source.b, "m"},
          {"source.c", o.source.c, "m"},
          {"source.f_front", o.source.f_front, "1"},
          {"source.f_rear", o.source.f_rear, "1"},
          {"initial_temperature", o.initial_temperature, "K"},
          {"birth_temperature", o.birth_temperature, "K"},
          {"bottom_convection", o.bottom_convection, "W/(m^2 K)"},
          {"bottom_temperature", o.bottom_temperature, "K"},
          {"output_interval", o.output_interval, "s"},
          {"birth_interval", o.birth_interval, "s"},
          {"relative_tolerance", o.relative_tolerance, "1"},
          {"absolute_tolerance", o.absolute_tolerance, "K"}};
}

TableWriter::TableWriter(const std::string& file, const Eigen::Matrix<double, Eigen::Dynamic, 3>& nodes,
                         const std::vector<double>& activation, const TableGrid* grid,
                         const std::vector<TableParameter>& parameters, const std::string& config_yaml) {
  const hsize_t N = static_cast<hsize_t>(nodes.rows());
  if (activation.size() != N) throw InputError("ground-truth table: one activation time per node expected");
  file_ = create_file(file);
  if (file_ < 0) throw InputError(file + ": cannot create the HDF5 table");
  nodes_ = static_cast<long>(N);
  attr_string(file_, "format", kFormat);
  attr_double(file_, "format_version", kFormatVersion);
  attr_string(file_, "config", config_yaml);
  {
    const hsize_t dims[2] = {N, 3};
    const hid_t sp = H5Screate_simple(2, dims, nullptr);
    const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
    const H5Closer pl_closer(pl, H5Pclose);
    const hsize_t chunk[2] = {std::max<hsize_t>(1, std::min<hsize_t>(N, 1 << 16)), 3};
    if (N) h5write_check(set_checked_chunks(pl, 2, chunk), file_, "preparing /nodes");
    const hid_t d = h5id(H5Dcreate2(file_, "nodes", H5T_IEEE_F64LE, sp, H5P_DEFAULT, pl, H5P_DEFAULT), file_, "creating dataset /nodes");
    const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> rm = nodes;
    if (N) h5write_check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rm.data()), file_, "writing nodes");
    attr_string(d, "units", "m");
    H5Dclose(d), H5Sclose(sp);
  }
  write_1d(file_, "activation_time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, activation, "s");
  {  // times: extendable
    const hsize_t dims[1] = {0}, maxd[1] = {H5S_UNLIMITED}, chunk[1] = {256};
    const hid_t sp = H5Screate_simple(1, dims, maxd);
    const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
    h5write_check(set_checked_chunks(pl, 1, chunk), file_, "preparing /times");
    const hid_t d = h5id(H5Dcreate2(file_, "times", H5T_IEEE_F64LE, sp, H5P_DEFAULT, pl, H5P_DEFAULT), file_, "creating dataset /times");
    attr_string(d, "units", "s");
    H5Dclose(d), H5Pclose(pl), H5Sclose(sp);
  }
  {  // temperature: frames × nodes, float32, chunked by frame, compressed
    const hsize_t dims[2] = {0, N}, maxd[2] = {H5S_UNLIMITED, N};
    const hsize_t chunk[2] = {1, std::max<hsize_t>(1, std::min<hsize_t>(N, 1 << 18))};
    const hid_t sp = H5Screate_simple(2, dims, maxd);
    const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_shuffle(pl);
    H5Pset_deflate(pl, 4);
    h5write_check(set_checked_chunks(pl, 2, chunk), file_, "preparing /temperature");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    H5Pset_fill_value(pl, H5T_NATIVE_FLOAT, &nan);
    const hid_t d = h5id(H5Dcreate2(file_, "temperature", H5T_IEEE_F32LE, sp, H5P_DEFAULT, pl, H5P_DEFAULT), file_, "creating dataset /temperature");
    attr_string(d, "units", "K");
    attr_string(d, "layout", "times x nodes; NaN before a node is active");
    H5Dclose(d), H5Pclose(pl), H5Sclose(sp);
  }
  if (grid) {
    const hid_t g = H5Gcreate2(file_, "grid", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_1d(g, "x", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, grid->x, "m");
    write_1d(g, "y", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, grid->y, "m");
    write_1d(g, "z", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, grid->z, "m");
    write_1d(g, "node_of_cell", H5T_STD_I32LE, H5T_NATIVE_INT, grid->node_of_cell, nullptr);
    attr_string(g, "description", "cell centres per axis; node of each cell (x fastest, then y, then z), -1 for none");
    H5Gclose(g);
  }
  {
    const hid_t g = H5Gcreate2(file_, "parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const auto& p : parameters) {
      attr_double(g, p.key.c_str(), p.value);
      attr_string(g, (p.key + ".unit").c_str(), p.unit);
    }
    H5Gclose(g);
  }
  {
    const hid_t g = H5Gcreate2(file_, "checkpoint", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[1] = {N};
    const hid_t sp = H5Screate_simple(1, dims, nullptr);
    const hid_t d = H5Dcreate2(g, "enthalpy", H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    attr_string(d, "units", "J/m^3");
    H5Dclose(d), H5Sclose(sp);
    write_scalar(g, "time", -1);
    write_scalar(g, "index", -1);
    write_scalar(g, "energy_in", 0);
    write_scalar(g, "energy_lost", 0);
    H5Gclose(g);
  }
  write_scalar(file_, "complete", 0);
  {
    const std::vector<double> s(kSummarySize, std::numeric_limits<double>::quiet_NaN());
    write_1d(file_, "summary", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s, nullptr);
    const hid_t d = h5id(H5Dopen2(file_, "summary", H5P_DEFAULT), file_, "opening /summary");
    const H5Closer d_closer(d, H5Dclose);
    std::string fields;
    for (const char* f : kSummaryFields) {
      if (!fields.empty()) fields += ',';
      fields += f;
    }
    attr_string(d, "fields", fields);
  }
  h5write_check(H5Fflush(file_, H5F_SCOPE_GLOBAL), file_, "flush");
}

std::unique_ptr<TableWriter> TableWriter::reopen(const std::string& file, ProcessFrame& cp, std::string& config_yaml) {
  std::unique_ptr<TableWriter> w(new TableWriter());
  w->file_ = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (w->file_ < 0) throw InputError(file + ": cannot open the table to resume (not an HDF5 file, damaged, or open in another program)");
  if (read_attr_string(w->file_, "format") != kFormat) throw InputError(file + ": not a fieldsense ground-truth table");
  if (read_scalar(w->file_, "complete") != 0) throw InputError(file + ": the table is complete; nothing to resume");
  config_yaml = read_attr_string(w->file_, "config");
  {
    const hid_t g = h5id(H5Gopen2(w->file_, "checkpoint", H5P_DEFAULT), w->file_, "opening group /checkpoint");
    const H5Closer g_closer(g, H5Gclose);
    cp.time = read_scalar(g, "time");
    cp.index = std::lround(read_scalar(g, "index"));
    cp.energy_in = read_scalar(g, "energy_in");
    cp.energy_lost = read_scalar(g, "energy_lost");
    if (cp.index < 0) throw InputError(file + ": no checkpoint stored yet; start afresh");
    const long N = static_cast<long>(extent(w->file_, file, "nodes", 2)[0]);
    cp.enthalpy.resize(static_cast<size_t>(N));
    const hid_t d = h5id(H5Dopen2(g, "enthalpy", H5P_DEFAULT), w->file_, "opening /checkpoint/enthalpy");
    const H5Closer d_closer(d, H5Dclose);
    h5check(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, cp.enthalpy.data()), w->file_, "reading the checkpoint");
    w->nodes_ = N;
  }
  w->frames_ = cp.index + 1;
  // Frames after the checkpoint (if a run died between writing a frame and
  // its checkpoint) are dropped.
  for (const char* name : {"times", "temperature"}) {
    const hid_t d = h5id(H5Dopen2(w->file_, name, H5P_DEFAULT), w->file_, std::string("opening /") + name);
    const H5Closer d_closer(d, H5Dclose);
    const hsize_t n[2] = {static_cast<hsize_t>(w->frames_), static_cast<hsize_t>(w->nodes_)};
    h5write_check(H5Dset_extent(d, n), w->file_, std::string("cutting /") + name + " back to the checkpoint");
  }
  return w;
}

TableWriter::~TableWriter() {
  if (file_ >= 0) H5Fclose(file_);
}

void TableWriter::append(const ProcessFrame& f) {
  if (static_cast<long>(f.temperature.size()) != nodes_) throw InternalError("table append: frame size differs from the nodes");
  const hsize_t row = static_cast<hsize_t>(frames_);
  // One row of an extendable dataset.
  const auto write_row = [&](const char* name, int rank, hid_t mem_type, const void* values) {
    const hid_t d = h5id(H5Dopen2(file_, name, H5P_DEFAULT), file_, std::string("opening /") + name);
    const H5Closer d_closer(d, H5Dclose);
    const hsize_t n[2] = {row + 1, static_cast<hsize_t>(nodes_)};
    h5write_check(H5Dset_extent(d, n), file_, std::string("extending /") + name);
    const hid_t fs = h5id(H5Dget_space(d), file_, std::string("the extent of /") + name);
    const H5Closer fs_closer(fs, H5Sclose);
    const hsize_t start[2] = {row, 0}, count[2] = {1, static_cast<hsize_t>(nodes_)};
    h5write_check(H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr), file_, std::string("selecting a row of /") + name);
    const hid_t ms = h5id(H5Screate_simple(rank, count, nullptr), file_, "a memory space");
    const H5Closer ms_closer(ms, H5Sclose);
    h5write_check(H5Dwrite(d, mem_type, ms, fs, H5P_DEFAULT, values), file_, std::string("writing /") + name);
  };
  write_row("times", 1, H5T_NATIVE_DOUBLE, &f.time);
  write_row("temperature", 2, H5T_NATIVE_FLOAT, f.temperature.data());
  h5write_check(H5Fflush(file_, H5F_SCOPE_GLOBAL), file_, "flush");
  {  // the checkpoint, after the frame it belongs to is safely on disk
    const hid_t g = h5id(H5Gopen2(file_, "checkpoint", H5P_DEFAULT), file_, "opening group /checkpoint");
    const H5Closer g_closer(g, H5Gclose);
    {
      const hid_t d = h5id(H5Dopen2(g, "enthalpy", H5P_DEFAULT), file_, "opening /checkpoint/enthalpy");
      const H5Closer d_closer(d, H5Dclose);
      h5write_check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.enthalpy.data()), file_, "writing the checkpoint");
    }
    write_scalar(g, "time", f.time);
    write_scalar(g, "energy_in", f.energy_in);
    write_scalar(g, "energy_lost", f.energy_lost);
    write_scalar(g, "index", static_cast<double>(f.index));
  }
  h5write_check(H5Fflush(file_, H5F_SCOPE_GLOBAL), file_, "flush");
  ++frames_;
}

void TableWriter::finish(const ProcessSummary& s) {
  const double v[kSummarySize] = {s.time,
                                  s.energy_in,
                                  s.energy_lost,
                                  s.energy_stored,
                                  s.peak_temperature,
                                  static_cast<double>(s.steps),
                                  static_cast<double>(s.rhs_evals),
                                  static_cast<double>(s.newton_iters),
                                  static_cast<double>(s.linear_setups),
                                  static_cast<double>(s.linear_iters),
                                  static_cast<double>(s.restarts),
                                  static_cast<double>(s.nodes)};
  {
    const hid_t d = h5id(H5Dopen2(file_, "summary", H5P_DEFAULT), file_, "opening /summary");
    const H5Closer d_closer(d, H5Dclose);
    h5write_check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), file_, "writing the summary");
  }
  write_scalar(file_, "complete", 1);
  h5write_check(H5Fflush(file_, H5F_SCOPE_GLOBAL), file_, "flush");
}

// ----------------------------------------------------------------------------

struct TableGroundTruth::Impl {
  // Closed here, so also when the constructor throws.
  ~Impl() {
    if (file >= 0) H5Fclose(file);
  }
  std::string name;
  hid_t file = -1;
  Eigen::Matrix<double, Eigen::Dynamic, 3> nodes;
  std::vector<double> activation, times;
  bool has_grid = false;
  std::vector<int> node_of_cell;
  std::unique_ptr<geometry::PointIndex> index;  // for tables without a grid
  bool complete = false;
  std::string config;
  // Two cached frames.
  mutable std::mutex mutex;
  mutable long cached[2] = {-1, -1};
  mutable std::vector<float> data[2];
  mutable int next_slot = 0;

  std::vector<float> read_frame(long f) const {
    std::vector<float> v(static_cast<size_t>(nodes.rows()));
    const std::string what = name + ": reading frame " + std::to_string(f) + " of /temperature failed (a damaged file?)";
    const hid_t d = H5Dopen2(file, "temperature", H5P_DEFAULT);
    const H5Closer d_closer(d, H5Dclose);
    const hid_t fs = d < 0 ? -1 : H5Dget_space(d);
    const H5Closer fs_closer(fs, H5Sclose);
    const hsize_t start[2] = {static_cast<hsize_t>(f), 0}, count[2] = {1, static_cast<hsize_t>(nodes.rows())};
    if (fs < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0) throw InputError(what);
    const hid_t ms = H5Screate_simple(2, count, nullptr);
    const H5Closer ms_closer(ms, H5Sclose);
    if (ms < 0 || H5Dread(d, H5T_NATIVE_FLOAT, ms, fs, H5P_DEFAULT, v.data()) < 0) throw InputError(what);
    return v;
  }
  // The frame's data, cached (the caller holds `mutex`).
  const std::vector<float>& frame_locked(long f) const {
    for (int s = 0; s < 2; ++s)
      if (cached[s] == f) return data[s];
    const int s = next_slot;
    next_slot ^= 1;
    data[s] = read_frame(f);
    cached[s] = f;
    return data[s];
  }

  // The two frames bracketing the current query time, interleaved per node
  // (A₀ B₀ A₁ B₁ …) so that a corner costs one memory access, not two.
  mutable long pair_a = -1, pair_b = -1;
  mutable std::vector<float> pair;
  const float* pair_locked(long fa, long fb) const {
    if (pair_a != fa || pair_b != fb) {
      const std::vector<float>& A = frame_locked(fa);
      const std::vector<float>& B = frame_locked(fb);
      pair.resize(2 * A.size());
      for (size_t i = 0; i < A.size(); ++i) pair[2 * i] = A[i], pair[2 * i + 1] = B[i];
      pair_a = fa, pair_b = fb;
    }
    return pair.data();
  }

  // Value of node i at the weight wb of the later frame.
  static double value(const float* AB, double wb, int i) {
    const double x = AB[2 * static_cast<size_t>(i)], y = AB[2 * static_cast<size_t>(i) + 1];
    if (std::isnan(x)) return y;
    if (std::isnan(y)) return x;
    return (1 - wb) * x + wb * y;
  }

  // The cell-centre interval holding v along one axis in O(1): buckets no
  // wider than the smallest spacing, each knowing its first interval, so a
  // query moves at most one interval from its bucket's start (the growing
  // cells of a substrate keep the axis non-uniform).
  struct Axis {
    std::vector<double> c;
    double lo = 0, inv_width = 0;
    std::vector<int> first;  // per bucket; empty: binary search
    void build(std::vector<double> centres) {
      c = std::move(centres);
      first.clear();
      if (c.size() < 2) return;
      double h = std::numeric_limits<double>::infinity();
      for (size_t i = 1; i < c.size(); ++i) h = std::min(h, c[i] - c[i - 1]);
      const double buckets = (c.back() - c.front()) / h + 1;
      if (!(h > 0) || buckets > 4e6) return;
      lo = c.front(), inv_width = 1 / h;
      first.resize(static_cast<size_t>(buckets) + 1);
      for (size_t b = 0; b < first.size(); ++b) {
        const double x = lo + static_cast<double>(b) * h;
        first[b] = std::clamp(static_cast<int>(std::upper_bound(c.begin(), c.end(), x) - c.begin()) - 1, 0,
                              static_cast<int>(c.size()) - 2);
      }
    }
    /// Within one edge cell of the outermost centres (the material's
    /// faces are half a cell out): beyond, the table says nothing.
    bool covers(double v) const {
      if (c.size() < 2) return true;
      const double h0 = c[1] - c[0], h1 = c[c.size() - 1] - c[c.size() - 2];
      return v >= c.front() - h0 && v <= c.back() + h1;
    }
    void locate(double v, int& i, double& w) const {
      const int n = static_cast<int>(c.size());
      if (n == 1) {
        i = 0, w = 0;
        return;
      }
      if (!first.empty()) {
        const double b = std::clamp((v - lo) * inv_width, 0.0, static_cast<double>(first.size() - 1));
        i = first[static_cast<size_t>(b)];
        while (i < n - 2 && c[static_cast<size_t>(i) + 1] <= v) ++i;
      } else {
        i = std::clamp(static_cast<int>(std::upper_bound(c.begin(), c.end(), v) - c.begin()) - 1, 0, n - 2);
      }
      w = std::clamp((v - c[static_cast<size_t>(i)]) / (c[static_cast<size_t>(i) + 1] - c[static_cast<size_t>(i)]), 0.0, 1.0);
    }
  };
  Axis ax, ay, az;

  double at(const Eigen::Vector3d& p, const float* AB, double wb) const {
    if (has_grid) {
      if (!ax.covers(p.x()) || !ay.covers(p.y()) || !az.covers(p.z())) return std::numeric_limits<double>::quiet_NaN();
      int i, j, k;
      double wx, wy, wz;
      ax.locate(p.x(), i, wx);
      ay.locate(p.y(), j, wy);
      az.locate(p.z(), k, wz);
      const long nx = static_cast<long>(ax.c.size()), ny = static_cast<long>(ay.c.size()), nz = static_cast<long>(az.c.size());
      double sum = 0, wsum = 0;
      for (int c = 0; c < 8; ++c) {
        const int a = c & 1, b = (c >> 1) & 1, e = (c >> 2) & 1;
        if ((i + a >= nx) || (j + b >= ny) || (k + e >= nz)) continue;
        const int node = node_of_cell[static_cast<size_t>(((k + e) * ny + (j + b)) * nx + (i + a))];
        if (node < 0) continue;
        const double v = value(AB, wb, node);
        if (std::isnan(v)) continue;
        const double w = (a ? wx : 1 - wx) * (b ? wy : 1 - wy) * (e ? wz : 1 - wz) + 1e-12;
        sum += w * v, wsum += w;
      }
      return wsum > 0 ? sum / wsum : std::numeric_limits<double>::quiet_NaN();
    }
    std::vector<double> d2;
    const std::vector<int> nn = index->knn(p, 8, &d2);
    double sum = 0, wsum = 0;
    for (size_t a = 0; a < nn.size(); ++a) {
      const double v = value(AB, wb, nn[a]);
      if (std::isnan(v)) continue;
      if (d2[a] < 1e-24) return v;
      sum += v / d2[a], wsum += 1 / d2[a];
    }
    return wsum > 0 ? sum / wsum : std::numeric_limits<double>::quiet_NaN();
  }

  // Frames bracketing t and the weight of the later one.
  void frames_at(double t, long& fa, long& fb, double& wb) const {
    const long n = static_cast<long>(times.size());
    if (n == 0) throw InputError(name + ": the table holds no frames");
    if (t <= times.front()) {
      fa = fb = 0, wb = 0;
      return;
    }
    if (t >= times.back()) {
      fa = fb = n - 1, wb = 0;
      return;
    }
    fb = static_cast<long>(std::upper_bound(times.begin(), times.end(), t) - times.begin());
    fa = fb - 1;
    wb = (t - times[static_cast<size_t>(fa)]) / (times[static_cast<size_t>(fb)] - times[static_cast<size_t>(fa)]);
  }
};

TableGroundTruth::TableGroundTruth(const std::string& file) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.name = file;
  m.file = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (m.file < 0) throw InputError(file + ": cannot open as an HDF5 ground-truth table");
  const auto nd = extent(m.file, file, "nodes", 2);
  if (nd[1] != 3) throw InputError(file + ": /nodes must be N × 3, is " + std::to_string(nd[0]) + " × " + std::to_string(nd[1]));
  const size_t N = nd[0];
  const std::vector<double> flat = read_all<double>(m.file, "nodes", H5T_NATIVE_DOUBLE, N * 3);
  m.nodes.resize(static_cast<Eigen::Index>(N), 3);
  for (size_t i = 0; i < N; ++i)
    for (int c = 0; c < 3; ++c) m.nodes(static_cast<Eigen::Index>(i), c) = flat[3 * i + static_cast<size_t>(c)];
  const auto na = extent(m.file, file, "activation_time", 1);
  if (na[0] != N) throw InputError(file + ": /activation_time has " + std::to_string(na[0]) + " entries for " + std::to_string(N) + " nodes");
  m.activation = read_all<double>(m.file, "activation_time", H5T_NATIVE_DOUBLE, N);
  const auto nt = extent(m.file, file, "times", 1);
  m.times = read_all<double>(m.file, "times", H5T_NATIVE_DOUBLE, nt[0]);
  const auto nT = extent(m.file, file, "temperature", 2);
  if (nT[1] != N) throw InputError(file + ": /temperature has " + std::to_string(nT[1]) + " columns for " + std::to_string(N) + " nodes");
  // A run that died between extending the two datasets: use the common frames.
  m.times.resize(std::min<size_t>(m.times.size(), nT[0]));
  for (size_t f = 1; f < m.times.size(); ++f)
    if (!(m.times[f] > m.times[f - 1])) throw InputError(file + ": /times must increase (frame " + std::to_string(f) + ")");
  if (H5Lexists(m.file, "grid", H5P_DEFAULT) > 0) {
    m.has_grid = true;
    for (const char* a : {"x", "y", "z"}) {
      const std::string key = std::string("grid/") + a;
      std::vector<double> c = read_all<double>(m.file, key.c_str(), H5T_NATIVE_DOUBLE, extent(m.file, file, key.c_str(), 1)[0]);
      for (size_t i = 1; i < c.size(); ++i)
        if (!(c[i] > c[i - 1])) throw InputError(file + ": /" + key + " must increase (entry " + std::to_string(i) + ")");
      (*a == 'x' ? m.ax : *a == 'y' ? m.ay : m.az).build(std::move(c));
    }
    const size_t cells = m.ax.c.size() * m.ay.c.size() * m.az.c.size();
    if (extent(m.file, file, "grid/node_of_cell", 1)[0] != cells)
      throw InputError(file + ": /grid/node_of_cell must have one entry per cell (" + std::to_string(cells) + ")");
    m.node_of_cell = read_all<int>(m.file, "grid/node_of_cell", H5T_NATIVE_INT, cells);
    for (int v : m.node_of_cell)
      if (v >= static_cast<int>(N)) throw InputError(file + ": /grid/node_of_cell refers to node " + std::to_string(v));
  } else {
    m.index = std::make_unique<geometry::PointIndex>(geometry::Vertices(m.nodes));
  }
  m.complete = H5Lexists(m.file, "complete", H5P_DEFAULT) > 0 ? read_scalar(m.file, "complete") != 0 : true;
  m.config = read_attr_string(m.file, "config");
}

TableGroundTruth::~TableGroundTruth() = default;

double TableGroundTruth::temperature(const Eigen::Vector3d& p, double t) const {
  Eigen::Matrix<double, 1, 3> row = p.transpose();
  return temperatures(row, t)[0];
}

Eigen::VectorXd TableGroundTruth::temperatures(const Eigen::Matrix<double, Eigen::Dynamic, 3>& P, double t) const {
  const Impl& m = *impl_;
  long fa, fb;
  double wb;
  m.frames_at(t, fa, fb, wb);
  std::lock_guard<std::mutex> lock(m.mutex);  // holds the two frames in place during the queries
  const float* AB = m.pair_locked(fa, fb);
  Eigen::VectorXd out(P.rows());
#pragma omp parallel for schedule(static) if (P.rows() > 2048)
  for (Eigen::Index i = 0; i < P.rows(); ++i) out[i] = m.at(P.row(i).transpose(), AB, wb);
  return out;
}

double TableGroundTruth::start_time() const { return impl_->times.empty() ? 0.0 : impl_->times.front(); }
double TableGroundTruth::end_time() const { return impl_->times.empty() ? 0.0 : impl_->times.back(); }
const std::vector<double>& TableGroundTruth::times() const { return impl_->times; }
const Eigen::Matrix<double, Eigen::Dynamic, 3>& TableGroundTruth::nodes() const { return impl_->nodes; }
const std::vector<double>& TableGroundTruth::activation_time() const { return impl_->activation; }
bool TableGroundTruth::complete() const { return impl_->complete; }
std::string TableGroundTruth::config_yaml() const { return impl_->config; }
std::vector<float> TableGroundTruth::frame(long f) const {
  if (f < 0 || f >= static_cast<long>(impl_->times.size()))
    throw InputError(impl_->name + ": frame " + std::to_string(f) + " outside 0.." + std::to_string(impl_->times.size()));
  return impl_->read_frame(f);
}

}  // namespace fieldsense::runner::process
