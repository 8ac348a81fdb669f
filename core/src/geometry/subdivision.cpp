#include "fieldsense/geometry/subdivision.h"

#include <cmath>
#include <numbers>
#include <unordered_map>
#include <vector>

#include "fieldsense/error.h"

namespace fieldsense::geometry {
namespace {

inline uint64_t edge_key(int a, int b) {
  const auto lo = static_cast<uint64_t>(std::min(a, b)), hi = static_cast<uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

TriangleMesh subdivide_once(const TriangleMesh& m, SubdivisionScheme scheme) {
  const int nv = m.num_vertices(), nf = m.num_faces();
  struct EdgeInfo {
    int id = -1;        // new vertex index
    int a = -1, b = -1;  // endpoints
    int opp[2] = {-1, -1};
    int faces = 0;
  };
  std::unordered_map<uint64_t, EdgeInfo> edges;
  edges.reserve(static_cast<size_t>(nf) * 2);
  std::vector<uint64_t> order;  // edges in first-seen order: deterministic numbering
  order.reserve(static_cast<size_t>(nf) * 3 / 2 + 1);
  for (int f = 0; f < nf; ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = m.F(f, e), b = m.F(f, (e + 1) % 3), c = m.F(f, (e + 2) % 3);
      const uint64_t k = edge_key(a, b);
      auto [it, fresh] = edges.try_emplace(k);
      EdgeInfo& info = it->second;
      if (fresh) {
        info.id = nv + static_cast<int>(order.size());
        info.a = a;
        info.b = b;
        order.push_back(k);
      }
      if (info.faces < 2) info.opp[info.faces] = c;
      ++info.faces;
    }
  TriangleMesh out;
  out.V.resize(nv + static_cast<Eigen::Index>(order.size()), 3);
  // New edge points.
  for (const uint64_t k : order) {
    const EdgeInfo& e = edges.at(k);
    const Eigen::RowVector3d pa = m.V.row(e.a), pb = m.V.row(e.b);
    if (scheme == SubdivisionScheme::kLoop && e.faces == 2)
      out.V.row(e.id) = 0.375 * (pa + pb) + 0.125 * (m.V.row(e.opp[0]) + m.V.row(e.opp[1]));
    else
      out.V.row(e.id) = 0.5 * (pa + pb);
  }
  // Old vertices.
  if (scheme == SubdivisionScheme::kMidpoint) {
    out.V.topRows(nv) = m.V;
  } else {
    std::vector<Eigen::RowVector3d> ring_sum(static_cast<size_t>(nv), Eigen::RowVector3d::Zero());
    std::vector<int> valence(static_cast<size_t>(nv), 0);
    std::vector<Eigen::RowVector3d> crease_sum(static_cast<size_t>(nv), Eigen::RowVector3d::Zero());
    std::vector<int> crease_count(static_cast<size_t>(nv), 0);
    for (const uint64_t k : order) {
      const EdgeInfo& e = edges.at(k);
      ring_sum[static_cast<size_t>(e.a)] += m.V.row(e.b);
      ring_sum[static_cast<size_t>(e.b)] += m.V.row(e.a);
      ++valence[static_cast<size_t>(e.a)];
      ++valence[static_cast<size_t>(e.b)];
      if (e.faces == 1) {
        crease_sum[static_cast<size_t>(e.a)] += m.V.row(e.b);
        crease_sum[static_cast<size_t>(e.b)] += m.V.row(e.a);
        ++crease_count[static_cast<size_t>(e.a)];
        ++crease_count[static_cast<size_t>(e.b)];
      }
    }
    for (int v = 0; v < nv; ++v) {
      const auto i = static_cast<size_t>(v);
      if (crease_count[i] == 2) {
        out.V.row(v) = 0.75 * m.V.row(v) + 0.125 * crease_sum[i];
      } else if (crease_count[i] > 0 || valence[i] == 0) {
        out.V.row(v) = m.V.row(v);  // corner of a boundary, or isolated
      } else {
        const double n = valence[i];
        const double c = 0.375 + 0.25 * std::cos(2 * std::numbers::pi / n);
        const double beta = (0.625 - c * c) / n;  // Loop's original weights
        out.V.row(v) = (1 - n * beta) * m.V.row(v) + beta * ring_sum[i];
      }
    }
  }
  out.F.resize(4 * static_cast<Eigen::Index>(nf), 3);
  for (int f = 0; f < nf; ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = edges.at(edge_key(a, b)).id, bc = edges.at(edge_key(b, c)).id, ca = edges.at(edge_key(c, a)).id;
    out.F.row(4 * f + 0) << a, ab, ca;
    out.F.row(4 * f + 1) << b, bc, ab;
    out.F.row(4 * f + 2) << c, ca, bc;
    out.F.row(4 * f + 3) << ab, bc, ca;
  }
  return out;
}

}  // namespace

TriangleMesh subdivide(const TriangleMesh& mesh, int levels, SubdivisionScheme scheme) {
  if (levels < 0 || levels > 8)
    throw InputError("refine.levels = " + std::to_string(levels) + ": must be in [0, 8]");
  TriangleMesh m = mesh;
  for (int l = 0; l < levels; ++l) m = subdivide_once(m, scheme);
  return m;
}

}  // namespace fieldsense::geometry
