// fieldsense.geometry: meshes, control points, the AM part, tool paths and
// neighbourhood graphs. Arrays of points are (n, 3) float64 in m, world
// frame; what an object owns is returned as a read-only view of its memory.
#include "common.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/geometry/tool_path.h"

namespace fieldsense::python {

using namespace geometry;

namespace {

py::dict topology_dict(const MeshTopology& t) {
  py::dict d;
  d["boundary_edges"] = t.boundary_edges;
  d["non_manifold_edges"] = t.non_manifold_edges;
  d["inconsistent_edges"] = t.inconsistent_edges;
  d["isolated_vertices"] = t.isolated_vertices;
  d["closed"] = t.closed();
  return d;
}

py::dict segment_dict(const PathSegment& s) {
  py::dict d;
  d["p_start"] = s.p_start;
  d["p_end"] = s.p_end;
  d["t_start"] = s.t_start;
  d["t_end"] = s.t_end;
  d["power"] = s.power;
  d["layer"] = s.layer;
  d["bead"] = s.bead;
  return d;
}

py::tuple box_tuple(const Eigen::AlignedBox3d& b) { return py::make_tuple(Eigen::Vector3d(b.min()), Eigen::Vector3d(b.max())); }

}  // namespace

void bind_geometry(py::module_& m) {
  py::class_<TriangleMesh>(m, "Mesh", "A triangle mesh: V (n, 3) vertices in m, F (m, 3) int32 faces, counter-clockwise from outside.")
      .def(py::init([](const Vertices& V, const Faces& F) {
             for (Eigen::Index f = 0; f < F.rows(); ++f)
               for (int c = 0; c < 3; ++c)
                 if (F(f, c) < 0 || F(f, c) >= V.rows())
                   throw InputError("Mesh: face " + std::to_string(f) + " names vertex " + std::to_string(F(f, c)) +
                                    ", expected 0–" + std::to_string(V.rows() - 1));
             return TriangleMesh{V, F};
           }),
           py::arg("V"), py::arg("F"))
      .def_property_readonly("V", [](const TriangleMesh& t) -> const Vertices& { return t.V; }, py::return_value_policy::reference_internal)
      .def_property_readonly("F", [](const TriangleMesh& t) -> const Faces& { return t.F; }, py::return_value_policy::reference_internal)
      .def_property_readonly("num_vertices", &TriangleMesh::num_vertices)
      .def_property_readonly("num_faces", &TriangleMesh::num_faces)
      .def("topology", [](const TriangleMesh& t) { return topology_dict(analyze_topology(t)); }, "Boundary, non-manifold and inconsistent edges, isolated vertices, closed.")
      .def("bounding_box", [](const TriangleMesh& t) { return box_tuple(bounding_box(t)); }, "(min, max) corners, m.")
      .def("surface_area", &surface_area, "m².")
      .def("signed_volume", &signed_volume, "m³, positive for outward-facing triangles.")
      .def("vertex_normals", &vertex_normals, "Area-weighted unit normals (n, 3).")
      .def("vertex_areas", &vertex_areas, "A third of the incident faces' area per vertex, m².");

  m.def(
      "read_mesh",
      [](const std::string& path, double scale, const std::string& units) {
        MeshReadOptions o;
        o.scale = scale;
        o.units = units;
        MeshReadResult r = read_mesh(path, o);
        py::dict report;
        report["degenerate_faces_dropped"] = r.report.degenerate_faces_dropped;
        report["polygons_triangulated"] = r.report.polygons_triangulated;
        report["topology"] = topology_dict(r.report.topology);
        report["warnings"] = r.report.warnings;
        return py::make_tuple(std::move(r.mesh), report);
      },
      py::arg("path"), py::arg("scale") = 1.0, py::arg("units") = "m",
      "Reads an OBJ, PLY or STL mesh, scaled to m; returns (mesh, report).");
  m.def("write_mesh", &write_mesh, py::arg("path"), py::arg("mesh"), "Writes a mesh (format by the extension: obj, ply, stl).");

  py::class_<ControlPointSet>(m, "ControlPoints", "Control points: positions, normals (zero inside), kinds, mesh vertices.")
      .def_property_readonly("p_WP", [](const ControlPointSet& c) -> const Vertices& { return c.p_WP; }, py::return_value_policy::reference_internal)
      .def_property_readonly("normal", [](const ControlPointSet& c) -> const Vertices& { return c.normal; }, py::return_value_policy::reference_internal)
      .def_property_readonly("vertex_id", [](const ControlPointSet& c) { return c.vertex_id; })
      .def_property_readonly("kind", [](const ControlPointSet& c) {
        std::vector<std::string> k;
        for (PointKind p : c.kind) k.emplace_back(to_string(p));
        return k;
      })
      .def("__len__", &ControlPointSet::size)
      .def("quality", [](const ControlPointSet& c, const TriangleMesh& mesh) {
        const ControlPointQuality q = quality(c, mesh);
        py::dict d;
        d["count"] = q.count;
        d["spacing_min"] = q.spacing_min;
        d["spacing_median"] = q.spacing_median;
        d["spacing_max"] = q.spacing_max;
        d["coverage"] = q.coverage;
        return d;
      }, py::arg("mesh"), "Nearest-neighbour spacings and the largest vertex-to-point distance, m.");

  m.def(
      "select_control_points",
      [](const TriangleMesh& mesh, int target_count, double spacing, double merge_fraction, double count_tolerance, int max_iterations) {
        BoundingBoxSelectionOptions o;
        o.target_count = target_count;
        o.spacing = spacing;
        o.merge_fraction = merge_fraction;
        o.count_tolerance = count_tolerance;
        o.max_iterations = max_iterations;
        BoundingBoxSelectionSummary s;
        ControlPointSet points = select_bounding_box(mesh, o, &s);
        py::dict d;
        d["target_count_given"] = s.target_count_given;
        d["spacing_used"] = s.spacing_used;
        d["grid_samples"] = s.grid_samples;
        d["iterations"] = s.iterations;
        d["count"] = s.count;
        return py::make_tuple(std::move(points), d);
      },
      py::arg("mesh"), py::arg("target_count") = 0, py::arg("spacing") = 0.0, py::arg("merge_fraction") = 0.8,
      py::arg("count_tolerance") = 0.10, py::arg("max_iterations") = 40,
      "The paper's surface points: a uniform bounding-box grid, each sample to its nearest vertex, points closer than\n"
      "merge_fraction × spacing merged; a target_count searches the spacing. Returns (points, summary).");
  m.def("interior_lattice", &interior_lattice, py::arg("mesh"), py::arg("spacing"), py::arg("min_surface_distance") = -1.0,
        "Interior points on a lattice of the given spacing inside a closed mesh.");

  py::class_<ToolPath>(m, "ToolPath", "The torch's (or spot's) path: segments with times, power, layer and bead.")
      .def_property_readonly("end_time", &ToolPath::end_time)
      .def_property_readonly("num_layers", &ToolPath::num_layers)
      .def_property_readonly("segments", [](const ToolPath& p) {
        py::list l;
        for (const auto& s : p.segments) l.append(segment_dict(s));
        return l;
      })
      .def("position", &ToolPath::position, py::arg("t"), "Torch position at t, m.")
      .def("segment_at", &ToolPath::segment_at, py::arg("t"));
  m.def("mesh_spot_path", &mesh_spot_path, py::arg("mesh"), py::arg("h"), py::arg("duration"), py::arg("power"), py::arg("speed"),
        "A spot's path over the top of a mesh, at h above it, for the mesh scenario.");

  py::class_<NeighbourGraph>(m, "NeighbourGraph", "The model's graph: edges (i < j) with length and conductance factor; measure per point.")
      .def_property_readonly("kind", [](const NeighbourGraph& g) { return g.kind == NeighbourGraph::Kind::kSurface ? "surface" : "volume"; })
      .def_property_readonly("num_points", &NeighbourGraph::num_points)
      .def_property_readonly("measure", [](const NeighbourGraph& g) -> const Eigen::VectorXd& { return g.measure; }, py::return_value_policy::reference_internal)
      .def_property_readonly("edges", [](const NeighbourGraph& g) {
        const auto ne = static_cast<Eigen::Index>(g.edges.size());
        Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> ij(ne, 2);
        Eigen::VectorXd length(ne), factor(ne);
        for (Eigen::Index e = 0; e < ne; ++e) {
          const auto& x = g.edges[static_cast<size_t>(e)];
          ij(e, 0) = x.i, ij(e, 1) = x.j, length[e] = x.length, factor[e] = x.factor;
        }
        return py::make_tuple(ij, length, factor);
      }, "(ij (e, 2) int32, length (e,) m, factor (e,))")
      .def("laplacian", &graph_laplacian, "The weighted graph Laplacian (scipy.sparse.csc_matrix).");
  m.def("surface_graph", &surface_graph, py::arg("mesh"), py::arg("points"));

  py::class_<AmPart, std::shared_ptr<AmPart>>(m, "AmPart", "The paper's AM part: concentric beads, layer by layer, on a substrate plate.")
      .def_property_readonly("points", [](const AmPart& p) -> const ControlPointSet& { return p.points; }, py::return_value_policy::reference_internal)
      .def_property_readonly("path", [](const AmPart& p) -> const ToolPath& { return p.path; }, py::return_value_policy::reference_internal)
      .def_property_readonly("layer", [](const AmPart& p) { return p.layer; })
      .def_property_readonly("bead", [](const AmPart& p) { return p.bead; })
      .def_property_readonly("deposition_time", [](const AmPart& p) {
        return Eigen::Map<const Eigen::VectorXd>(p.deposition_time.data(), static_cast<Eigen::Index>(p.deposition_time.size())).eval();
      }, "When the torch's deposit first covers each point, s.")
      .def_property_readonly("options", [](const AmPart& p) { return options_dict(p.options); })
      .def("exterior", &AmPart::exterior, py::arg("point"), py::arg("t"))
      .def("deposited_mesh", &AmPart::deposited_mesh, py::arg("t"), py::arg("include_substrate") = true)
      .def("deposited_volume", &AmPart::deposited_volume, py::arg("t"))
      .def("graph", &AmPart::graph, "The lattice graph of the control points.");
  m.def(
      "make_am_part", [](const py::kwargs& kw) { return std::make_shared<AmPart>(make_am_part(options_from<AmPartOptions>(kw, "part"))); },
      "The AM part; keyword arguments are the config's part.* keys (docs/config.md), e.g. layers=4.");
  m.def("am_part_defaults", [] { return options_dict(AmPartOptions{}); }, "The part.* keys and their defaults.");
}

}  // namespace fieldsense::python
