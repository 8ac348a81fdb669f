#include "fieldsense/geometry/control_points.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "fieldsense/error.h"
#include "fieldsense/geometry/inside.h"
#include "fieldsense/geometry/point_index.h"

namespace fieldsense::geometry {
namespace {

struct GridEvaluation {
  std::vector<int> vertices;  // selected vertex ids, ascending
  int samples = 0;
};

// Grid with cells of side ≈ h over the box: n_a = max(1, round(extent_a / h))
// cells per axis, one sample at each cell centre. Each sample maps to its
// nearest vertex; duplicates merge. With merge_fraction > 0, a vertex also
// counts as a duplicate when an already kept vertex lies within
// merge_fraction·h of it; samples are visited closest-to-the-surface first,
// so surface samples claim their own vertices and far samples fill gaps.
GridEvaluation evaluate_grid(const Eigen::AlignedBox3d& box, double h, const PointIndex& index,
                             double merge_fraction) {
  const Eigen::Vector3d ext = box.sizes();
  int n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::max(1, static_cast<int>(std::lround(ext[a] / h)));
  const int64_t total = static_cast<int64_t>(n[0]) * n[1] * n[2];
  if (total > 200'000'000) throw InputError("control points: grid spacing too small for the bounding box");
  std::vector<int> nearest(static_cast<size_t>(total));
  std::vector<float> dist2(static_cast<size_t>(total));
  const Eigen::Vector3d step(ext[0] / n[0], ext[1] / n[1], ext[2] / n[2]);
  // Rows along x: the previous sample's nearest vertex v bounds this one's
  // distance by |s − v| ≤ d_prev + step_x, which prunes the k-d tree search
  // to a thin shell (exact: the bound is a true upper bound).
  const int64_t rows = static_cast<int64_t>(n[1]) * n[2];
#pragma omp parallel for schedule(dynamic, 16)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t j = r % n[1], k = r / n[1];
    double prev = -1;
    for (int64_t i = 0; i < n[0]; ++i) {
      const int64_t s = (k * n[1] + j) * n[0] + i;
      const Eigen::Vector3d p = box.min() + Eigen::Vector3d((static_cast<double>(i) + 0.5) * step[0],
                                                            (static_cast<double>(j) + 0.5) * step[1],
                                                            (static_cast<double>(k) + 0.5) * step[2]);
      double d2 = 0;
      int v = -1;
      if (prev >= 0) {
        const double b = std::sqrt(prev) + step[0];
        v = index.nearest_within(p, b * b * (1 + 1e-9) + 1e-300, &d2);
      }
      if (v < 0) v = index.nearest(p, &d2);
      nearest[static_cast<size_t>(s)] = v;
      dist2[static_cast<size_t>(s)] = static_cast<float>(d2);
      prev = d2;
    }
  }
  GridEvaluation e;
  e.samples = static_cast<int>(total);
  std::vector<char> hit(static_cast<size_t>(index.size()), 0);
  if (merge_fraction <= 0) {
    for (int v : nearest) hit[static_cast<size_t>(v)] = 1;
  } else {
    // Closest samples first; ties by sample index (deterministic).
    std::vector<int64_t> order(static_cast<size_t>(total));
    for (int64_t s = 0; s < total; ++s) order[static_cast<size_t>(s)] = s;
    std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
      const float da = dist2[static_cast<size_t>(a)], db = dist2[static_cast<size_t>(b)];
      return da < db || (da == db && a < b);
    });
    const double r = merge_fraction * h, r2 = r * r;
    // Kept vertices hashed on a grid of cell r: a neighbour within r lies in
    // the 27 cells around.
    std::unordered_map<int64_t, std::vector<int>> cells;
    auto key = [&](const Eigen::Vector3d& p, int di, int dj, int dk) {
      const Eigen::Vector3d q = (p - box.min()) / r;
      const int64_t i = static_cast<int64_t>(std::floor(q.x())) + di, j = static_cast<int64_t>(std::floor(q.y())) + dj,
                    k = static_cast<int64_t>(std::floor(q.z())) + dk;
      return (i * 73856093) ^ (j * 19349663) ^ (k * 83492791);
    };
    const Vertices& V = index.points();
    for (int64_t s : order) {
      const int v = nearest[static_cast<size_t>(s)];
      if (hit[static_cast<size_t>(v)]) continue;
      const Eigen::Vector3d p = V.row(v).transpose();
      bool dup = false;
      for (int di = -1; di <= 1 && !dup; ++di)
        for (int dj = -1; dj <= 1 && !dup; ++dj)
          for (int dk = -1; dk <= 1 && !dup; ++dk) {
            auto it = cells.find(key(p, di, dj, dk));
            if (it == cells.end()) continue;
            for (int w : it->second)
              if ((V.row(w).transpose() - p).squaredNorm() < r2) { dup = true; break; }
          }
      if (dup) continue;
      hit[static_cast<size_t>(v)] = 1;
      cells[key(p, 0, 0, 0)].push_back(v);
    }
  }
  for (int v = 0; v < index.size(); ++v)
    if (hit[static_cast<size_t>(v)]) e.vertices.push_back(v);
  return e;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  for (std::string f; std::getline(s, f, ',');) {
    const auto b = f.find_first_not_of(" \t\r"), e = f.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : f.substr(b, e - b + 1));
  }
  return out;
}

bool parse_double(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end != s.c_str() && *end == '\0';
}

}  // namespace

const char* to_string(PointKind k) { return k == PointKind::kSurface ? "surface" : "interior"; }

void ControlPointSet::append(const ControlPointSet& o) {
  const Eigen::Index n = p_WP.rows(), m = o.p_WP.rows();
  Vertices p(n + m, 3), nr(n + m, 3);
  p << p_WP, o.p_WP;
  nr << normal, o.normal;
  p_WP = std::move(p);
  normal = std::move(nr);
  vertex_id.insert(vertex_id.end(), o.vertex_id.begin(), o.vertex_id.end());
  kind.insert(kind.end(), o.kind.begin(), o.kind.end());
  label.insert(label.end(), o.label.begin(), o.label.end());
}

void BoundingBoxSelectionOptions::validate() const {
  if (target_count < 0)
    throw InputError("control_points.count = " + std::to_string(target_count) + ": must be ≥ 1 (or 0 to use spacing)");
  if (target_count == 0 && !(std::isfinite(spacing) && spacing > 0))
    throw InputError("control_points.spacing = " + std::to_string(spacing) +
                     ": must be finite and > 0 when no count is given");
  if (!(count_tolerance > 0 && count_tolerance < 1))
    throw InputError("control_points.count_tolerance = " + std::to_string(count_tolerance) + ": must be in (0, 1)");
  if (!(merge_fraction >= 0 && merge_fraction < 1.5))
    throw InputError("control_points.merge_fraction = " + std::to_string(merge_fraction) + ": must be in [0, 1.5)");
  if (max_iterations < 1)
    throw InputError("control_points.max_iterations = " + std::to_string(max_iterations) + ": must be ≥ 1");
}

ControlPointSet select_bounding_box(const TriangleMesh& mesh, const BoundingBoxSelectionOptions& opt,
                                    BoundingBoxSelectionSummary* summary) {
  opt.validate();
  if (mesh.num_vertices() == 0) throw InputError("control points: the mesh has no vertices");
  const PointIndex index(mesh.V);
  const Eigen::AlignedBox3d box = bounding_box(mesh);
  BoundingBoxSelectionSummary sum;
  sum.target_count_given = opt.target_count;
  GridEvaluation best;
  double h_best = 0;
  if (opt.target_count == 0) {
    best = evaluate_grid(box, opt.spacing, index, opt.merge_fraction);
    h_best = opt.spacing;
    sum.iterations = 1;
  } else {
    const double n_target = opt.target_count;
    if (n_target > mesh.num_vertices())
      throw InputError("control_points.count = " + std::to_string(opt.target_count) + ": the mesh has only " +
                       std::to_string(mesh.num_vertices()) + " vertices");
    // The count of distinct nearest vertices grows like h^-2 (a surface):
    // iterate in log space with the locally measured exponent, keeping a
    // bracket [h_lo (too many), h_hi (too few)] and bisecting inside it.
    // Starting guess h = κ·sqrt(area / N): κ ≈ 0.93 at the default merge
    // fraction (measured on the bunny and its refinements, N = 100…10,000),
    // so a single grid evaluation usually lands inside the tolerance.
    double h = (1.0 - 0.085 * opt.merge_fraction) * std::sqrt(surface_area(mesh) / n_target);
    double h_lo = 0, h_hi = INFINITY;
    double prev_h = 0, prev_c = 0;
    double best_err = INFINITY;
    for (int it = 0; it < opt.max_iterations; ++it) {
      GridEvaluation e = evaluate_grid(box, h, index, opt.merge_fraction);
      ++sum.iterations;
      const double c = static_cast<double>(e.vertices.size());
      const double err = std::abs(c / n_target - 1);
      if (err < best_err) {
        best_err = err;
        best = std::move(e);
        h_best = h;
      }
      if (err <= opt.count_tolerance * 0.5) break;  // comfortably inside: stop
      if (c > n_target) h_lo = std::max(h_lo, h);
      else h_hi = std::min(h_hi, h);
      double slope = -2.0;
      if (prev_h > 0 && prev_c > 0 && c > 0 && prev_h != h) {
        const double s = std::log(c / prev_c) / std::log(h / prev_h);
        if (std::isfinite(s) && s < -0.5 && s > -4) slope = s;
      }
      double next = h * std::pow(n_target / std::max(c, 1.0), 1.0 / slope);
      if (std::isfinite(h_hi) && (next <= h_lo || next >= h_hi)) next = 0.5 * (h_lo + h_hi);
      if (!(next > h_lo) && std::isfinite(h_hi)) next = 0.5 * (h_lo + h_hi);
      prev_h = h;
      prev_c = c;
      if (next == h) break;
      h = next;
    }
    if (best_err > opt.count_tolerance)
      throw InputError("control_points.count = " + std::to_string(opt.target_count) + ": the bounding-box method reached " +
                       std::to_string(best.vertices.size()) + " points at best (grid spacing " + std::to_string(h_best) +
                       " m); outside ±" + std::to_string(opt.count_tolerance * 100) + "%");
  }
  const Vertices normals = vertex_normals(mesh);
  ControlPointSet cp;
  const auto n = static_cast<Eigen::Index>(best.vertices.size());
  cp.p_WP.resize(n, 3);
  cp.normal.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = best.vertices[static_cast<size_t>(i)];
    cp.p_WP.row(i) = mesh.V.row(v);
    cp.normal.row(i) = normals.row(v);
  }
  cp.vertex_id = best.vertices;
  cp.kind.assign(static_cast<size_t>(n), PointKind::kSurface);
  cp.label.assign(static_cast<size_t>(n), "");
  sum.spacing_used = h_best;
  sum.grid_samples = best.samples;
  sum.count = static_cast<int>(n);
  if (summary) *summary = sum;
  return cp;
}

ControlPointSet interior_lattice(const TriangleMesh& mesh, double spacing, double min_surface_distance) {
  if (!(std::isfinite(spacing) && spacing > 0))
    throw InputError("control_points.interior_spacing = " + std::to_string(spacing) + ": must be finite and > 0");
  const Eigen::AlignedBox3d box = bounding_box(mesh);
  const Eigen::Vector3d ext = box.sizes();
  // The lattice's size, checked before anything is allocated.
  constexpr double kMaxLattice = 5e7;
  const double lattice = (std::floor(ext.x() / spacing) + 1) * (std::floor(ext.y() / spacing) + 1) * (std::floor(ext.z() / spacing) + 1);
  if (!(lattice <= kMaxLattice))
  {
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "control_points.interior_spacing = %g m: the lattice over the mesh's %.3g × %.3g × %.3g m box would hold %.3g points, "
                  "more than %.0e: a coarser spacing",
                  spacing, ext.x(), ext.y(), ext.z(), lattice, kMaxLattice);
    throw InputError(buf);
  }
  const InsideTester tester(mesh, "interior control points");
  if (min_surface_distance < 0) min_surface_distance = 0.5 * spacing;
  int n[3];
  Eigen::Vector3d origin;
  for (int a = 0; a < 3; ++a) {
    n[a] = std::max(1, static_cast<int>(std::floor(ext[a] / spacing)) + 1);
    origin[a] = box.center()[a] - 0.5 * spacing * (n[a] - 1);  // lattice centred in the box
  }
  Vertices cand(static_cast<Eigen::Index>(n[0]) * n[1] * n[2], 3);
  Eigen::Index c = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) cand.row(c++) = (origin + spacing * Eigen::Vector3d(i, j, k)).transpose();
  const std::vector<char> in = tester.inside(cand);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index r = 0; r < cand.rows(); ++r)
    if (in[static_cast<size_t>(r)]) keep.push_back(r);
  const SurfaceDistance surface(mesh);
  std::vector<char> far(keep.size(), 1);
  const auto nk = static_cast<int64_t>(keep.size());
#pragma omp parallel for schedule(dynamic, 64)
  for (int64_t s = 0; s < nk; ++s)
    if (surface.distance(cand.row(keep[static_cast<size_t>(s)]).transpose()) < min_surface_distance)
      far[static_cast<size_t>(s)] = 0;
  ControlPointSet cp;
  std::vector<Eigen::Index> rows;
  for (size_t s = 0; s < keep.size(); ++s)
    if (far[s]) rows.push_back(keep[s]);
  cp.p_WP.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t r = 0; r < rows.size(); ++r) cp.p_WP.row(static_cast<Eigen::Index>(r)) = cand.row(rows[r]);
  cp.normal = Vertices::Zero(cp.p_WP.rows(), 3);
  cp.vertex_id.assign(rows.size(), -1);
  cp.kind.assign(rows.size(), PointKind::kInterior);
  cp.label.assign(rows.size(), "");
  return cp;
}

ControlPointSet read_manual_points(const std::string& csv_path, const TriangleMesh& mesh, double tolerance) {
  std::ifstream in(csv_path);
  if (!in) throw InputError(csv_path + ": cannot open manual control points file");
  if (!(tolerance >= 0)) throw InputError("control_points.manual_tolerance = " + std::to_string(tolerance) + ": must be ≥ 0");
  const MeshTopology topo = analyze_topology(mesh);
  std::optional<InsideTester> tester;
  if (topo.closed()) tester.emplace(mesh, csv_path);
  const PointIndex vindex(mesh.V);
  const SurfaceDistance surface(mesh);
  const Vertices normals = vertex_normals(mesh);
  ControlPointSet cp;
  std::vector<Eigen::Vector3d> pts, nrm;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const std::vector<std::string> f = split_csv(line);
    double xyz[3];
    const bool numeric = f.size() >= 3 && parse_double(f[0], xyz[0]) && parse_double(f[1], xyz[1]) &&
                         parse_double(f[2], xyz[2]);
    if (!numeric) {
      if (pts.empty() && line_no == 1) continue;  // header
      throw InputError(csv_path + ": line " + std::to_string(line_no) + ": expected 'x,y,z[,label]' in metres, got '" +
                       line + "'");
    }
    if (f.size() > 4)
      throw InputError(csv_path + ": line " + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                       " fields; expected 3 or 4 (x,y,z[,label])");
    const Eigen::Vector3d p(xyz[0], xyz[1], xyz[2]);
    if (!p.allFinite())
      throw InputError(csv_path + ": line " + std::to_string(line_no) + ": non-finite coordinate");
    const double d = surface.distance(p);
    PointKind kind;
    int vid = -1;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    if (d <= tolerance) {
      kind = PointKind::kSurface;
      vid = vindex.nearest(p);
      n = normals.row(vid).transpose();
    } else if (tester && tester->inside(p)) {
      kind = PointKind::kInterior;
    } else {
      std::ostringstream s;
      s << csv_path << ": line " << line_no << ": point (" << p.x() << ", " << p.y() << ", " << p.z() << ") is " << d
        << " m from the surface and " << (tester ? "outside the mesh" : "the mesh is open (no inside test)")
        << "; expected a point on the surface (within " << tolerance << " m) or inside";
      throw InputError(s.str());
    }
    pts.push_back(p);
    nrm.push_back(n);
    cp.vertex_id.push_back(vid);
    cp.kind.push_back(kind);
    cp.label.push_back(f.size() == 4 ? f[3] : "");
  }
  cp.p_WP.resize(static_cast<Eigen::Index>(pts.size()), 3);
  cp.normal.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) {
    cp.p_WP.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
    cp.normal.row(static_cast<Eigen::Index>(i)) = nrm[i].transpose();
  }
  return cp;
}

ControlPointQuality quality(const ControlPointSet& points, const TriangleMesh& mesh) {
  ControlPointQuality q;
  q.count = points.size();
  if (q.count < 2) return q;
  const PointIndex index(points.p_WP);
  std::vector<double> nn(static_cast<size_t>(q.count));
  for (int i = 0; i < q.count; ++i) {
    std::vector<double> d2;
    index.knn(points.p_WP.row(i).transpose(), 2, &d2);
    nn[static_cast<size_t>(i)] = std::sqrt(d2.back());
  }
  std::sort(nn.begin(), nn.end());
  q.spacing_min = nn.front();
  q.spacing_max = nn.back();
  q.spacing_median = nn[nn.size() / 2];
  // Coverage of the surface: distance from every mesh vertex to the nearest
  // surface control point.
  Vertices surf(static_cast<Eigen::Index>(std::count(points.kind.begin(), points.kind.end(), PointKind::kSurface)), 3);
  Eigen::Index r = 0;
  for (int i = 0; i < q.count; ++i)
    if (points.kind[static_cast<size_t>(i)] == PointKind::kSurface) surf.row(r++) = points.p_WP.row(i);
  if (surf.rows() > 0) {
    const PointIndex sindex(surf);
    double worst = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      double d2 = 0;
      sindex.nearest(mesh.V.row(v).transpose(), &d2);
      worst = std::max(worst, d2);
    }
    q.coverage = std::sqrt(worst);
  }
  return q;
}

}  // namespace fieldsense::geometry
