// The benchmarks' model step: M = I − dt·J (dt = 0.15 s) of a steel lattice
// of about n points, side × side × layers (layers = 4: volumetric; 1:
// surface-like), 2 × 2 × 1.5 mm, steel, conduction and 15 W/(m²·K)
// convection from every point's top face area (no radiation).
#pragma once

#include <Eigen/Sparse>

#include <array>
#include <cmath>
#include <vector>

#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/model/thermal_network.h"

namespace fieldsense::bench {

inline Eigen::SparseMatrix<double> lattice_step(int n, int layers) {
  const int side = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n) / layers)));
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) ijk.push_back({i, j, k});
  const Eigen::Vector3d h(0.002, 0.002, 0.0015);
  const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
  model::ThermalNetwork net;
  net.resize(static_cast<int>(ijk.size()));
  net.convection = 15;
  for (int p = 0; p < net.size(); ++p) {
    net.capacity[p] = 7900 * 500 * h.prod();
    net.exposed_area[p] = h.x() * h.y();
  }
  for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
  return model::implicit_step_matrix(net.jacobian(Eigen::VectorXd::Constant(net.size(), 1000)), 0.15);
}

}  // namespace fieldsense::bench
