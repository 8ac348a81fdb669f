// A ground truth of two known temperatures for camera tests: one in the
// plate (z ≤ 1 mm), another above it (an occluder such as the torch).
#pragma once

#include "fieldsense/runner/process/ground_truth.h"

namespace fieldsense::runner::camera::testing {

class TwoLevelTruth final : public process::GroundTruth {
 public:
  TwoLevelTruth(double plate, double above) : plate_(plate), above_(above) {}
  double temperature(const Eigen::Vector3d& p, double) const override { return p.z() <= 0.001 ? plate_ : above_; }
  Eigen::VectorXd temperatures(const Eigen::Matrix<double, Eigen::Dynamic, 3>& P, double t) const override {
    Eigen::VectorXd v(P.rows());
    for (Eigen::Index i = 0; i < P.rows(); ++i) v[i] = temperature(P.row(i).transpose(), t);
    return v;
  }
  double start_time() const override { return 0; }
  double end_time() const override { return 1e9; }

 private:
  double plate_, above_;
};

}  // namespace fieldsense::runner::camera::testing
