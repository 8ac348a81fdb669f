#include "fieldsense/geometry/point_index.h"

#include <Eigen/QR>
#include <nanoflann.hpp>

#include "fieldsense/error.h"

namespace fieldsense::geometry {

struct PointIndex::Impl {
  Vertices pts;
  // nanoflann dataset adaptor interface.
  size_t kdtree_get_point_count() const { return static_cast<size_t>(pts.rows()); }
  double kdtree_get_pt(size_t i, size_t d) const { return pts(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }

  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Impl>, Impl, 3, uint32_t>;
  std::unique_ptr<Tree> tree;
};

PointIndex::PointIndex(Vertices points) : impl_(std::make_unique<Impl>()) {
  if (points.rows() == 0) throw InputError("PointIndex: no points to index");
  impl_->pts = std::move(points);
  impl_->tree = std::make_unique<Impl::Tree>(3, *impl_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}
PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

int PointIndex::nearest(const Eigen::Vector3d& p, double* dist2) const {
  uint32_t idx = 0;
  double d2 = 0;
  impl_->tree->knnSearch(p.data(), 1, &idx, &d2);
  if (dist2) *dist2 = d2;
  return static_cast<int>(idx);
}

namespace {

// nanoflann result set keeping the single best point below a bound.
struct BoundedNearest {
  double best;
  uint32_t index = 0;
  bool found = false;
  bool full() const { return true; }
  bool addPoint(double d, uint32_t i) {
    if (d < best || (d == best && found && i < index)) {
      best = d;
      index = i;
      found = true;
    }
    return true;
  }
  double worstDist() const { return best; }
};

}  // namespace

int PointIndex::nearest_within(const Eigen::Vector3d& p, double bound2, double* dist2) const {
  BoundedNearest r{bound2};
  impl_->tree->findNeighbors(r, p.data(), nanoflann::SearchParams());
  if (!r.found) return -1;
  if (dist2) *dist2 = r.best;
  return static_cast<int>(r.index);
}

std::vector<int> PointIndex::knn(const Eigen::Vector3d& p, int k, std::vector<double>* dist2) const {
  std::vector<uint32_t> idx(static_cast<size_t>(k));
  std::vector<double> d2(static_cast<size_t>(k));
  const size_t n = impl_->tree->knnSearch(p.data(), static_cast<size_t>(k), idx.data(), d2.data());
  std::vector<int> out(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(n));
  if (dist2) *dist2 = std::vector<double>(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(n));
  return out;
}

std::vector<int> PointIndex::within(const Eigen::Vector3d& p, double radius) const {
  std::vector<std::pair<uint32_t, double>> hits;
  nanoflann::SearchParams params;
  params.sorted = true;
  impl_->tree->radiusSearch(p.data(), radius * radius, hits, params);
  std::vector<int> out;
  out.reserve(hits.size());
  for (const auto& h : hits) out.push_back(static_cast<int>(h.first));
  return out;
}

const Vertices& PointIndex::points() const { return impl_->pts; }
int PointIndex::size() const { return static_cast<int>(impl_->pts.rows()); }

Eigen::VectorXd gradient_norms(const Vertices& p, const Eigen::VectorXd& f, const std::vector<int>& among, const std::vector<int>& at, int k) {
  const Eigen::Index n = p.rows();
  if (f.size() != n) throw InputError("gradient_norms: " + std::to_string(f.size()) + " values for " + std::to_string(n) + " points");
  if (k < 1) throw InputError("gradient_norms: k = " + std::to_string(k) + ": must be >= 1");
  for (const std::vector<int>* list : {&among, &at})
    for (int i : *list)
      if (i < 0 || i >= n) throw InputError("gradient_norms: point index " + std::to_string(i) + " outside [0, " + std::to_string(n) + ")");
  Eigen::VectorXd g = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(at.size()));
  if (among.empty()) return g;
  const PointIndex index(p(among, Eigen::all));
  for (size_t r = 0; r < at.size(); ++r) {
    const Eigen::Vector3d x = p.row(at[r]).transpose();
    const std::vector<int> nb = index.knn(x, k);
    // f(y) − f(x) ≈ ∇f · (y − x) over the neighbours, least squares.
    Eigen::MatrixXd A(static_cast<Eigen::Index>(nb.size()), 3);
    Eigen::VectorXd b(static_cast<Eigen::Index>(nb.size()));
    for (size_t j = 0; j < nb.size(); ++j) {
      const int q = among[static_cast<size_t>(nb[j])];
      A.row(static_cast<Eigen::Index>(j)) = p.row(q) - x.transpose();
      b[static_cast<Eigen::Index>(j)] = f[q] - f[at[r]];
    }
    g[static_cast<Eigen::Index>(r)] = A.completeOrthogonalDecomposition().solve(b).norm();
  }
  return g;
}

}  // namespace fieldsense::geometry
