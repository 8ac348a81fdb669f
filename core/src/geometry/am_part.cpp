#include "fieldsense/geometry/am_part.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "fieldsense/error.h"

namespace fieldsense::geometry {
namespace {

// The axis-aligned box a depositing segment has laid down after `length`
// metres: from w/2 behind its start to w/2 behind the current torch point
// along the direction of travel, ±w/2 across, one layer high. Consecutive
// segments of a loop tile its ring exactly (docs/geometry.md).
Eigen::AlignedBox3d segment_box(const PathSegment& s, double length, double w, double h) {
  const Eigen::Vector3d u = (s.p_end - s.p_start).normalized();
  const Eigen::Vector3d across(-u.y(), u.x(), 0);
  const Eigen::Vector3d a = s.p_start - 0.5 * w * u - 0.5 * w * across;
  const Eigen::Vector3d b = s.p_start + (length - 0.5 * w) * u + 0.5 * w * across;
  Eigen::AlignedBox3d box(a.cwiseMin(b), a.cwiseMax(b));
  box.min().z() = s.p_start.z() - h;
  box.max().z() = s.p_start.z();
  return box;
}

}  // namespace

void AmPartOptions::validate() const {
  check_fields("part", *this);
  if (!(pocket_length() > 0 && pocket_width() > 0))
    throw InputError("part.beads_per_layer = " + std::to_string(beads_per_layer) + " with bead_width = " +
                     std::to_string(bead_width) + " m leaves no pocket in a " + std::to_string(outer_length) + " × " +
                     std::to_string(outer_width) + " m footprint: need 2·beads·bead_width < both sides");
  if (ribs > 0 && !(pocket_width() > bead_width && rib_gap() > 0))
    throw InputError("part.ribs = " + std::to_string(ribs) + " with bead_width = " + std::to_string(bead_width) + " m does not fit the " +
                     std::to_string(pocket_length()) + " × " + std::to_string(pocket_width()) +
                     " m pocket: need ribs·bead_width < the pocket's length and bead_width < its width");
  if (control_point_spacing > bead_width)
    throw InputError("part.control_point_spacing = " + std::to_string(control_point_spacing) +
                     ": must be ≤ part.bead_width = " + std::to_string(bead_width) + " (at least one row per bead)");
  {
    // The lattice the part's control points come from, checked before it is built.
    const double per_layer = std::ceil(outer_length / control_point_spacing) * std::ceil(outer_width / control_point_spacing);
    if (!(per_layer * layers <= 5e7))
      throw InputError("part.control_point_spacing = " + std::to_string(control_point_spacing) + " m: the lattice over the " +
                       std::to_string(outer_length) + " × " + std::to_string(outer_width) + " m footprint and " + std::to_string(layers) +
                       " layers would hold " + std::to_string(per_layer * layers) + " points, more than 5e7: a coarser spacing");
  }
  if (substrate_length < outer_length || substrate_width < outer_width)
    throw InputError("part.substrate_length/width = " + std::to_string(substrate_length) + " × " +
                     std::to_string(substrate_width) + ": must cover the part's footprint");
}

double AmPartOptions::rib_x(int k) const {
  const double start = -0.5 * outer_length + beads_per_layer * bead_width;
  return start + (k + 1) * rib_gap() + (k + 0.5) * bead_width;
}

int AmPartOptions::bead_at(double x, double y) const {
  const double x0 = -0.5 * outer_length, x1 = 0.5 * outer_length, y0 = -0.5 * outer_width, y1 = 0.5 * outer_width;
  const double inset = std::min({x - x0, x1 - x, y - y0, y1 - y});
  if (!(inset >= 0)) return -1;
  const int b = static_cast<int>(std::floor(inset / bead_width));
  if (b < beads_per_layer) return b;
  // In the pocket: on a rib if within half a bead of its centre line (the
  // gap between ribs is positive, so at most one rib holds the point).
  for (int k = 0; k < ribs; ++k)
    if (std::abs(x - rib_x(k)) <= 0.5 * bead_width) return beads_per_layer + k;
  return -1;
}

AmPart make_am_part(const AmPartOptions& o) {
  o.validate();
  AmPart part;
  part.options = o;
  const double x0 = -0.5 * o.outer_length, x1 = 0.5 * o.outer_length;
  const double y0 = -0.5 * o.outer_width, y1 = 0.5 * o.outer_width;
  const double w = o.bead_width, v = o.torch_speed;
  auto corner = [&](int b, int c, double z) {
    const double d = (b + 0.5) * w;
    switch (c % 4) {
      case 0: return Eigen::Vector3d(x0 + d, y0 + d, z);
      case 1: return Eigen::Vector3d(x1 - d, y0 + d, z);
      case 2: return Eigen::Vector3d(x1 - d, y1 - d, z);
      default: return Eigen::Vector3d(x0 + d, y1 - d, z);
    }
  };
  // Torch height: the top of the bead being laid.
  auto& rows = part.rows;
  rows.push_back({1, corner(0, 0, o.layer_height), 0.0, 0.0});
  for (int l = 0; l < o.layers; ++l) {
    const double z = (l + 1) * o.layer_height;
    if (l > 0) {
      if (o.dwell_between_layers > 0) rows.push_back({1, rows.back().p, 0.0, o.dwell_between_layers});
      rows.push_back({0, corner(0, 0, z), 0.0, v});
    }
    for (int b = 0; b < o.beads_per_layer; ++b) {
      if (b > 0) rows.push_back({0, corner(b, 0, z), 0.0, v});
      for (int c = 1; c <= 4; ++c) rows.push_back({0, corner(b, c, z), o.power, v});
    }
    // Ribs: a segment's deposit runs from w/2 behind its start to w/2
    // behind the torch, so a rib from half a bead inside the pocket's −y
    // wall to the innermost loop's centre line at +y fills the pocket's
    // width exactly and meets the loop on both ends.
    const double ry0 = y0 + (o.beads_per_layer + 0.5) * w, ry1 = y1 - (o.beads_per_layer - 0.5) * w;
    for (int k = 0; k < o.ribs; ++k) {
      rows.push_back({0, Eigen::Vector3d(o.rib_x(k), ry0, z), 0.0, v});
      rows.push_back({0, Eigen::Vector3d(o.rib_x(k), ry1, z), o.power, v});
    }
  }
  part.path = tool_path_from_rows(rows);

  // Control-point lattice over the footprint, clipped to the ring.
  const int nx = std::max(1, static_cast<int>(std::ceil(o.outer_length / o.control_point_spacing - 1e-9)));
  const int ny = std::max(1, static_cast<int>(std::ceil(o.outer_width / o.control_point_spacing - 1e-9)));
  const double sx = o.outer_length / nx, sy = o.outer_width / ny;
  part.lattice_spacing = Eigen::Vector3d(sx, sy, o.layer_height);
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::Vector3d> pts;
  for (int l = 0; l < o.layers; ++l)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = x0 + (i + 0.5) * sx, y = y0 + (j + 0.5) * sy, z = (l + 0.5) * o.layer_height;
        const int b = o.bead_at(x, y);
        if (b < 0) continue;  // in the pocket
        const double t_dep = part.deposition_time_at(Eigen::Vector3d(x, y, z));
        FIELDSENSE_DEMAND(std::isfinite(t_dep));
        index[{i, j, l}] = static_cast<int>(pts.size());
        pts.emplace_back(x, y, z);
        part.ijk.push_back({i, j, l});
        part.layer.push_back(l);
        part.bead.push_back(b);
        part.deposition_time.push_back(t_dep);
      }
  const auto n = static_cast<Eigen::Index>(pts.size());
  ControlPointSet& cp = part.points;
  cp.p_WP.resize(n, 3);
  cp.normal.resize(n, 3);
  cp.vertex_id.assign(static_cast<size_t>(n), -1);
  cp.kind.assign(static_cast<size_t>(n), PointKind::kInterior);
  cp.label.assign(static_cast<size_t>(n), "");
  part.wall.assign(static_cast<size_t>(n), 0);
  part.above.assign(static_cast<size_t>(n), -1);
  for (Eigen::Index p = 0; p < n; ++p) {
    cp.p_WP.row(p) = pts[static_cast<size_t>(p)].transpose();
    const auto [i, j, l] = part.ijk[static_cast<size_t>(p)];
    Eigen::Vector3d out = Eigen::Vector3d::Zero(), first_open = Eigen::Vector3d::Zero();
    const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k)
      if (!index.count({i + di[k], j + dj[k], l})) {
        out += Eigen::Vector3d(di[k], dj[k], 0);
        if (first_open.squaredNorm() == 0) first_open = Eigen::Vector3d(di[k], dj[k], 0);
      }
    // A wall one lattice row thin is open on two opposite sides: its normal
    // is the first open side's.
    if (out.squaredNorm() == 0) out = first_open;
    part.wall[static_cast<size_t>(p)] = out.squaredNorm() > 0 ? 1 : 0;
    cp.normal.row(p) = (out.squaredNorm() > 0 ? out.normalized() : Eigen::Vector3d::UnitZ()).transpose();
    auto up = index.find({i, j, l + 1});
    if (up != index.end()) part.above[static_cast<size_t>(p)] = up->second;
  }
  return part;
}

double AmPart::deposition_time_at(const Eigen::Vector3d& p) const {
  const AmPartOptions& o = options;
  const double w = o.bead_width;
  if (!(p.z() >= 0) || !(p.z() <= o.layers * o.layer_height)) return INFINITY;
  const int b = o.bead_at(p.x(), p.y());
  if (b < 0) return INFINITY;
  const int l = std::min(o.layers - 1, static_cast<int>(std::floor(p.z() / o.layer_height)));
  // The layer's box test uses the bead's mid-height (boxes are closed, so a
  // point on a layer boundary belongs to the lower layer's box as well).
  const Eigen::Vector3d q(p.x(), p.y(), (l + 0.5) * o.layer_height);
  for (const PathSegment& s : path.segments) {
    if (!s.depositing() || s.layer != l || s.bead != b) continue;
    const double len = (s.p_end - s.p_start).norm();
    if (!segment_box(s, len, w, o.layer_height).contains(q)) continue;
    const Eigen::Vector3d u = (s.p_end - s.p_start) / len;
    const double tau = (q - (s.p_start - 0.5 * w * u)).dot(u);
    return s.t_start + std::clamp(tau, 0.0, len) / len * (s.t_end - s.t_start);
  }
  return INFINITY;
}

bool AmPart::exterior(int p, double t) const {
  const auto i = static_cast<size_t>(p);
  if (!deposited(p, t)) return false;
  if (wall[i]) return true;
  const int a = above[i];
  return a < 0 || !deposited(a, t);
}

std::vector<Eigen::AlignedBox3d> AmPart::deposited_boxes(double t) const {
  std::vector<Eigen::AlignedBox3d> boxes;
  for (const PathSegment& s : path.segments) {
    if (!s.depositing() || s.t_start >= t) continue;
    const double len = (s.p_end - s.p_start).norm();
    const double frac = std::clamp((t - s.t_start) / (s.t_end - s.t_start), 0.0, 1.0);
    const double done = frac >= 1.0 ? len : frac * len;
    if (done <= 0) continue;
    boxes.push_back(segment_box(s, done, options.bead_width, options.layer_height));
  }
  return boxes;
}

double AmPart::deposited_volume(double t) const {
  double v = 0;
  for (const auto& b : deposited_boxes(t)) v += b.volume();
  return v;
}

double AmPart::final_volume() const {
  const AmPartOptions& o = options;
  const double footprint = o.outer_length * o.outer_width - o.pocket_length() * o.pocket_width() + o.ribs * o.bead_width * o.pocket_width();
  return footprint * o.layer_height * o.layers;
}

TriangleMesh AmPart::deposited_mesh(double t, bool include_substrate) const {
  std::vector<Eigen::AlignedBox3d> boxes = deposited_boxes(t);
  if (include_substrate) {
    const AmPartOptions& o = options;
    boxes.emplace_back(Eigen::Vector3d(-0.5 * o.substrate_length, -0.5 * o.substrate_width, -o.substrate_thickness),
                       Eigen::Vector3d(0.5 * o.substrate_length, 0.5 * o.substrate_width, 0.0));
  }
  return union_of_boxes_mesh(boxes);
}

TriangleMesh union_of_boxes_mesh(const std::vector<Eigen::AlignedBox3d>& boxes) {
  TriangleMesh mesh;
  if (boxes.empty()) return mesh;
  std::vector<double> planes[3];
  for (const auto& b : boxes)
    for (int a = 0; a < 3; ++a) {
      planes[a].push_back(b.min()[a]);
      planes[a].push_back(b.max()[a]);
    }
  for (auto& p : planes) {
    std::sort(p.begin(), p.end());
    p.erase(std::unique(p.begin(), p.end()), p.end());
  }
  const int n[3] = {static_cast<int>(planes[0].size()) - 1, static_cast<int>(planes[1].size()) - 1,
                    static_cast<int>(planes[2].size()) - 1};
  std::vector<char> filled(static_cast<size_t>(n[0]) * n[1] * n[2], 0);
  auto cell = [&](int i, int j, int k) { return (static_cast<size_t>(k) * n[1] + j) * n[0] + i; };
  for (const auto& b : boxes) {
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<int>(std::lower_bound(planes[a].begin(), planes[a].end(), b.min()[a]) - planes[a].begin());
      hi[a] = static_cast<int>(std::lower_bound(planes[a].begin(), planes[a].end(), b.max()[a]) - planes[a].begin());
    }
    for (int k = lo[2]; k < hi[2]; ++k)
      for (int j = lo[1]; j < hi[1]; ++j)
        for (int i = lo[0]; i < hi[0]; ++i) filled[cell(i, j, k)] = 1;
  }
  auto is_filled = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) return false;
    return filled[cell(i, j, k)] != 0;
  };
  std::unordered_map<int64_t, int> vid;
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> faces;
  auto node = [&](int i, int j, int k) {
    const int64_t key = (static_cast<int64_t>(k) * (n[1] + 1) + j) * (n[0] + 1) + i;
    auto [it, fresh] = vid.try_emplace(key, static_cast<int>(verts.size()));
    if (fresh) verts.emplace_back(planes[0][static_cast<size_t>(i)], planes[1][static_cast<size_t>(j)], planes[2][static_cast<size_t>(k)]);
    return it->second;
  };
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        if (!filled[cell(i, j, k)]) continue;
        const int c[3] = {i, j, k};
        for (int a = 0; a < 3; ++a)
          for (int side = 0; side < 2; ++side) {
            int nb[3] = {i, j, k};
            nb[a] += side ? 1 : -1;
            if (is_filled(nb[0], nb[1], nb[2])) continue;
            const int u = (a + 1) % 3, w = (a + 2) % 3;
            // Quad corners in the face plane, counter-clockwise about +e_a.
            int q[4][3];
            for (int m = 0; m < 4; ++m) {
              q[m][a] = c[a] + side;
              q[m][u] = c[u] + (m == 1 || m == 2);
              q[m][w] = c[w] + (m >= 2);
            }
            int id[4];
            for (int m = 0; m < 4; ++m) id[m] = node(q[m][0], q[m][1], q[m][2]);
            if (side) {
              faces.emplace_back(id[0], id[1], id[2]);
              faces.emplace_back(id[0], id[2], id[3]);
            } else {
              faces.emplace_back(id[0], id[2], id[1]);
              faces.emplace_back(id[0], id[3], id[2]);
            }
          }
      }
  mesh.V.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (size_t v = 0; v < verts.size(); ++v) mesh.V.row(static_cast<Eigen::Index>(v)) = verts[v].transpose();
  mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) mesh.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  return mesh;
}

}  // namespace fieldsense::geometry
