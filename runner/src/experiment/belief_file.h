// belief.h5: the belief at every capture over every control point
// (docs/outputs.md). Every HDF5 call is checked: a failed write is an
// IoError naming the file (a full disk, a file-size limit), a damaged file
// met on resuming an InputError naming it; handles are closed on every exit.
#pragma once

#include <hdf5.h>

#include <string>
#include <vector>

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::runner {

class BeliefFile {
 public:
  /// Creates `path` (replacing it) with the control points' positions.
  BeliefFile(const std::string& path, const geometry::Vertices& points);
  /// Reopens a run's belief.h5 and cuts it back to its first `rows`
  /// captures (a resumed run: captures after its checkpoint are recomputed).
  BeliefFile(const std::string& path, Eigen::Index points, hsize_t rows);
  ~BeliefFile();
  BeliefFile(const BeliefFile&) = delete;
  BeliefFile& operator=(const BeliefFile&) = delete;

  /// One capture's row: time, mean, standard deviation and truth (K) per point.
  void append(double t, const std::vector<double>& mean, const std::vector<double>& sd, const std::vector<double>& truth);

 private:
  std::string path_;
  hid_t file_ = -1;
  Eigen::Index n_;
  hsize_t rows_ = 0;
  void extendable(const char* name, int rank);
  void write_row(const char* name, int rank, const double* v);
};

}  // namespace fieldsense::runner
