// Ground truth from elsewhere: a VTK XML time series — a `.pvd`
// collection of `.vtu` unstructured grids (or `.pvtu` pieces), what ParaView
// and most thermal/AM codes write — converted to the look-up table layout of
// docs/ground_truth.md. Reads the ascii, binary (base64) and appended (raw or
// base64) encodings, UInt32/UInt64 headers, zlib-compressed blocks,
// Float32/Float64/Int arrays, little- or big-endian.
//
// Nodes: the union of the points of every frame (merged when their
// coordinates agree to `merge_tolerance`), so meshes that grow with element
// birth are welcome; a node absent from a frame, or with a non-finite value,
// is NaN there, and its activation time is the first frame holding it.
#pragma once

#include <string>

namespace fieldsense::runner::process {

struct VtkImportOptions {
  std::string array = "temperature";  ///< point-data array holding the temperature
  double length_scale = 1.0;          ///< points × this = metres (0.001 for mm)
  double temperature_offset = 0.0;    ///< value + this = K (273.15 for °C)
  double merge_tolerance = 1e-9;      ///< m: points this close are one node
};

struct VtkImportSummary {
  long frames = 0, nodes = 0;
  double start_time = 0, end_time = 0, peak_temperature = 0;
};

/// Converts `pvd_file` into the HDF5 table `table_file` (truncated). Throws
/// InputError naming the file and element on anything unreadable: a missing
/// piece, an unknown encoding or type, an array that is not there (the
/// arrays that are listed), times that do not increase.
VtkImportSummary import_vtk_series(const std::string& pvd_file, const std::string& table_file, const VtkImportOptions& options = {});

}  // namespace fieldsense::runner::process
