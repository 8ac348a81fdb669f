// `fieldsense inspect controlpoints|view|part|refine`: look at what the
// estimator will work on before running anything (docs/geometry.md).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <ostream>

#include <spdlog/logger.h>

#include "commands.h"
#include "log.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/sensing/camera.h"
#include "fieldsense/sensing/visibility.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/io/vtk_writer.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {
namespace {

using nlohmann::json;

json rows_json(const geometry::Vertices& v) {
  json a = json::array();
  for (int i = 0; i < v.rows(); ++i) a.push_back({v(i, 0), v(i, 1), v(i, 2)});
  return a;
}

json quality_json(const geometry::ControlPointQuality& q) {
  return {{"count", q.count},
          {"spacing_min_m", q.spacing_min},
          {"spacing_median_m", q.spacing_median},
          {"spacing_max_m", q.spacing_max},
          {"coverage_m", q.coverage}};
}

// The mesh and its control points in one .vtp: mesh vertices carry
// control_point = -1, kind = 0; control points kind 1 (surface) / 2 (interior).
VtkPolyData mesh_and_points(const geometry::TriangleMesh& mesh, const geometry::ControlPointSet& cp) {
  VtkPolyData d;
  d.add_mesh(mesh);
  d.add_points(cp.p_WP);
  VtkArray index{"control_point", 1, true, {}}, kind{"kind", 1, true, {}}, normal{"normal", 3, false, {}};
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    index.values.push_back(-1);
    kind.values.push_back(0);
    for (int c = 0; c < 3; ++c) normal.values.push_back(0);
  }
  for (int i = 0; i < cp.size(); ++i) {
    index.values.push_back(i);
    kind.values.push_back(cp.kind[static_cast<size_t>(i)] == geometry::PointKind::kSurface ? 1 : 2);
    for (int c = 0; c < 3; ++c) normal.values.push_back(cp.normal(i, c));
  }
  d.point_data = {index, kind, normal};
  return d;
}

// The options every mesh-reading subcommand shares, and the read itself
// (warnings go to stderr).
struct MeshArgs {
  std::string mesh, units = "m";
  double scale = 1.0;
  void add_to(CLI::App* cmd) {
    cmd->add_option("MESH", mesh, "Mesh file (.obj .ply .stl .off)")->required();
    cmd->add_option("--scale", scale, "Scale factor applied after the unit conversion")->check(finite_positive());
    cmd->add_option("--units", units, "Units of the mesh file")->check(CLI::IsMember({"m", "cm", "mm", "um", "in"}));
  }
  geometry::MeshReadResult read(spdlog::logger& log) const {
    geometry::MeshReadOptions ro;
    ro.scale = scale;
    ro.units = units;
    geometry::MeshReadResult r = geometry::read_mesh(mesh, ro);
    for (const auto& w : r.report.warnings) log.warn(w);
    return r;
  }
};

// The count when none is given: a third of the vertices, at most 300 — a
// guide, so any count the grid reaches within a factor of two is taken (a
// coarse mesh jumps from 1 point to all its corners).
void set_default_count(geometry::BoundingBoxSelectionOptions& so, const geometry::TriangleMesh& mesh) {
  so.target_count = std::max(1, std::min(300, mesh.num_vertices() / 3));
  so.count_tolerance = 0.99;
}

}  // namespace

void add_inspect_command(CLI::App& app, CommandContext& ctx) {
  CLI::App* inspect = app.add_subcommand("inspect", "Inspect geometry and the config: control points, the AM part, mesh refinement, the config keys");
  inspect->require_subcommand(1);

  // --- controlpoints ------------------------------------------------------
  struct CpArgs : MeshArgs {
    std::string out, manual;
    int count = 0;
    double spacing = 0, interior_spacing = 0, merge_fraction = -1, manual_tolerance = 1e-3;
    bool interior = false, json = false;
  };
  auto cp_args = std::make_shared<CpArgs>();
  CLI::App* cp = inspect->add_subcommand("controlpoints", "Select control points on a mesh (Sehr et al. §III-A)");
  cp_args->add_to(cp);
  auto* count = cp->add_option("--count", cp_args->count, "Target number of surface control points (±10%)")->check(CLI::Range(1, 100000000));
  auto* spacing = cp->add_option("--spacing", cp_args->spacing, "Bounding-box grid spacing (m, after scaling)")->check(finite_positive());
  count->excludes(spacing);
  cp->add_flag("--interior", cp_args->interior, "Add an interior lattice (closed meshes only)");
  cp->add_option("--interior-spacing", cp_args->interior_spacing, "Interior lattice spacing (m); default: the median surface spacing")->check(finite_positive());
  cp->add_option("--merge-fraction", cp_args->merge_fraction,
                 "Merge radius / grid spacing (0 = the paper exactly; default 0.8)")->check(finite_in(0.0, 1.0));
  cp->add_option("--manual", cp_args->manual, "CSV of extra points x,y,z[,label] in metres");
  cp->add_option("--manual-tolerance", cp_args->manual_tolerance, "Distance (m) within which a manual point is on the surface")->check(finite_non_negative());
  cp->add_option("-o,--output", cp_args->out, "Write mesh + points as VTK XML PolyData (.vtp)");
  cp->add_flag("--json", cp_args->json, "Print points, vertex ids, normals, kinds and quality as JSON");
  cp->callback([&ctx, cp_args] {
    ctx.action = [&ctx, cp_args] {
      const CpArgs& a = *cp_args;
      const geometry::MeshReadResult r = a.read(*ctx.log);
      geometry::BoundingBoxSelectionOptions so;
      so.target_count = a.count;
      so.spacing = a.spacing;
      if (a.count == 0 && a.spacing == 0) set_default_count(so, r.mesh);
      if (a.merge_fraction >= 0) so.merge_fraction = a.merge_fraction;
      geometry::BoundingBoxSelectionSummary summary;
      geometry::ControlPointSet points = geometry::select_bounding_box(r.mesh, so, &summary);
      if (a.interior) {
        const double h = a.interior_spacing > 0 ? a.interior_spacing : geometry::quality(points, r.mesh).spacing_median;
        points.append(geometry::interior_lattice(r.mesh, h));
      }
      if (!a.manual.empty()) points.append(geometry::read_manual_points(a.manual, r.mesh, a.manual_tolerance));
      const geometry::ControlPointQuality q = geometry::quality(points, r.mesh);
      if (!a.out.empty()) write_vtp(a.out, mesh_and_points(r.mesh, points));
      if (a.json) {
        json j;
        j["points"] = rows_json(points.p_WP);
        j["vertex_ids"] = points.vertex_id;
        j["normals"] = rows_json(points.normal);
        json kinds = json::array();
        for (auto k : points.kind) kinds.push_back(geometry::to_string(k));
        j["kind"] = kinds;
        j["quality"] = quality_json(q);
        j["selection"] = {{"target_count_given", summary.target_count_given},
                          {"grid_spacing_used_m", summary.spacing_used},
                          {"grid_samples", summary.grid_samples},
                          {"iterations", summary.iterations}};
        ctx.out << j.dump() << "\n";
      } else {
        ctx.out << a.mesh << ": " << r.mesh.num_vertices() << " vertices, " << r.mesh.num_faces() << " faces\n"
                << points.size() << " control points; spacing min/median/max " << q.spacing_min << " / "
                << q.spacing_median << " / " << q.spacing_max << " m; coverage " << q.coverage << " m\n";
        if (!a.out.empty()) ctx.out << "wrote " << a.out << "\n";
      }
      return 0;
    };
  });

  // --- view ---------------------------------------------------------------
  struct ViewArgs : MeshArgs {
    std::vector<double> eye, target, up{0, 0, 1};
    std::string visibility = "raycast", out;
    int count = 0;
    double gbar = 0.1, max_incidence = 75;
    bool json = false;
  };
  auto view_args = std::make_shared<ViewArgs>();
  CLI::App* view = inspect->add_subcommand("view", "The control points a camera at EYE looking at TARGET observes (docs/sensing.md)");
  view_args->add_to(view);
  view->add_option("--eye", view_args->eye, "Camera position x,y,z (m, after scaling)")->required()->delimiter(',')->expected(3)->check(finite_number());
  view->add_option("--target", view_args->target, "Point looked at x,y,z (m)")->required()->delimiter(',')->expected(3)->check(finite_number());
  view->add_option("--up", view_args->up, "Image up direction x,y,z (default 0,0,1)")->delimiter(',')->expected(3)->check(finite_number());
  view->add_option("--count", view_args->count, "Target number of surface control points (±10%)")->check(CLI::Range(1, 100000000));
  view->add_option("--visibility", view_args->visibility, "raycast (default: frustum, facing, Embree occlusion) or paper (Algorithm 2)")
      ->check(CLI::IsMember({"raycast", "paper"}));
  view->add_option("--gbar", view_args->gbar, "Paper rule: slice half-width fraction ḡ in (0, 0.5]")->check(finite_in(0.0, 0.5, true));
  view->add_option("--max-incidence", view_args->max_incidence, "Raycast: largest angle between normal and view direction (deg)")->check(finite_in(0.0, 90.0, true));
  view->add_option("-o,--output", view_args->out, "Write mesh + points with a `visible` flag as VTK XML PolyData (.vtp)");
  view->add_flag("--json", view_args->json, "Print points, normals and the visible indices as JSON");
  view->callback([&ctx, view_args] {
    ctx.action = [&ctx, view_args] {
      const ViewArgs& a = *view_args;
      const geometry::MeshReadResult r = a.read(*ctx.log);
      geometry::BoundingBoxSelectionOptions so;
      if (a.count > 0) so.target_count = a.count;
      else set_default_count(so, r.mesh);
      const geometry::ControlPointSet points = geometry::select_bounding_box(r.mesh, so);
      const Eigen::Vector3d eye(a.eye[0], a.eye[1], a.eye[2]), target(a.target[0], a.target[1], a.target[2]),
          up(a.up[0], a.up[1], a.up[2]);
      const Eigen::Isometry3d X_WC = sensing::look_at(eye, target, up);
      const sensing::PinholeCamera camera = sensing::PinholeCamera::ir_default();
      std::vector<int> visible;
      if (a.visibility == "paper") {
        visible = sensing::paper_visibility(points.p_WP, sensing::paper_from_optical(X_WC), a.gbar);
      } else {
        sensing::RaycastOptions ro;
        ro.max_incidence_deg = a.max_incidence;
        ro.surface_tolerance = 1e-6 * std::max(1.0, geometry::bounding_box(r.mesh).sizes().maxCoeff());
        visible = sensing::raycast_visibility(sensing::RaycastScene(r.mesh), points.p_WP, points.normal, X_WC, camera, ro).indices;
      }
      if (!a.out.empty()) {
        VtkPolyData d = mesh_and_points(r.mesh, points);
        VtkArray flag{"visible", 1, true, std::vector<double>(static_cast<size_t>(r.mesh.num_vertices() + points.size()), 0.0)};
        for (int i : visible) flag.values[static_cast<size_t>(r.mesh.num_vertices() + i)] = 1;
        d.point_data.push_back(flag);
        write_vtp(a.out, d);
      }
      if (a.json) {
        json j;
        j["points"] = rows_json(points.p_WP);
        j["vertex_ids"] = points.vertex_id;
        j["normals"] = rows_json(points.normal);
        j["visible"] = visible;
        j["visibility"] = a.visibility;
        j["camera"] = {{"width", camera.width}, {"height", camera.height}, {"fx", camera.fx}, {"fy", camera.fy},
                       {"cx", camera.cx}, {"cy", camera.cy}, {"near_m", camera.near}, {"far_m", camera.far}};
        json pose = json::array();
        for (int i = 0; i < 4; ++i) pose.push_back({X_WC(i, 0), X_WC(i, 1), X_WC(i, 2), X_WC(i, 3)});
        j["X_WC"] = pose;
        ctx.out << j.dump() << "\n";
      } else {
        ctx.out << a.mesh << ": " << points.size() << " control points, " << visible.size() << " visible from (" << eye.transpose()
                << ") looking at (" << target.transpose() << ") [" << a.visibility << "]\n";
        if (!a.out.empty()) ctx.out << "wrote " << a.out << "\n";
      }
      return 0;
    };
  });

  // --- part ---------------------------------------------------------------
  struct PartArgs {
    std::string config, out, scan_path;
    std::vector<std::string> set;
    double time = -1;
    bool json = false;
  };
  auto part_args = std::make_shared<PartArgs>();
  CLI::App* part = inspect->add_subcommand("part", "The scenario's part: the AM tool path, deposit and control points, or a mesh part's mesh and control points");
  part->add_option("CONFIG", part_args->config, "Scenario YAML (default: the embedded default scenario)");
  part->add_option("--set", part_args->set, "Override a config key: key.path=value (repeatable)");
  part->add_option("--time", part_args->time, "Show the part at this time (s); default: finished")->check(finite_non_negative());
  part->add_option("--scan-path", part_args->scan_path, "Write the tool path in the scan-path format");
  part->add_option("-o,--output", part_args->out, "Write deposit + control points as VTK XML PolyData (.vtp)");
  part->add_flag("--json", part_args->json, "Print the part as JSON");
  part->callback([&ctx, part_args] {
    ctx.action = [&ctx, part_args] {
      const PartArgs& a = *part_args;
      const ScenarioConfig config = load_scenario(a.config, a.set);
      if (config.part_kind == PartKind::kMesh) {
        // A mesh part: its mesh as the scenario places it and its control
        // points (no deposition, so no layers or tool path to show).
        if (!a.scan_path.empty())
          throw InputError("inspect part --scan-path: " + config.name + " is a mesh part (part.kind = mesh): it has no deposition tool path");
        const std::unique_ptr<ScenarioPart> sp = make_scenario_part(config);
        const geometry::ControlPointSet& points = sp->points();
        const double t = a.time >= 0 ? a.time : sp->end_time();
        int surface = 0;
        for (auto k : points.kind) surface += k == geometry::PointKind::kSurface;
        if (!a.out.empty()) write_vtp(a.out, mesh_and_points(scenario_mesh(config.mesh), points));
        if (a.json) {
          json j;
          j["time_s"] = t;
          j["end_time_s"] = sp->end_time();
          j["mesh_file"] = config.mesh.file;
          j["points"] = rows_json(points.p_WP);
          json kinds = json::array();
          for (auto k : points.kind) kinds.push_back(geometry::to_string(k));
          j["kind"] = kinds;
          ctx.out << j.dump() << "\n";
        } else {
          ctx.out << "part '" << config.name << "': mesh " << config.mesh.file << ", " << points.size() << " control points (" << surface
                  << " surface, " << points.size() - surface << " interior), the spot's path over " << sp->end_time() << " s\n";
          if (!a.out.empty()) ctx.out << "wrote " << a.out << "\n";
        }
        return 0;
      }
      const geometry::AmPart p = geometry::make_am_part(config.part);
      const double t = a.time >= 0 ? a.time : p.path.end_time();
      if (!a.scan_path.empty()) geometry::write_scan_path(a.scan_path, p.rows, "scenario " + config.name);
      if (!a.out.empty()) {
        VtkPolyData d;
        d.add_mesh(p.deposited_mesh(t, true));
        const int mesh_points = static_cast<int>(d.points.rows());
        d.add_points(p.points.p_WP);
        VtkArray layer{"layer", 1, true, {}}, bead{"bead", 1, true, {}}, tdep{"deposition_time", 1, false, {}},
            ext{"exterior", 1, true, {}}, dep{"deposited", 1, true, {}};
        for (int v = 0; v < mesh_points; ++v) {
          for (VtkArray* arr : {&layer, &bead, &ext, &dep}) arr->values.push_back(-1);
          tdep.values.push_back(std::nan(""));
        }
        for (int i = 0; i < p.points.size(); ++i) {
          layer.values.push_back(p.layer[static_cast<size_t>(i)]);
          bead.values.push_back(p.bead[static_cast<size_t>(i)]);
          tdep.values.push_back(p.deposition_time[static_cast<size_t>(i)]);
          dep.values.push_back(p.deposited(i, t));
          ext.values.push_back(p.exterior(i, t));
        }
        d.point_data = {layer, bead, tdep, ext, dep};
        write_vtp(a.out, d);
      }
      int deposited = 0, exterior = 0;
      for (int i = 0; i < p.points.size(); ++i)
        if (p.deposited(i, t)) {
          ++deposited;
          exterior += p.exterior(i, t);
        }
      if (a.json) {
        json j;
        j["time_s"] = t;
        j["end_time_s"] = p.path.end_time();
        j["layers"] = p.path.num_layers();
        j["beads_per_layer"] = config.part.beads_per_layer;
        j["ribs"] = config.part.ribs;
        j["deposited_volume_m3"] = p.deposited_volume(t);
        j["final_volume_m3"] = p.final_volume();
        j["points"] = rows_json(p.points.p_WP);
        j["layer"] = p.layer;
        j["bead"] = p.bead;
        j["deposition_time_s"] = p.deposition_time;
        json kinds = json::array();
        for (int i = 0; i < p.points.size(); ++i)
          kinds.push_back(!p.deposited(i, t) ? "not_deposited" : p.exterior(i, t) ? "exterior" : "interior");
        j["kind"] = kinds;
        ctx.out << j.dump() << "\n";
      } else {
        ctx.out << "part '" << config.name << "': " << p.path.num_layers() << " layers × " << config.part.beads_per_layer << " beads"
                << (config.part.ribs > 0 ? " and " + std::to_string(config.part.ribs) + (config.part.ribs > 1 ? " ribs" : " rib") : "")
                << ", built in " << p.path.end_time() << " s\n"
                << "at t = " << t << " s: " << deposited << " of " << p.points.size() << " control points deposited ("
                << exterior << " exterior), deposited volume " << p.deposited_volume(t) << " m³ of "
                << p.final_volume() << " m³\n";
        if (!a.out.empty()) ctx.out << "wrote " << a.out << "\n";
        if (!a.scan_path.empty()) ctx.out << "wrote " << a.scan_path << "\n";
      }
      return 0;
    };
  });

  // --- refine -------------------------------------------------------------
  struct RefineArgs : MeshArgs {
    std::string out, scheme = "loop";
    int levels = 1;
  };
  CLI::App* keys = inspect->add_subcommand("keys", "Every config key with its default and range, as the tables of docs/config.md (Markdown)");
  keys->callback([&ctx] {
    ctx.action = [&ctx] {
      ctx.out << "| key | default | range |\n|---|---|---|\n";
      for (const ConfigKey& k : scenario_keys()) ctx.out << "| `" << k.path << "` | " << k.value << " | " << k.range << " |\n";
      return 0;
    };
  });

  auto ref_args = std::make_shared<RefineArgs>();
  CLI::App* refine = inspect->add_subcommand("refine", "Subdivide a mesh (Loop or midpoint) and write it");
  ref_args->add_to(refine);
  refine->add_option("-o,--output", ref_args->out, "Output mesh (.obj .ply .stl .off)")->required();
  refine->add_option("-n,--levels", ref_args->levels, "Subdivision levels (each ×4 faces)")->check(CLI::Range(0, 8));
  refine->add_option("--scheme", ref_args->scheme, "loop | midpoint")->check(CLI::IsMember({"loop", "midpoint"}));
  refine->callback([&ctx, ref_args] {
    ctx.action = [&ctx, ref_args] {
      const RefineArgs& a = *ref_args;
      const geometry::MeshReadResult r = a.read(*ctx.log);
      const geometry::TriangleMesh m = geometry::subdivide(
          r.mesh, a.levels, a.scheme == "loop" ? geometry::SubdivisionScheme::kLoop : geometry::SubdivisionScheme::kMidpoint);
      geometry::write_mesh(a.out, m);
      ctx.out << "wrote " << a.out << ": " << m.num_vertices() << " vertices, " << m.num_faces() << " faces\n";
      return 0;
    };
  });
}

}  // namespace fieldsense::runner
