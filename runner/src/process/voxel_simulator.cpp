#include "fieldsense/runner/process/voxel_simulator.h"

#include <cvode/cvode.h>
#include <nvector/nvector_openmp.h>
#include <omp.h>
#include <sunlinsol/sunlinsol_spgmr.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>

#include "fieldsense/error.h"
#include "fieldsense/geometry/inside.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::runner::process {
namespace {

constexpr double kSigma = 5.670374419e-8;  // Stefan–Boltzmann, W/(m²·K⁴)
constexpr double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void bad(const std::string& key, double v, const std::string& expected) {
  throw InputError("process." + key + " = " + std::to_string(v) + ": must be " + expected);
}

void positive(const std::string& key, double v) {
  if (!(v > 0 && std::isfinite(v))) bad(key, v, "> 0 and finite");
}

// Edges from a to b in steps of h (rounded to a whole number of cells).
// Sizes are checked before anything is allocated: a 1 km box at 1 mm would
// ask for 10⁶ edges per axis and 10¹⁸ cells.
constexpr double kMaxCellsPerAxis = 4000, kMaxCells = 5e7;

std::string grid_advice() {
  return "at most " + std::to_string(static_cast<int>(kMaxCellsPerAxis)) + " cells per axis and " + std::to_string(static_cast<long>(kMaxCells)) +
         " in all fit this simulator: a coarser cell (--cell, process.voxel) or a smaller domain";
}

void uniform_edges(std::vector<double>& e, double a, double b, double h) {
  if (!((b - a) / h <= kMaxCellsPerAxis)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "voxel grid: %g m at cells of %g m is %.3g cells along one axis; ", b - a, h, (b - a) / h);
    throw InputError(buf + grid_advice());
  }
  const int n = std::max(1, static_cast<int>(std::lround((b - a) / h)));
  for (int i = 0; i <= n; ++i) e.push_back(a + (b - a) * i / n);
}

// Edges growing geometrically from `from` (exclusive) toward `to`, first
// cell h: a cell that would pass `to` is merged into the last.
std::vector<double> growing_edges(double from, double to, double h, double growth) {
  std::vector<double> e;
  const double dir = to > from ? 1.0 : -1.0;
  double x = from, step = h;
  while (dir * (to - x) > 1e-12) {
    double next = x + dir * step;
    if (dir * (to - next) < 0.5 * step) next = to;
    e.push_back(next);
    x = next;
    step *= growth;
  }
  return e;
}

// Edges over [lo, hi]: uniform cells of about h over [flo, fhi] (clipped to
// [lo, hi]), growing by `growth` from there to the ends.
std::vector<double> graded_edges(double lo, double hi, double flo, double fhi, double h, double growth) {
  flo = std::max(lo, flo), fhi = std::min(hi, fhi);
  std::vector<double> down = growing_edges(flo, lo, h, growth);
  std::vector<double> e(down.rbegin(), down.rend());
  uniform_edges(e, flo, fhi, h);
  for (double v : growing_edges(fhi, hi, h, growth)) e.push_back(v);
  return e;
}

}  // namespace

double PropertyTable::at(double t) const {
  if (T.size() == 1 || t <= T.front()) return value.front();
  if (t >= T.back()) return value.back();
  const auto it = std::upper_bound(T.begin(), T.end(), t);
  const size_t k = static_cast<size_t>(it - T.begin());
  const double w = (t - T[k - 1]) / (T[k] - T[k - 1]);
  return (1 - w) * value[k - 1] + w * value[k];
}

void PropertyTable::validate(const std::string& key) const {
  if (T.empty() || T.size() != value.size())
    throw InputError("process." + key + ": needs as many temperatures as values (got " + std::to_string(T.size()) + " and " +
                     std::to_string(value.size()) + ")");
  for (size_t i = 0; i < T.size(); ++i) {
    if (!(T[i] > 0 && std::isfinite(T[i]))) bad(key + ".T[" + std::to_string(i) + "]", T[i], "> 0 K");
    if (i > 0 && !(T[i] > T[i - 1])) bad(key + ".T[" + std::to_string(i) + "]", T[i], "ascending");
    if (!(value[i] > 0 && std::isfinite(value[i]))) bad(key + ".value[" + std::to_string(i) + "]", value[i], "> 0");
  }
}

void ProcessMaterial::validate() const {
  check_fields("process.material", *this);
  conductivity.validate("material.conductivity");
  specific_heat.validate("material.specific_heat");
  if (!(liquidus > solidus)) bad("material.liquidus", liquidus, "> solidus (" + std::to_string(solidus) + " K)");
}

double GoldakSource::density(const Eigen::Vector3d& d, const Eigen::Vector3d& u, const Eigen::Vector3d& n, double power) const {
  const double zeta = d.dot(n);
  if (zeta > 0 || power <= 0) return 0.0;
  const double xi = d.dot(u);
  const Eigen::Vector3d across = n.cross(u);
  const double eta = d.dot(across);
  const double a = xi >= 0 ? a_front : a_rear, f = xi >= 0 ? f_front : f_rear;
  const double k = 6.0 * std::sqrt(3.0) * f * efficiency * power / (a * b * c * std::numbers::pi * std::sqrt(std::numbers::pi));
  return k * std::exp(-3 * xi * xi / (a * a) - 3 * eta * eta / (b * b) - 3 * zeta * zeta / (c * c));
}

void GoldakSource::validate() const {
  check_fields("process.source", *this);
  if (std::abs(f_front + f_rear - 2.0) > 1e-9)
    bad("source.f_rear", f_rear, "such that f_front + f_rear = 2 (f_front = " + std::to_string(f_front) + ")");
}

void ProcessOptions::validate() const {
  check_fields("process", *this);  // the sections too
  material.validate();
  source.validate();
  const double ratio = output_interval / birth_interval;
  if (std::abs(ratio - std::round(ratio)) > 1e-9)
    bad("output_interval", output_interval, "a whole multiple of birth_interval (" + std::to_string(birth_interval) + " s)");
}

Eigen::Vector3d RectilinearGrid::center(int i, int j, int k) const {
  return {0.5 * (x[static_cast<size_t>(i)] + x[static_cast<size_t>(i) + 1]),
          0.5 * (y[static_cast<size_t>(j)] + y[static_cast<size_t>(j) + 1]),
          0.5 * (z[static_cast<size_t>(k)] + z[static_cast<size_t>(k) + 1])};
}

static void check_cell_count(const RectilinearGrid& g) {
  if (static_cast<double>(g.nx()) * g.ny() * g.nz() > kMaxCells)
    throw InputError("voxel grid: " + std::to_string(g.nx()) + " × " + std::to_string(g.ny()) + " × " + std::to_string(g.nz()) + " = " +
                     std::to_string(static_cast<long>(g.nx()) * g.ny() * g.nz()) + " cells; " + grid_advice());
}

ProcessScenario am_part_scenario(const geometry::AmPart& part, const ProcessOptions& o) {
  o.validate();
  const geometry::AmPartOptions& p = part.options;
  const double hz = o.voxel_z > 0 ? o.voxel_z : 0.5 * p.layer_height;
  if (!(o.voxel <= 0.5 * p.control_point_spacing + 1e-12))
    bad("voxel", o.voxel, "≤ half the control-point spacing (" + std::to_string(0.5 * p.control_point_spacing) + " m)");
  if (!(hz <= 0.5 * p.layer_height + 1e-12))
    bad("voxel_z", hz, "≤ half the layer height (" + std::to_string(0.5 * p.layer_height) + " m)");
  ProcessScenario s;
  s.kind = "am_part";
  const double mx = 0.5 * p.outer_length + 2 * o.voxel, my = 0.5 * p.outer_width + 2 * o.voxel;
  s.grid.x = graded_edges(-0.5 * p.substrate_length, 0.5 * p.substrate_length, -mx, mx, o.voxel, o.growth);
  s.grid.y = graded_edges(-0.5 * p.substrate_width, 0.5 * p.substrate_width, -my, my, o.voxel, o.growth);
  std::vector<double> down = growing_edges(0.0, -p.substrate_thickness, std::min(o.voxel, p.substrate_thickness), o.growth);
  s.grid.z.assign(down.rbegin(), down.rend());
  s.grid.z.push_back(0.0);
  const int layers_cells = std::max(1, static_cast<int>(std::lround(p.layer_height / hz)));
  for (int l = 0; l < p.layers; ++l)
    for (int c = 1; c <= layers_cells; ++c) s.grid.z.push_back((l + static_cast<double>(c) / layers_cells) * p.layer_height);
  check_cell_count(s.grid);
  s.activation_time.assign(static_cast<size_t>(s.grid.cells()), kInf);
  for (int k = 0; k < s.grid.nz(); ++k)
    for (int j = 0; j < s.grid.ny(); ++j)
      for (int i = 0; i < s.grid.nx(); ++i) {
        const Eigen::Vector3d c = s.grid.center(i, j, k);
        s.activation_time[static_cast<size_t>(s.grid.cell(i, j, k))] = c.z() < 0 ? 0.0 : part.deposition_time_at(c);
      }
  s.source_path = part.path;
  s.source_normal = Eigen::Vector3d::UnitZ();
  s.end_time = part.path.end_time() + o.cool_down;
  s.bottom_is_plate = true;
  return s;
}

ProcessScenario box_scenario(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double h, double duration, double power,
                             const Eigen::Vector3d& from, const Eigen::Vector3d& to, double speed, double growth,
                             const Eigen::AlignedBox3d& fine) {
  positive("box.voxel", h);
  positive("box.duration", duration);
  for (int a = 0; a < 3; ++a)
    if (!(hi[a] > lo[a])) bad("box.size", hi[a] - lo[a], "> 0 along every axis");
  ProcessScenario s;
  s.kind = "box";
  if (!(growth >= 1 && growth <= 3)) bad("box.growth", growth, "in [1, 3]");
  const Eigen::AlignedBox3d f = fine.isEmpty() ? Eigen::AlignedBox3d(lo, hi) : fine;
  s.grid.x = graded_edges(lo.x(), hi.x(), f.min().x(), f.max().x(), h, growth);
  s.grid.y = graded_edges(lo.y(), hi.y(), f.min().y(), f.max().y(), h, growth);
  s.grid.z = graded_edges(lo.z(), hi.z(), f.min().z(), f.max().z(), h, growth);
  check_cell_count(s.grid);
  s.activation_time.assign(static_cast<size_t>(s.grid.cells()), 0.0);
  std::vector<geometry::ScanRow> rows;
  if (power > 0) {
    const Eigen::AlignedBox3d box(lo, hi);
    if (!box.contains(from) || !box.contains(to))
      throw InputError("process.box.source: the path from (" + std::to_string(from.x()) + ", " + std::to_string(from.y()) + ", " +
                       std::to_string(from.z()) + ") lies outside the domain");
    positive("box.source.speed", speed);
    rows.push_back({1, from, 0.0, 0.0});
    rows.push_back({0, to, power, speed});
  } else {
    rows.push_back({1, 0.5 * (lo + hi), 0.0, 0.0});
  }
  rows.push_back({1, rows.back().p, 0.0, duration});
  s.source_path = geometry::tool_path_from_rows(rows);
  s.end_time = duration;
  s.bottom_is_plate = false;
  return s;
}

ProcessScenario mesh_scenario(const geometry::TriangleMesh& mesh, double h, double duration, double power, double speed) {
  geometry::require_closed(mesh, "process mesh", "voxelization");
  ProcessScenario s;
  s.kind = "mesh";
  s.source_path = geometry::mesh_spot_path(mesh, h, duration, power, speed);
  const Eigen::AlignedBox3d bb = geometry::bounding_box(mesh);
  uniform_edges(s.grid.x, bb.min().x() - h, bb.max().x() + h, h);
  uniform_edges(s.grid.y, bb.min().y() - h, bb.max().y() + h, h);
  uniform_edges(s.grid.z, bb.min().z() - h, bb.max().z() + h, h);
  check_cell_count(s.grid);
  geometry::Vertices centers(s.grid.cells(), 3);
  for (int k = 0; k < s.grid.nz(); ++k)
    for (int j = 0; j < s.grid.ny(); ++j)
      for (int i = 0; i < s.grid.nx(); ++i) centers.row(s.grid.cell(i, j, k)) = s.grid.center(i, j, k).transpose();
  const std::vector<char> in = geometry::InsideTester(mesh, "process mesh").inside(centers);
  s.activation_time.assign(static_cast<size_t>(s.grid.cells()), kInf);
  for (long c = 0; c < s.grid.cells(); ++c)
    if (in[static_cast<size_t>(c)]) s.activation_time[static_cast<size_t>(c)] = 0.0;
  s.end_time = std::max(duration, s.source_path.end_time());
  s.bottom_is_plate = false;
  return s;
}

// ----------------------------------------------------------------------------

struct VoxelSimulator::Impl {
  ProcessScenario sc;
  ProcessOptions opt;
  std::vector<long> cells;              // node → cell
  int n = 0;
  std::vector<Eigen::Vector3d> center;
  std::vector<double> volume, activation, h_start;
  struct Face {
    int nb;        // neighbour node, −1: none
    float area, d; // face area (m²), distance centre → face (m)
    char kind;     // 0 interior/exposed, 1 plate bottom
  };
  std::vector<std::array<Face, 6>> faces;
  std::vector<std::array<int, 3>> ijk;  // node → its cell's grid indices
  // The source's 3-point sums per grid line and axis, for a grid-aligned source (rhs).
  std::vector<double> line_sum[3];
  std::vector<double> half[3];          // half-widths per axis index
  // Enthalpy table at 1 K.
  std::vector<double> Htab;
  double Tmax = 6000;
  // Per-evaluation work.
  std::vector<char> active;
  std::vector<double> T, k, dTdH;
  double t_window = 0;
  // Preconditioner.
  std::vector<double> pdiag;
  SUNContext ctx = nullptr;

  double enthalpy(double t) const {
    const double x = std::clamp(t, 0.0, Tmax - 1);
    const size_t i = static_cast<size_t>(x);
    const double w = x - static_cast<double>(i);
    return (1 - w) * Htab[i] + w * Htab[i + 1];
  }
  double temperature(double H) const {
    if (H <= Htab.front()) return 0.0;
    if (H >= Htab.back()) return Tmax;
    const size_t i = static_cast<size_t>(std::upper_bound(Htab.begin(), Htab.end(), H) - Htab.begin()) - 1;
    return static_cast<double>(i) + (H - Htab[i]) / (Htab[i + 1] - Htab[i]);
  }
  // temperature(H) found by walking from a guess (the cell's last
  // temperature: O(1) between evaluations instead of a binary search over
  // the 1 K table); the same bracket, so the same value.
  double temperature_from(double H, double guess) const {
    if (H <= Htab.front()) return 0.0;
    if (H >= Htab.back()) return Tmax;
    size_t i = static_cast<size_t>(std::clamp(guess, 0.0, static_cast<double>(Htab.size() - 2)));
    while (H < Htab[i]) --i;
    while (H >= Htab[i + 1]) ++i;
    return static_cast<double>(i) + (H - Htab[i]) / (Htab[i + 1] - Htab[i]);
  }
  double capacity(double t) const {  // dH/dT = ρ c_app
    const ProcessMaterial& m = opt.material;
    double c = m.specific_heat.at(t);
    if (t > m.solidus && t < m.liquidus) c += m.latent_heat / (m.liquidus - m.solidus);
    return m.density * c;
  }

  void build() {
    const ProcessMaterial& m = opt.material;
    Htab.resize(static_cast<size_t>(Tmax) + 1);
    Htab[0] = 0;
    for (size_t i = 1; i < Htab.size(); ++i) {
      const double a = static_cast<double>(i - 1), b = static_cast<double>(i);
      // Trapezoid on c_p (exact for the piecewise-linear table at integer knots) plus latent heat.
      double dh = 0.5 * (m.specific_heat.at(a) + m.specific_heat.at(b));
      const double lo = std::max(a, m.solidus), hi = std::min(b, m.liquidus);
      if (hi > lo) dh += m.latent_heat * (hi - lo) / (m.liquidus - m.solidus);
      Htab[i] = Htab[i - 1] + m.density * dh;
    }
    const RectilinearGrid& g = sc.grid;
    std::vector<int> node_of(static_cast<size_t>(g.cells()), -1);
    for (long c = 0; c < g.cells(); ++c)
      if (std::isfinite(sc.activation_time[static_cast<size_t>(c)])) {
        node_of[static_cast<size_t>(c)] = static_cast<int>(cells.size());
        cells.push_back(c);
      }
    n = static_cast<int>(cells.size());
    if (n == 0) throw InputError("process: the domain holds no material");
    center.resize(static_cast<size_t>(n));
    volume.resize(static_cast<size_t>(n));
    activation.resize(static_cast<size_t>(n));
    h_start.resize(static_cast<size_t>(n));
    faces.resize(static_cast<size_t>(n));
    ijk.resize(static_cast<size_t>(n));
    for (int p = 0; p < n; ++p) {
      const long c = cells[static_cast<size_t>(p)];
      const int i = static_cast<int>(c % g.nx()), j = static_cast<int>((c / g.nx()) % g.ny()), kk = static_cast<int>(c / (static_cast<long>(g.nx()) * g.ny()));
      ijk[static_cast<size_t>(p)] = {i, j, kk};
      const double dx = g.x[static_cast<size_t>(i) + 1] - g.x[static_cast<size_t>(i)];
      const double dy = g.y[static_cast<size_t>(j) + 1] - g.y[static_cast<size_t>(j)];
      const double dz = g.z[static_cast<size_t>(kk) + 1] - g.z[static_cast<size_t>(kk)];
      center[static_cast<size_t>(p)] = g.center(i, j, kk);
      volume[static_cast<size_t>(p)] = dx * dy * dz;
      activation[static_cast<size_t>(p)] = sc.activation_time[static_cast<size_t>(c)];
      h_start[static_cast<size_t>(p)] = enthalpy(activation[static_cast<size_t>(p)] <= 0 ? opt.initial_temperature : opt.birth_temperature);
      const int di[6] = {-1, 1, 0, 0, 0, 0}, dj[6] = {0, 0, -1, 1, 0, 0}, dk[6] = {0, 0, 0, 0, -1, 1};
      const double area[6] = {dy * dz, dy * dz, dx * dz, dx * dz, dx * dy, dx * dy};
      const double d[6] = {0.5 * dx, 0.5 * dx, 0.5 * dy, 0.5 * dy, 0.5 * dz, 0.5 * dz};
      for (int f = 0; f < 6; ++f) {
        const int a = i + di[f], b = j + dj[f], e = kk + dk[f];
        int nb = -1;
        if (a >= 0 && a < g.nx() && b >= 0 && b < g.ny() && e >= 0 && e < g.nz()) nb = node_of[static_cast<size_t>(g.cell(a, b, e))];
        const char kind = (f == 4 && kk == 0 && sc.bottom_is_plate) ? 1 : 0;
        faces[static_cast<size_t>(p)][static_cast<size_t>(f)] = {nb, static_cast<float>(area[f]), static_cast<float>(d[f]), kind};
      }
    }
    active.assign(static_cast<size_t>(n), 0);
    T.assign(static_cast<size_t>(n), 0);
    k.assign(static_cast<size_t>(n), 0);
    dTdH.assign(static_cast<size_t>(n), 0);
    pdiag.assign(static_cast<size_t>(n), 1);
  }

  // Heat (W) the source puts into cell i: the Goldak density integrated
  // over the cell with 3 × 3 × 3 midpoints (cells far from the source skip).
  // Cells farther than three semi-axes from the source get none of it.
  bool in_reach(size_t i, const Eigen::Vector3d& ps) const {
    const GoldakSource& g = opt.source;
    const Eigen::Vector3d d = center[i] - ps;
    const Eigen::Vector3d h(2 * faces[i][0].d, 2 * faces[i][2].d, 2 * faces[i][4].d);
    return (d.cwiseAbs() - 0.5 * h).maxCoeff() <= 3.0 * std::max({g.a_front, g.a_rear, g.b, g.c});
  }
  double source_power(size_t i, const Eigen::Vector3d& ps, const Eigen::Vector3d& u, const Eigen::Vector3d& nrm, double power) const {
    const GoldakSource& g = opt.source;
    const Eigen::Vector3d d = center[i] - ps;
    const Eigen::Vector3d h(2 * faces[i][0].d, 2 * faces[i][2].d, 2 * faces[i][4].d);
    if (!in_reach(i, ps)) return 0.0;
    double sum = 0;
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) sum += g.density(d + Eigen::Vector3d(a * h.x(), b * h.y(), c * h.z()) / 3.0, u, nrm, power);
    return sum / 27.0 * volume[i];
  }

  // The grid axis a unit vector lies along (0, 1, 2), with its sign; −1
  // when it is along none.
  static int grid_axis(const Eigen::Vector3d& v, double* sign) {
    for (int a = 0; a < 3; ++a)
      if (std::abs(std::abs(v[a]) - 1.0) < 1e-12 && v.cwiseAbs().sum() - std::abs(v[a]) < 1e-12) {
        *sign = v[a] > 0 ? 1.0 : -1.0;
        return a;
      }
    return -1;
  }

  // When the travel direction u and the normal n are grid axes (the AM
  // parts: beads along x or y, the normal z), Goldak's density is a product
  // of one factor per axis — front/rear prefactor and exp(−3ξ²/a²) along u,
  // exp(−3η²/b²) across, exp(−3ζ²/c²) for ζ ≤ 0 along n — so the 3 × 3 × 3
  // midpoint rule of a cell is the product of three 3-point sums, one per
  // grid line: nx + ny + nz sums per evaluation instead of 27 densities
  // per cell near the source (the same quadrature, summed in another
  // order). Fills line_sum; false when the source is not grid-aligned.
  bool separable_source(const Eigen::Vector3d& ps, const Eigen::Vector3d& u, const Eigen::Vector3d& nrm, double power) {
    double su = 0, sn = 0, sc_ = 0;
    const int au = grid_axis(u, &su), an = grid_axis(nrm, &sn);
    const Eigen::Vector3d across = nrm.cross(u);
    const int ac = grid_axis(across, &sc_);
    if (au < 0 || an < 0 || ac < 0) return false;
    const GoldakSource& g = opt.source;
    const double pre = 6.0 * std::sqrt(3.0) * g.efficiency * power / (g.b * g.c * std::numbers::pi * std::sqrt(std::numbers::pi));
    const std::vector<double>* edges[3] = {&sc.grid.x, &sc.grid.y, &sc.grid.z};
    for (int axis = 0; axis < 3; ++axis) {
      const std::vector<double>& e = *edges[axis];
      std::vector<double>& out = line_sum[axis];
      out.assign(e.size() - 1, 0.0);
      for (size_t i = 0; i + 1 < e.size(); ++i) {
        const double h = e[i + 1] - e[i], c0 = 0.5 * (e[i] + e[i + 1]) - ps[axis];
        double sum = 0;
        for (int m = -1; m <= 1; ++m) {
          const double x = c0 + m * h / 3.0;
          if (axis == au) {
            const double xi = su * x;
            const double a = xi >= 0 ? g.a_front : g.a_rear, f = xi >= 0 ? g.f_front : g.f_rear;
            sum += pre * f / a * std::exp(-3 * xi * xi / (a * a));
          } else if (axis == ac) {
            const double eta = sc_ * x;
            sum += std::exp(-3 * eta * eta / (g.b * g.b));
          } else {
            const double zeta = sn * x;
            if (zeta <= 0) sum += std::exp(-3 * zeta * zeta / (g.c * g.c));
          }
        }
        out[i] = sum;
      }
    }
    return true;
  }

  // ydot = f(t, y); y = [H (n), E_in, E_lost].
  // The source at t: its power, position, travel direction and normal, and
  // whether its quadrature is separable (line_sum filled).
  struct SourceAt {
    double power = 0;
    Eigen::Vector3d ps = Eigen::Vector3d::Zero(), u = Eigen::Vector3d::UnitX(), nrm = Eigen::Vector3d::UnitZ();
    bool separable = false;
  };
  SourceAt source_at(double t) {
    SourceAt src;
    src.nrm = sc.source_normal;
    const int seg = sc.source_path.segment_at(t);
    if (seg >= 0) {
      const geometry::PathSegment& s = sc.source_path.segments[static_cast<size_t>(seg)];
      if (s.depositing() && t >= s.t_start && t <= s.t_end) {
        src.power = s.power;
        src.ps = sc.source_path.position(t);
        // The ellipsoid's front axis: the travel direction in the surface's
        // tangent plane (a path climbing a slope moves the source along the
        // surface; its lateral extent must not depend on the slope).
        const Eigen::Vector3d& nrm0 = sc.source_normal;
        const Eigen::Vector3d dir = s.p_end - s.p_start;
        const Eigen::Vector3d tangent = dir - dir.dot(nrm0) * nrm0;
        if (tangent.norm() > 1e-12 * std::max(1e-300, dir.norm())) src.u = tangent.normalized();
        else src.u = nrm0.unitOrthogonal();  // straight down the normal: any tangent
      }
    }
    src.separable = src.power > 0 && separable_source(src.ps, src.u, src.nrm, src.power);
    return src;
  }
  // Heat (W) the source puts into node i (the cell's material present or not).
  double source_into(const SourceAt& src, size_t i) const {
    if (src.power <= 0) return 0.0;
    if (!src.separable) return source_power(i, src.ps, src.u, src.nrm, src.power);
    if (!in_reach(i, src.ps)) return 0.0;
    const auto& c = ijk[i];
    return line_sum[0][static_cast<size_t>(c[0])] * line_sum[1][static_cast<size_t>(c[1])] * line_sum[2][static_cast<size_t>(c[2])] / 27.0 *
           volume[i];
  }

  void rhs(double t, const double* y, double* ydot) {
    const ProcessMaterial& m = opt.material;
    const double Ta = m.ambient;
    const SourceAt src = source_at(t);
#pragma omp parallel for schedule(static)
    for (int p = 0; p < n; ++p) {
      T[static_cast<size_t>(p)] = temperature_from(y[p], T[static_cast<size_t>(p)]);
      k[static_cast<size_t>(p)] = m.conductivity.at(T[static_cast<size_t>(p)]);
    }
    double e_in = 0, e_lost = 0;
    const bool fixed_bottom = opt.bottom == "fixed";
#pragma omp parallel for schedule(static) reduction(+ : e_in, e_lost)
    for (int p = 0; p < n; ++p) {
      const size_t i = static_cast<size_t>(p);
      if (!active[i]) {
        ydot[p] = 0;
        continue;
      }
      const double Ti = T[i], ki = k[i];
      double flux = 0, lost = 0;
      for (int fi = 0; fi < 6; ++fi) {
        const Face& f = faces[i][static_cast<size_t>(fi)];
        if (f.nb >= 0 && active[static_cast<size_t>(f.nb)]) {
          // Conduction to a present neighbour: G = A / (d_i/k_i + d_j/k_j).
          const size_t j = static_cast<size_t>(f.nb);
          const double G = f.area / (f.d / ki + faces[j][static_cast<size_t>(fi ^ 1)].d / k[j]);
          flux += G * (T[j] - Ti);
        } else if (f.kind == 1) {  // the plate's bottom: fixed, or a film in series with the half cell
          lost += fixed_bottom ? f.area * (Ti - opt.bottom_temperature) * ki / f.d
                               : (opt.bottom_convection > 0 ? f.area * (Ti - opt.bottom_temperature) / (f.d / ki + 1.0 / opt.bottom_convection) : 0.0);
        } else {
          // Exposed: convection and radiation, h_eff = h + εσ(T² + T_a²)(T + T_a)
          // (exact: εσ(T⁴ − T_a⁴) = h_rad (T − T_a)), in series with the
          // half cell's conduction to the face.
          const double h_eff = m.convection + m.emissivity * kSigma * (Ti * Ti + Ta * Ta) * (Ti + Ta);
          if (h_eff > 0) lost += f.area * (Ti - Ta) / (f.d / ki + 1.0 / h_eff);
        }
      }
      const double q_src = source_into(src, i);
      ydot[p] = (flux - lost + q_src) / volume[i];
      e_in += q_src;
      e_lost += lost;
    }
    ydot[n] = e_in;
    ydot[n + 1] = e_lost;
  }

  // Jacobi preconditioner: the diagonal of I − γ J.
  void psetup(double gamma) {
    const ProcessMaterial& m = opt.material;
    const bool fixed_bottom = opt.bottom == "fixed";
#pragma omp parallel for schedule(static)
    for (int p = 0; p < n; ++p) {
      const size_t i = static_cast<size_t>(p);
      if (!active[i]) {
        pdiag[i] = 1;
        continue;
      }
      const double Ti = T[i], ki = k[i];
      double dsum = 0;  // ∂(net outflow)/∂T_i
      for (int fi = 0; fi < 6; ++fi) {
        const Face& f = faces[i][static_cast<size_t>(fi)];
        if (f.nb >= 0 && active[static_cast<size_t>(f.nb)]) {
          const size_t j = static_cast<size_t>(f.nb);
          dsum += f.area / (f.d / ki + faces[j][static_cast<size_t>(fi ^ 1)].d / k[j]);
        } else if (f.kind == 1) {
          dsum += fixed_bottom ? f.area * ki / f.d
                               : (opt.bottom_convection > 0 ? f.area / (f.d / ki + 1.0 / opt.bottom_convection) : 0.0);
        } else {
          const double h_eff = m.convection + 4 * m.emissivity * kSigma * Ti * Ti * Ti;
          if (h_eff > 0) dsum += f.area / (f.d / ki + 1.0 / h_eff);
        }
      }
      pdiag[i] = 1 + gamma * dsum / (volume[i] * capacity(Ti));
    }
  }

  ProcessSummary run(const std::function<void(const ProcessFrame&)>& sink, const ProcessFrame* resume, double until,
                     const std::function<void(double, double)>& progress);
};

namespace {

// A non-finite rate is CVODE's recoverable error: it retries with a smaller
// step, and reports a failure (not a hang) when that does not help.
int cv_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* data) {
  static_cast<VoxelSimulator::Impl*>(data)->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  const double* d = N_VGetArrayPointer(ydot);
  const sunindextype len = N_VGetLength(ydot);
  for (sunindextype i = 0; i < len; ++i)
    if (!std::isfinite(d[i])) return 1;
  return 0;
}
int cv_psetup(sunrealtype, N_Vector, N_Vector, sunbooleantype, sunbooleantype* jcur, sunrealtype gamma, void* data) {
  static_cast<VoxelSimulator::Impl*>(data)->psetup(gamma);
  *jcur = SUNTRUE;
  return 0;
}
int cv_psolve(sunrealtype, N_Vector, N_Vector, N_Vector r, N_Vector z, sunrealtype, sunrealtype, int, void* data) {
  auto* s = static_cast<VoxelSimulator::Impl*>(data);
  const double* rv = N_VGetArrayPointer(r);
  double* zv = N_VGetArrayPointer(z);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < s->n; ++i) zv[i] = rv[i] / s->pdiag[static_cast<size_t>(i)];
  zv[s->n] = rv[s->n];
  zv[s->n + 1] = rv[s->n + 1];
  return 0;
}

void check(int flag, const char* call, double t) {
  if (flag < 0)
    throw NumericalError(std::string("process simulation: ") + call + " failed with flag " + std::to_string(flag) + " at t = " +
                         std::to_string(t) + " s");
}

template <typename T>
T* check_ptr(T* p, const char* call) {
  if (p == nullptr) throw NumericalError(std::string("process simulation: ") + call + " returned NULL (out of memory?)");
  return p;
}

// The integrator's handles for one run, freed on every exit.
struct CvodeRun {
  N_Vector y = nullptr, atol = nullptr;
  void* mem = nullptr;
  SUNLinearSolver LS = nullptr;
  CvodeRun() = default;
  CvodeRun(const CvodeRun&) = delete;
  CvodeRun& operator=(const CvodeRun&) = delete;
  ~CvodeRun() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (y) N_VDestroy(y);
    if (atol) N_VDestroy(atol);
  }
};

// A step that will not pass: name the time, the step and the hottest cell.
constexpr double kMinStep = 1e-12;         // s; the runs' steps are 1e-6 s and more
constexpr long kMaxStepsPerWindow = 100000;  // the runs take tens per birth window

}  // namespace

ProcessSummary VoxelSimulator::Impl::run(const std::function<void(const ProcessFrame&)>& sink, const ProcessFrame* resume,
                                         double until, const std::function<void(double, double)>& progress) {
  const double bw = opt.birth_interval;
  const long out_every = std::lround(opt.output_interval / bw);
  const double t_end = until > 0 ? std::min(until, sc.end_time) : sc.end_time;
  const long windows = static_cast<long>(std::ceil(sc.end_time / bw - 1e-9));
  const long last_window = std::min(windows, static_cast<long>(std::ceil(t_end / bw - 1e-9)));
  ProcessSummary sum;
  sum.nodes = n;
  if (!ctx) check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create", 0);
  CvodeRun cv;
  // OpenMP vectors: CVODE's and SPGMR's norms, dot products and linear
  // sums over the ~10⁵ cells were the serial half of a step on two cores.
  const int vector_threads = omp_get_max_threads();
  N_Vector y = cv.y = check_ptr(N_VNew_OpenMP(n + 2, vector_threads, ctx), "N_VNew_OpenMP");
  N_Vector atol = cv.atol = check_ptr(N_VNew_OpenMP(n + 2, vector_threads, ctx), "N_VNew_OpenMP");
  double* yv = N_VGetArrayPointer(y);
  double* av = N_VGetArrayPointer(atol);
  const double atolH = opt.absolute_tolerance * capacity(opt.material.ambient);
  for (int i = 0; i < n; ++i) av[i] = atolH;
  av[n] = av[n + 1] = 1e-3;
  long window0 = 0, frame = 0;
  if (resume) {
    if (static_cast<int>(resume->enthalpy.size()) != n)
      throw InputError("process resume: the checkpoint has " + std::to_string(resume->enthalpy.size()) + " nodes, the scenario " +
                       std::to_string(n));
    std::copy(resume->enthalpy.begin(), resume->enthalpy.end(), yv);
    yv[n] = resume->energy_in;
    yv[n + 1] = resume->energy_lost;
    window0 = std::lround(resume->time / bw);
    frame = resume->index;
  } else {
    for (int i = 0; i < n; ++i) yv[i] = h_start[static_cast<size_t>(i)];
    yv[n] = yv[n + 1] = 0;
  }
  void* mem = cv.mem = check_ptr(CVodeCreate(CV_BDF, ctx), "CVodeCreate");
  SUNLinearSolver LS = cv.LS = check_ptr(SUNLinSol_SPGMR(y, SUN_PREC_LEFT, 5, ctx), "SUNLinSol_SPGMR");
  const double t0 = static_cast<double>(window0) * bw;
  check(CVodeInit(mem, cv_rhs, t0, y), "CVodeInit", t0);
  check(CVodeSetUserData(mem, this), "CVodeSetUserData", t0);
  check(CVodeSVtolerances(mem, opt.relative_tolerance, atol), "CVodeSVtolerances", t0);
  check(CVodeSetLinearSolver(mem, LS, nullptr), "CVodeSetLinearSolver", t0);
  check(CVodeSetPreconditioner(mem, cv_psetup, cv_psolve), "CVodeSetPreconditioner", t0);
  check(CVodeSetMaxNumSteps(mem, kMaxStepsPerWindow), "CVodeSetMaxNumSteps", t0);
  check(CVodeSetMinStep(mem, kMinStep), "CVodeSetMinStep", t0);
  double max_step = opt.max_step;
  if (max_step <= 0) {
    double speed = 0;
    for (const auto& s : sc.source_path.segments)
      if (s.depositing()) speed = std::max(speed, (s.p_end - s.p_start).norm() / std::max(1e-12, s.t_end - s.t_start));
    const double len = std::min({opt.source.a_front, opt.source.b, opt.source.c});
    max_step = speed > 0 ? 0.25 * len / speed : opt.output_interval;
  }
  check(CVodeSetMaxStep(mem, max_step), "CVodeSetMaxStep", t0);
  const auto emit = [&](double t, long index) {
    ProcessFrame f;
    f.time = t;
    f.index = index;
    f.temperature.resize(static_cast<size_t>(n));
    f.enthalpy.assign(yv, yv + n);
    f.energy_in = yv[n];
    f.energy_lost = yv[n + 1];
    for (int i = 0; i < n; ++i)
      f.temperature[static_cast<size_t>(i)] =
          activation[static_cast<size_t>(i)] <= t + 1e-12 ? static_cast<float>(temperature(yv[i])) : std::numeric_limits<float>::quiet_NaN();
    sink(f);
  };
  if (!resume) emit(t0, frame);
  // CVODE's counters restart with every CVodeReInit: accumulate them.
  const auto add_stats = [&] {
    long v = 0;
    CVodeGetNumSteps(mem, &v), sum.steps += v;
    CVodeGetNumRhsEvals(mem, &v), sum.rhs_evals += v;
    CVodeGetNumNonlinSolvIters(mem, &v), sum.newton_iters += v;
    CVodeGetNumLinSolvSetups(mem, &v), sum.linear_setups += v;
    CVodeGetNumLinIters(mem, &v), sum.linear_iters += v;
  };
  bool reinit = false;
  double t = t0;
  for (long w = window0; w < last_window; ++w) {
    const double ta = static_cast<double>(w) * bw, tb = std::min(sc.end_time, static_cast<double>(w + 1) * bw);
    // Cells born by the window's end take part in it (material ahead of the arc).
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      const bool a = activation[static_cast<size_t>(i)] <= tb + 1e-12;
      if (a != static_cast<bool>(active[static_cast<size_t>(i)])) changed = true;
      active[static_cast<size_t>(i)] = a;
    }
    if (changed || reinit) {
      add_stats();
      check(CVodeReInit(mem, ta, y), "CVodeReInit", ta);
      ++sum.restarts;
      reinit = false;
    }
    check(CVodeSetStopTime(mem, tb), "CVodeSetStopTime", ta);
    const int flag = CVode(mem, tb, y, &t, CV_NORMAL);
    if (flag < 0) {
      double h = 0, hottest = -kInf;
      CVodeGetCurrentStep(mem, &h);
      for (int i = 0; i < n; ++i)
        if (active[static_cast<size_t>(i)]) hottest = std::max(hottest, temperature(yv[i]));
      char* name = CVodeGetReturnFlagName(flag);  // malloc'd by SUNDIALS
      const std::string flag_name = name ? name : "?";
      std::free(name);
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "process simulation: CVODE stopped at t = %.6g s (window %.6g–%.6g s) with flag %d (%s), step %.3g s, hottest "
                    "cell %.6g K: the heat input or the material makes the problem too stiff or not finite "
                    "(is the power reasonable?)",
                    t, ta, tb, flag, flag_name.c_str(), h, hottest);
      throw NumericalError(buf);
    }
    t = tb;
    if ((w + 1) % out_every == 0 || w + 1 == windows) {
      emit(t, ++frame);
      reinit = true;  // restart from the stored state, so that a resumed run is identical
    }
    if (progress) progress(t, t_end);
  }
  add_stats();
  sum.time = t;
  sum.energy_in = yv[n];
  sum.energy_lost = yv[n + 1];
  for (int i = 0; i < n; ++i)
    if (activation[static_cast<size_t>(i)] <= t + 1e-12) {
      sum.energy_stored += volume[static_cast<size_t>(i)] * (yv[i] - h_start[static_cast<size_t>(i)]);
      sum.peak_temperature = std::max(sum.peak_temperature, temperature(yv[i]));
    }
  sum.frames = frame + 1;
  return sum;
}

VoxelSimulator::VoxelSimulator(ProcessScenario scenario, const ProcessOptions& options) : impl_(std::make_unique<Impl>()) {
  options.validate();
  if (static_cast<long>(scenario.activation_time.size()) != scenario.grid.cells())
    throw InputError("process: one activation time per cell expected");
  impl_->sc = std::move(scenario);
  impl_->opt = options;
  impl_->build();
}
VoxelSimulator::~VoxelSimulator() {
  if (impl_ && impl_->ctx) SUNContext_Free(&impl_->ctx);
}
const std::vector<long>& VoxelSimulator::node_cells() const { return impl_->cells; }
const ProcessScenario& VoxelSimulator::scenario() const { return impl_->sc; }
Eigen::Matrix<double, Eigen::Dynamic, 3> VoxelSimulator::node_positions() const {
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(impl_->n, 3);
  for (int i = 0; i < impl_->n; ++i) P.row(i) = impl_->center[static_cast<size_t>(i)].transpose();
  return P;
}
std::vector<double> VoxelSimulator::node_activation() const { return impl_->activation; }
std::vector<double> VoxelSimulator::source_powers(double t) {
  const Impl::SourceAt src = impl_->source_at(t);
  std::vector<double> q(static_cast<size_t>(impl_->n));
  for (size_t i = 0; i < q.size(); ++i) q[i] = impl_->source_into(src, i);
  return q;
}
ProcessSummary VoxelSimulator::run(const std::function<void(const ProcessFrame&)>& sink, const ProcessFrame* resume_from,
                                   double until, const std::function<void(double, double)>& progress) {
  return impl_->run(sink, resume_from, until, progress);
}
double VoxelSimulator::enthalpy(double T) const { return impl_->enthalpy(T); }
double VoxelSimulator::temperature(double H) const { return impl_->temperature(H); }

TableGrid table_grid(const VoxelSimulator& sim) {
  const RectilinearGrid& g = sim.scenario().grid;
  TableGrid t;
  for (int i = 0; i < g.nx(); ++i) t.x.push_back(0.5 * (g.x[static_cast<size_t>(i)] + g.x[static_cast<size_t>(i) + 1]));
  for (int j = 0; j < g.ny(); ++j) t.y.push_back(0.5 * (g.y[static_cast<size_t>(j)] + g.y[static_cast<size_t>(j) + 1]));
  for (int k = 0; k < g.nz(); ++k) t.z.push_back(0.5 * (g.z[static_cast<size_t>(k)] + g.z[static_cast<size_t>(k) + 1]));
  t.node_of_cell.assign(static_cast<size_t>(g.cells()), -1);
  const auto& cells = sim.node_cells();
  for (size_t n = 0; n < cells.size(); ++n) t.node_of_cell[static_cast<size_t>(cells[n])] = static_cast<int>(n);
  return t;
}

}  // namespace fieldsense::runner::process
