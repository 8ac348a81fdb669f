// The ground-truth process ("Robot A's world", docs/ground_truth.md): a
// finite-volume heat simulation on a rectilinear voxel grid — element
// birth along the tool path, a Goldak double-ellipsoid source, k(T) and
// c_p(T) tables with latent heat (enthalpy form), convection and nonlinear
// radiation on the faces exposed at each moment — integrated by SUNDIALS
// CVODE (BDF, SPGMR with a Jacobi preconditioner). Deliberately finer than,
// and different in structure from, the estimator's model.
#pragma once

#include <algorithm>

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/tool_path.h"
#include "fieldsense/options.h"

namespace fieldsense::runner::process {

/// A property as a piecewise-linear function of temperature (constant
/// beyond the ends).
struct PropertyTable {
  std::vector<double> T, value;  ///< K, ascending; the property
  double at(double t) const;
  void validate(const std::string& key) const;  ///< positive, finite, ascending
  static PropertyTable constant(double v) { return {{300.0}, {v}}; }
};

struct ProcessMaterial {
  double density = 7900;  ///< kg/m³
  /// 316L-like (Mills, "Recommended values of thermophysical properties for
  /// selected commercial alloys", 2002, rounded): W/(m·K) and J/(kg·K).
  PropertyTable conductivity{{300, 500, 800, 1200, 1658, 1723}, {14.0, 17.0, 21.0, 26.0, 30.0, 30.0}};
  PropertyTable specific_heat{{300, 600, 900, 1200, 1658, 1723}, {470, 540, 590, 630, 670, 770}};
  double solidus = 1658, liquidus = 1723;  ///< K
  double latent_heat = 2.7e5;              ///< J/kg, released between solidus and liquidus
  double emissivity = 0.7;                 ///< 0 switches radiation off
  double convection = 15;                  ///< h, W/(m²·K)
  double ambient = 300;                    ///< K
  /// The config keys under process.material, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("density", o.density, 100.0, 30000.0);
    v.field("conductivity_T", o.conductivity.T, 0.0, 1e5, true);
    v.field("conductivity", o.conductivity.value, 0.0, 1e4, true);
    v.field("specific_heat_T", o.specific_heat.T, 0.0, 1e5, true);
    v.field("specific_heat", o.specific_heat.value, 0.0, 1e5, true);
    v.field("solidus", o.solidus, 1.0, 1e4);
    v.field("liquidus", o.liquidus, 1.0, 1e4);
    v.field("latent_heat", o.latent_heat, 0.0, 1e8);
    v.field("emissivity", o.emissivity, 0.0, 1.0);
    v.field("convection", o.convection, 0.0, 1e5);
    v.field("ambient_temperature", o.ambient, 1.0, 2000.0);
  }
  /// The keys' ranges, then the tables (ascending, as long as their
  /// values) and liquidus > solidus.
  void validate() const;
};

/// The simulator's physics, as a number in the ground-truth cache's key: a
/// change of what it computes for the same inputs bumps it, so that cached
/// tables made by an earlier version are simulated again (2: the source's
/// axes follow the path's tangent on slopes).
inline constexpr int kTruthModelVersion = 2;

/// Goldak double ellipsoid: q = 6√3 f η P / (a b c π√π) exp(−3ξ²/a² − 3η²/b² − 3ζ²/c²),
/// (a, f) = (a_front, f_front) ahead of the source (ξ ≥ 0), (a_rear, f_rear)
/// behind, only below the surface point (ζ ≤ 0): integrates to η P.
struct GoldakSource {
  double efficiency = 0.8;   ///< η: arc efficiency of wire-arc deposition
  double a_front = 0.002, a_rear = 0.004;  ///< m, along travel
  double b = 0.002;          ///< m, half-width (bead width / 2)
  double c = 0.0015;         ///< m, depth (one layer)
  double f_front = 0.6, f_rear = 1.4;
  /// W/m³ at offset d from the source point; u the unit travel direction in
  /// the surface's tangent plane (⊥ n), n the unit surface normal.
  double density(const Eigen::Vector3d& d, const Eigen::Vector3d& u, const Eigen::Vector3d& n, double power) const;
  /// The config keys under process.source, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("efficiency", o.efficiency, 0.0, 1.0, true);
    v.field("a_front", o.a_front, 0.0, 1.0, true);
    v.field("a_rear", o.a_rear, 0.0, 1.0, true);
    v.field("b", o.b, 0.0, 1.0, true);
    v.field("c", o.c, 0.0, 1.0, true);
    v.field("f_front", o.f_front, 0.0, 2.0, true);
    v.field("f_rear", o.f_rear, 0.0, 2.0, true);
  }
  /// The keys' ranges, then f_front + f_rear = 2.
  void validate() const;
};

/// Cell edges of a rectilinear grid, m.
struct RectilinearGrid {
  std::vector<double> x, y, z;
  int nx() const { return static_cast<int>(x.size()) - 1; }
  int ny() const { return static_cast<int>(y.size()) - 1; }
  int nz() const { return static_cast<int>(z.size()) - 1; }
  long cells() const { return static_cast<long>(nx()) * ny() * nz(); }
  long cell(int i, int j, int k) const { return (static_cast<long>(k) * ny() + j) * nx() + i; }
  Eigen::Vector3d center(int i, int j, int k) const;
};

/// What is simulated: the grid, when each cell's material exists (+inf:
/// never; ≤ 0: from the start), the heat source's path (the torch, or a
/// laser spot) with its power, and the surface normal the source heats along.
struct ProcessScenario {
  std::string kind;  ///< "am_part", "box", "mesh"
  RectilinearGrid grid;
  std::vector<double> activation_time;  ///< per cell
  geometry::ToolPath source_path;       ///< power per segment (0: off)
  Eigen::Vector3d source_normal = Eigen::Vector3d::UnitZ();
  double end_time = 0;                  ///< s
  bool bottom_is_plate = true;          ///< the grid's bottom faces carry the plate's boundary condition
};

struct ProcessOptions {
  double voxel = 0.001;     ///< in-plane edge near the part, m
  double voxel_z = 0;       ///< part cells' height, m; 0: layer height / 2
  double growth = 1.5;      ///< ratio of consecutive cells away from the part (substrate)
  ProcessMaterial material;
  GoldakSource source;
  double initial_temperature = 300;  ///< K
  double birth_temperature = 300;    ///< K: wire fed at ambient, melted by the source
  std::string bottom = "convective"; ///< plate bottom: "convective" (h_bottom) or "fixed" (T_bottom)
  double bottom_convection = 15;     ///< W/(m²·K)
  double bottom_temperature = 300;   ///< K
  double output_interval = 0.6;      ///< s between stored frames
  double birth_interval = 0.1;       ///< s: cells born in a window join together (one CVODE restart)
  double max_step = 0;               ///< s; 0: (source length / speed) / 4
  double cool_down = 0;              ///< s simulated after the path ends
  double relative_tolerance = 1e-4;
  double absolute_tolerance = 0.01;  ///< K (scaled to enthalpy)
  /// The config keys under process, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("voxel", o.voxel, 0.0, 1.0, true);
    v.field("voxel_z", o.voxel_z, 0.0, 1.0);
    v.field("growth", o.growth, 1.0, 3.0);
    v.begin_section("material");
    ProcessMaterial::fields(v, o.material);
    v.end_section();
    v.begin_section("source");
    GoldakSource::fields(v, o.source);
    v.end_section();
    v.field("initial_temperature", o.initial_temperature, 1.0, 6000.0);
    v.field("birth_temperature", o.birth_temperature, 1.0, 6000.0);
    static const std::set<std::string> kBottoms = {"convective", "fixed"};
    v.field("bottom", o.bottom, kBottoms);
    v.field("bottom_convection", o.bottom_convection, 0.0, 1e5);
    v.field("bottom_temperature", o.bottom_temperature, 1.0, 6000.0);
    v.field("output_interval", o.output_interval, 0.0, 1e6, true);
    v.field("birth_interval", o.birth_interval, 0.0, 1e6, true);
    v.field("max_step", o.max_step, 0.0, 1e6);
    v.field("cool_down", o.cool_down, 0.0, 1e7);
    v.field("relative_tolerance", o.relative_tolerance, 0.0, 1.0, true);
    v.field("absolute_tolerance", o.absolute_tolerance, 0.0, 1e6, true);
  }
  /// The keys' ranges ("process.<key> = v: must be ..."), then the
  /// material's and source's rules and output_interval a multiple of
  /// birth_interval.
  void validate() const;
};

/// The AM part on its substrate plate: fine cells over the part, growing
/// cells toward the plate's edges and bottom; part cells born when the
/// deposit covers their centre.
ProcessScenario am_part_scenario(const geometry::AmPart& part, const ProcessOptions& options);
/// A block [lo, hi], all present, with an optional straight moving source
/// from `from` to `to` at `speed` with `power` (power 0: no source) for
/// `duration` s. Cells of size h inside `fine` (default: everywhere),
/// growing by `growth` outside it.
ProcessScenario box_scenario(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double h, double duration,
                             double power = 0, const Eigen::Vector3d& from = {}, const Eigen::Vector3d& to = {},
                             double speed = 0, double growth = 1.0, const Eigen::AlignedBox3d& fine = {});
/// A closed mesh voxelized on uniform cells `h` (cells whose centre is
/// inside), heated by a spot moving over its top along x (ray-cast onto the
/// surface from above) at `speed` with `power`, for `duration` s.
ProcessScenario mesh_scenario(const geometry::TriangleMesh& mesh, double h, double duration, double power, double speed);

/// Totals of a run: energy balance (J) and CVODE work.
struct ProcessSummary {
  double time = 0;
  double energy_in = 0;      ///< absorbed from the source
  double energy_lost = 0;    ///< convection + radiation + the plate bottom
  double energy_stored = 0;  ///< Σ V (H − H at birth) over the present cells
  double peak_temperature = 0;
  long steps = 0, rhs_evals = 0, newton_iters = 0, linear_setups = 0, linear_iters = 0, restarts = 0;
  long nodes = 0, frames = 0;
  /// (in − lost − stored) relative to the largest of the three (the input
  /// alone is 0 without a source); 0 when all three are below 1 µJ.
  double balance_error() const {
    const double scale = std::max({std::abs(energy_in), std::abs(energy_lost), std::abs(energy_stored)});
    return scale < 1e-6 ? 0.0 : (energy_in - energy_lost - energy_stored) / scale;
  }
};

/// One stored frame: the time and the temperature of every node (NaN where
/// the cell does not exist yet), plus the exact state to resume from.
struct ProcessFrame {
  double time = 0;
  std::vector<float> temperature;
  std::vector<double> enthalpy;  ///< J/m³, checkpoint
  double energy_in = 0, energy_lost = 0;
  long index = 0;                ///< frame number (0: the initial state)
};

/// Runs the simulation from `resume_from` (or from the start) up to
/// `until` (≤ 0: the scenario's end), calling `sink` at every output time
/// (including t = 0 when starting fresh) and `progress(t, t_end)` after each
/// birth window.
class VoxelSimulator {
 public:
  VoxelSimulator(ProcessScenario scenario, const ProcessOptions& options);
  ~VoxelSimulator();
  /// Cells that ever hold material, in cell order: the table's nodes.
  const std::vector<long>& node_cells() const;
  Eigen::Matrix<double, Eigen::Dynamic, 3> node_positions() const;
  std::vector<double> node_activation() const;
  /// W per node: the heat the source puts into each node's cell at t (the
  /// Goldak density integrated with 3 × 3 × 3 midpoints, as the
  /// simulation does), whether or not the cell's material exists yet.
  std::vector<double> source_powers(double t);
  const ProcessScenario& scenario() const;
  ProcessSummary run(const std::function<void(const ProcessFrame&)>& sink, const ProcessFrame* resume_from = nullptr,
                     double until = 0, const std::function<void(double, double)>& progress = {});
  /// Enthalpy of the material at T (J/m³) and its inverse.
  double enthalpy(double T) const;
  double temperature(double H) const;

  struct Impl;  ///< implementation (public for the CVODE callbacks)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace fieldsense::runner::process
